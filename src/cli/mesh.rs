//! `vesicle mesh`: writing control meshes.
//!
//! `mesh icosphere` writes the level-L icosphere (the shipped `meshes/icosphere-L.off`
//! are its output), or with `--spacing loop` the Loop-spaced sphere net of the same
//! level ([`vesicle::subdivision::sphere`]; the shipped `meshes/loop-sphere-L.off`),
//! or with a solid fraction the flat-cap initial shape built on either.
//! `mesh composite` writes a problem-fitted composite net ([`vesicle::mesh::composite`]):
//! the labelled unit-sphere net, PLY only (the labels are a face property), which any
//! command taking `--mesh` accepts with the same `--solid-fraction`. The
//! output path is checked before anything is computed: its extension must name a format
//! and an existing file is only replaced with `--force`. The write itself is atomic
//! (`vesicle::mesh::write_mesh`), so an interrupted run leaves no truncated file.

use super::{initial_shape, shown, Report, SolidInput};
use clap::{Args, Subcommand};
use std::path::PathBuf;
use vesicle::error::{Error, Result};
use vesicle::mesh::composite::DEFAULT_GRADING;
use vesicle::mesh::{
    composite_net, flat_cap, icosphere, solid::cap_fraction_of, write_mesh, CompositeNetSpec,
    MeshFormat, MeshQuality,
};
use vesicle::model::rim::RimFidelity;
use vesicle::model::{Parameters, Vesicle};
use vesicle::subdivision::sphere::loop_sphere;

#[derive(Subcommand, Debug)]
pub enum MeshCommand {
    /// The icosahedron refined L times (unit sphere, a corner at each pole).
    Icosphere(IcosphereArgs),
    /// A composite net fitted to a solid cap: N vertices evenly on a round rim, the
    /// rim's spacing inside the solid and around it, graded to a coarse far fluid.
    Composite(CompositeArgs),
}

#[derive(Args, Debug)]
pub struct CompositeArgs {
    /// Solid area fraction Φ in (0, 1/3) the net is made for (give the same to solve).
    #[arg(long, value_name = "PHI", allow_negative_numbers = true)]
    solid_fraction: f64,
    /// N, the number of vertices on the solid's rim (12 or more).
    #[arg(long, value_name = "N")]
    rim_vertices: usize,
    /// Far-fluid spacing H on the unit sphere, from the rim spacing 2πW/N to 0.5
    /// (default: 3 rim spacings, at most 0.25).
    #[arg(long, value_name = "H", allow_negative_numbers = true)]
    fluid_spacing: Option<f64>,
    /// Largest spacing ratio G between neighbouring rings, in [1.05, 1.5].
    #[arg(long, value_name = "G", allow_negative_numbers = true, default_value_t = DEFAULT_GRADING)]
    grading: f64,
    /// Seed of the ring phases and jitter (nets of different seeds differ only in
    /// where their irregular vertices fall).
    #[arg(long, value_name = "S", default_value_t = 1)]
    seed: u64,
    /// Rotation of the whole net about the solid's axis, in degrees.
    #[arg(
        long,
        value_name = "DEG",
        allow_negative_numbers = true,
        default_value_t = 0.0
    )]
    rotation_deg: f64,
    /// Output file (.ply: the solid labels are a face property).
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,
    /// Replace the output file if it exists.
    #[arg(long)]
    force: bool,
}

#[derive(Args, Debug)]
pub struct IcosphereArgs {
    /// Refinement level L, in 0..=7 (10·4^L + 2 vertices).
    #[arg(long, value_name = "L")]
    level: u32,
    /// How the vertices are spaced on the sphere: `midpoint` (the icosahedron split
    /// at edge midpoints and projected: the classic icosphere, whose spacing is kinked
    /// across the icosahedron's edges) or `loop` (the Loop limit positions of the
    /// subdivided icosahedron, projected: smooth spacing; the net for
    /// `--fluid-motion radial`).
    #[arg(long, value_enum, default_value_t = Spacing::Midpoint)]
    spacing: Spacing,
    #[command(flatten)]
    solid: SolidInput,
    /// Output file; the extension (.off or .ply) chooses the format.
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,
    /// Replace the output file if it exists.
    #[arg(long)]
    force: bool,
}

/// The vertex spacing of `mesh icosphere` (its `--spacing`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Spacing {
    Midpoint,
    Loop,
}

pub fn run(command: &MeshCommand) -> Result<Report> {
    match command {
        MeshCommand::Icosphere(args) => write_icosphere(args),
        MeshCommand::Composite(args) => write_composite(args),
    }
}

