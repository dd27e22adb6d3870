//! `vesicle mesh`: writing control meshes.
//!
//! `mesh icosphere` writes the level-L icosphere (the shipped `meshes/icosphere-L.off`
//! are its output), or with a solid fraction the flat-cap initial shape built on it. The
//! output path is checked before anything is computed: its extension must name a format
//! and an existing file is only replaced with `--force`. The write itself is atomic
//! (`vesicle::mesh::write_mesh`), so an interrupted run leaves no truncated file.

use super::{initial_shape, shown, Report, SolidInput};
use clap::{Args, Subcommand};
use std::path::PathBuf;
use vesicle::error::{Error, Result};
use vesicle::mesh::{icosphere, write_mesh, MeshFormat, MeshQuality};

#[derive(Subcommand, Debug)]
pub enum MeshCommand {
    /// The icosahedron refined L times (unit sphere, a corner at each pole).
    Icosphere(IcosphereArgs),
}

#[derive(Args, Debug)]
pub struct IcosphereArgs {
    /// Refinement level L, in 0..=7 (10·4^L + 2 vertices).
    #[arg(long, value_name = "L")]
    level: u32,
    #[command(flatten)]
    solid: SolidInput,
    /// Output file; the extension (.off or .ply) chooses the format.
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,
    /// Replace the output file if it exists.
    #[arg(long)]
    force: bool,
}

pub fn run(command: &MeshCommand) -> Result<Report> {
    match command {
        MeshCommand::Icosphere(args) => write_icosphere(args),
    }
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
    let (mesh, domain) = initial_shape(&icosphere(args.level)?, phi)?;
    write_mesh(&mesh, path)?;

    let mut report = Report::new(format!("wrote {}", shown(path)));
    report.put("path", shown(path))?;
    report.put("level", args.level)?;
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
