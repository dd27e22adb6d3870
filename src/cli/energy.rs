//! `vesicle energy`: the energies of a vesicle at the shape of its control mesh.
//!
//! Builds [`Vesicle::new`] (with a solid fraction: the flat-cap initial shape, whose
//! flat solid is its own reference, so the strain energy there is zero) and evaluates
//! every term once. Energies are reduced, Ē = E/8πB_f (a fluid sphere has Ē = 1);
//! areas and volume are in mesh units, with R = sqrt(A/4π) from the reference area
//! A = A_f0 + A_s0 as in docs/conventions.md. The reported `reduced_volume` uses the *current*
//! total area, so it is the v̄ of the shape as it stands (the flat cap is not a state
//! that satisfies the area constraint).
//!
//! `--check-derivatives` compares the assembled gradient and Hessian with finite
//! differences along a few random directions (`vesicle::model::check`).

use super::{shown, Layers, MeshInput, ParameterInput, Report};
use clap::Args;
use std::time::Instant;
use vesicle::error::Result;
use vesicle::model::check::check_derivatives;
use vesicle::model::Vesicle;
use vesicle::subdivision::SurfaceIntegrals;

/// Random directions of the derivative check, from a fixed seed so that a run is
/// reproducible: enough to catch a wrong term, about two seconds at level 4.
const CHECK_DIRECTIONS: usize = 4;
const CHECK_SEED: u64 = 1;

#[derive(Args, Debug)]
pub struct EnergyArgs {
    #[command(flatten)]
    input: MeshInput,
    #[command(flatten)]
    parameters: ParameterInput,
    /// Also compare the gradient and Hessian of every term with finite differences.
    #[arg(long)]
    check_derivatives: bool,
}

pub fn run(args: &EnergyArgs, layers: &Layers) -> Result<Report> {
    let parameters = args.parameters.parameters(layers)?;
    let (mesh_path, sphere) = args.input.load(layers)?;

    let start = Instant::now();
    let vesicle = Vesicle::new(&sphere, parameters)?;
    let x = &vesicle.mesh.vertices;
    let e = vesicle.energies(x);
    let wall_s = start.elapsed().as_secs_f64();

    let reduced = &vesicle.reduced;
    let current = SurfaceIntegrals {
        area: e.fluid_area + e.solid_area,
        volume: e.volume,
        ..Default::default()
    };
    let mut report = Report::new(format!(
        "energies of {} (reduced by 8πB_f; lengths in mesh units)",
        shown(&mesh_path)
    ));
    report.put("mesh", shown(&mesh_path))?;
    report.put("vertices", vesicle.n_vertices())?;
    report.put("faces", vesicle.mesh.n_faces())?;
    report.put("energy", reduced.energy(e.bending + e.strain))?;
    report.put("bending", reduced.energy(e.bending))?;
    report.put("strain", reduced.energy(e.strain))?;
    report.put("fluid_area", e.fluid_area)?;
    report.put("solid_area", e.solid_area)?;
    report.put("volume", e.volume)?;
    report.put("reduced_volume", current.reduced_volume())?;
    report.put("fluid_area_target", vesicle.fluid_area_target)?;
    report.put(
        "reference_solid_area",
        vesicle.solid.as_ref().map(|s| s.reference_area),
    )?;
    report.put("radius", reduced.radius)?;
    report.put(
        "solid_faces",
        vesicle.solid.as_ref().map_or(0, |s| s.n_solid_elements()),
    )?;
    report.put("young_modulus", vesicle.young_modulus())?;
    report.put("parameters", vesicle.parameters())?;
    report.put("wall_s", wall_s)?;

    if args.check_derivatives {
        let start = Instant::now();
        let check = check_derivatives(&vesicle, x, CHECK_DIRECTIONS, CHECK_SEED);
        report.put("check_directions", CHECK_DIRECTIONS)?;
        report.put("gradient_rel_error", check.gradient_rel_error)?;
        report.put("hessian_rel_error", check.hessian_rel_error)?;
        report.put("per_term", &check.per_term)?;
        report.put("check_wall_s", start.elapsed().as_secs_f64())?;
    }
    Ok(report)
}