fn write_composite(args: &CompositeArgs) -> Result<Report> {
    let path = &args.output;
    if MeshFormat::from_extension(path) != Some(MeshFormat::Ply) {
        return Err(Error::Parameter {
            field: "output",
            value: shown(path),
            allowed: "a .ply file (the solid labels are a PLY face property)",
        });
    }
    if !args.force && path.exists() {
        return Err(Error::WouldOverwrite { path: shown(path) });
    }
    let spec = CompositeNetSpec {
        solid_fraction: args.solid_fraction,
        rim_vertices: args.rim_vertices,
        fluid_spacing: args.fluid_spacing,
        grading: args.grading,
        seed: args.seed,
        rotation: args.rotation_deg.to_radians(),
    };
    let net = composite_net(&spec)?;
    // The flat cap a solve will build from it: its quality, its limit rim and A_s0.
    let (reference, _) = flat_cap(&net.mesh, cap_fraction_of(spec.solid_fraction))?;
    let vesicle = Vesicle::new(
        &net.mesh,
        Parameters {
            solid_fraction: Some(spec.solid_fraction),
            ..Parameters::default()
        },
    )?;
    let rim = RimFidelity::of(&vesicle)?;
    write_mesh(&net.mesh, path)?;

    let s = &net.stats;
    let mut report = Report::new(format!(
        "wrote {}: {} vertices, {} on the rim, {} solid faces, valence {}..{}, smallest angle {:.1}°",
        shown(path),
        s.vertices,
        s.rim_vertices,
        s.solid_faces,
        s.min_valence,
        s.max_valence,
        s.min_angle_deg
    ));
    report.put("path", shown(path))?;
    report.put("seed", args.seed)?;
    report.put("solid_fraction", s.solid_fraction)?;
    report.put("cap_fraction", s.cap_fraction)?;
    report.put("vertices", s.vertices)?;
    report.put("faces", s.faces)?;
    report.put("solid_faces", s.solid_faces)?;
    report.put("solid_vertices", s.solid_vertices)?;
    report.put("rim_vertices", s.rim_vertices)?;
    report.put("irregular_vertices", s.irregular_vertices)?;
    report.put("min_valence", s.min_valence)?;
    report.put("max_valence", s.max_valence)?;
    report.put("min_angle_deg", s.min_angle_deg)?;
    report.put("max_angle_deg", s.max_angle_deg)?;
    report.put("rim_spacing", s.rim_spacing)?;
    report.put("rim_radius_W", s.rim_radius)?;
    report.put("rim_spacing_over_W", s.rim_spacing_over_w)?;
    report.put("fluid_spacing", s.fluid_spacing)?;
    report.put("grading", s.grading)?;
    report.put("max_neighbour_size_ratio", s.max_neighbour_size_ratio)?;
    report.put(
        "max_wrinkles_at_rim_over_sqrt_phi",
        s.max_wrinkles_at_rim_over_sqrt_phi,
    )?;
    report.put("mean_wrinkles_over_sqrt_phi", s.mean_wrinkles_over_sqrt_phi)?;
    report.put(
        "reference_min_angle_deg",
        MeshQuality::of(&reference).min_angle_deg,
    )?;
    report.put("reference_rim", rim)?;
    report.put("quality", MeshQuality::of(&net.mesh))?;
    Ok(report)
}

fn write_icosphere(args: &IcosphereArgs) -> Result<Report> {
    let phi = args.solid.validated()?;
    let path = &args.output;
    if MeshFormat::from_extension(path).is_none() {
        return Err(Error::OutputFormat { path: shown(path) });
    }
    if !args.force && path.exists() {
        return Err(Error::WouldOverwrite { path: shown(path) });
    }
    let sphere = match args.spacing {
        Spacing::Midpoint => icosphere(args.level)?,
        Spacing::Loop => loop_sphere(args.level)?,
    };
    let (mesh, domain) = initial_shape(&sphere, phi)?;
    write_mesh(&mesh, path)?;

    let mut report = Report::new(format!("wrote {}", shown(path)));
    report.put("path", shown(path))?;
    report.put("level", args.level)?;
    report.put(
        "spacing",
        match args.spacing {
            Spacing::Midpoint => "midpoint",
            Spacing::Loop => "loop",
        },
    )?;
    report.put("vertices", mesh.n_vertices())?;
    report.put("faces", mesh.n_faces())?;
    report.put("edges", mesh.topology().n_edges())?;
    if let Some(domain) = &domain {
        report.put("solid_fraction", domain.solid_fraction_target)?;
        report.put("solid_faces", domain.n_solid_faces())?;
    }
    report.put("quality", MeshQuality::of(&mesh))?;
    Ok(report)
}
