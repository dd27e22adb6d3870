//! `vesicle geometry`: integrals of the Loop limit surface of a control mesh.
//!
//! Reports area, enclosed volume, the reduced volume v̄ = sqrt(36π)V/A^{3/2}, the
//! bending integral ∫(2H)² dA/16π and the Gauss–Bonnet ratio ∫K dA/4π (both 1 on a
//! sphere, the latter on any genus-0 surface): the first check of a mesh and of the
//! quadrature. With a solid fraction the surface is the flat-cap initial shape, and the
//! solid's share of the limit area and its reference area A_s0 are reported as well.
//! Lengths are in the units of the mesh file.

use super::{initial_shape, shown, Layers, MeshInput, QuadratureInput, Report, SolidInput};
use clap::Args;
use std::time::Instant;
use vesicle::error::Result;
use vesicle::mesh::MeshQuality;
use vesicle::model::SolidPart;
use vesicle::subdivision::LoopSurface;
use vesicle::subdivision::SurfaceIntegrals;

#[derive(Args, Debug)]
pub struct GeometryArgs {
    #[command(flatten)]
    input: MeshInput,
    #[command(flatten)]
    solid: SolidInput,
    #[command(flatten)]
    quadrature: QuadratureInput,
}

/// Solid-domain figures of the flat-cap shape.
struct SolidFigures {
    solid_faces: usize,
    solid_area: f64,
    reference_area: f64,
}

pub fn run(args: &GeometryArgs, layers: &Layers) -> Result<Report> {
    let phi = args.solid.validated()?;
    let rule = args.quadrature.rule()?;
    let (mesh_path, sphere) = args.input.load(layers)?;

    let start = Instant::now();
    let (shape, domain) = initial_shape(&sphere, phi)?;
    let x = &shape.vertices;
    let surface = LoopSurface::new(&shape, rule)?;
    let integrals = SurfaceIntegrals::of(&surface, x)?;
    let solid = match &domain {
        Some(domain) => {
            let part = SolidPart::new(
                &surface,
                domain.face_is_solid.clone(),
                &domain.reference_vertices,
            )?;
            Some(SolidFigures {
                solid_faces: part.n_solid_elements(),
                solid_area: SurfaceIntegrals::over(&surface, x, |e| part.is_solid[e])?.area,
                reference_area: part.reference_area,
            })
        }
        None => None,
    };
    let quality = MeshQuality::of(&shape);
    let wall_s = start.elapsed().as_secs_f64();

    let title = match phi {
        Some(phi) => format!(
            "limit surface of {} (flat-cap shape, solid fraction {phi})",
            shown(&mesh_path)
        ),
        None => format!("limit surface of {}", shown(&mesh_path)),
    };
    let mut report = Report::new(title);
    report.put("mesh", shown(&mesh_path))?;
    report.put("vertices", shape.n_vertices())?;
    report.put("faces", shape.n_faces())?;
    report.put("quadrature_degree", args.quadrature.quadrature_degree)?;
    report.put("area", integrals.area)?;
    report.put("volume", integrals.volume)?;
    report.put("reduced_volume", integrals.reduced_volume())?;
    report.put("bending_integral", integrals.bending_integral)?;
    report.put("gauss_bonnet", integrals.gauss_bonnet)?;
    if let (Some(solid), Some(phi)) = (&solid, phi) {
        report.put("solid_fraction", phi)?;
        report.put("solid_faces", solid.solid_faces)?;
        report.put("solid_area_fraction", solid.solid_area / integrals.area)?;
        report.put("reference_solid_area", solid.reference_area)?;
    }
    report.put("quality", quality)?;
    report.put("wall_s", wall_s)?;
    Ok(report)
}
