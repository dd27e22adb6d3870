//! A branch of fluid vesicles traced by pseudo-arclength continuation through the
//! library, every state written to a run file: the prolate branch on the level-2
//! icosphere from v̄ = 0.9 down to v̄ = 0.8, with the folds and branch points the
//! trace locates. Open `trace-example.xdmf` in ParaView, or read the run file with
//! h5py (docs/hdf5-layout.md).
//!
//!     cargo run --release --example trace

use vesicle::io::run_file::{RunHeader, RunMesh, RunWriter, SpecialPointRecord, StateRecord};
use vesicle::mesh::icosphere;
use vesicle::model::{Parameters, SurfaceSampler, Targets, Vesicle};
use vesicle::numerics::continuation::{Flow, Settings, Sign};
use vesicle::solve::trace::{trace_vesicle, Anchoring, Continued, Departure};
use vesicle::solve::{Mode, NewtonSettings, NewtonSolver};

fn main() -> vesicle::error::Result<()> {
    let input = icosphere(2)?;
    let mesh = input.ellipsoid(1.5);
    let vesicle = Vesicle::new(&mesh, Parameters::default())?;
    let settings = NewtonSettings {
        mode: Mode::Stationary,
        ..NewtonSettings::default()
    };
    let mut solver = NewtonSolver::new(&vesicle, settings)?;
    let start = solver.start_at(&mesh.vertices);
    let vbar0 = 0.9;
    let first = solver.solve(start, Targets::at(&vesicle, vbar0))?;

    let path = std::path::Path::new("trace-example.h5");
    let header = RunHeader::new(
        &vesicle,
        "icosphere level 2".into(),
        "prolate".into(),
        Some(1.5),
        settings.tolerance,
        settings.max_iterations,
    );
    let sampler = SurfaceSampler::new(&vesicle)?;
    let mut writer = RunWriter::create(
        path,
        &header,
        &RunMesh::new(&input, &vesicle, &sampler),
        &first.state,
        true,
    )?;
    let continuation = Settings {
        ds: 0.02,
        ds_max: 0.05,
        lambda_min: 0.8,
        ..Settings::default()
    };
    let trace = trace_vesicle(
        &mut solver,
        Continued::VBAR,
        Departure::State {
            start: &first,
            lambda0: vbar0,
            direction: Sign::Minus,
        },
        continuation,
        Anchoring::MOVING,
        |s| {
            for p in s.special_points {
                let record = SpecialPointRecord::located(
                    &vesicle,
                    &Continued::VBAR,
                    p,
                    &s.equilibrium.anchor,
                    0,
                )?;
                writer.append_special_point(&record)?;
            }
            let record = StateRecord::new(&vesicle, &sampler, s.equilibrium, s.vbar)?;
            let k = writer.append_state(&record)?;
            println!(
                "state {k}: v̄ = {:.5}, Ē = {:.8}, n_neg = {}",
                s.vbar, record.scalars.energy, s.equilibrium.n_neg
            );
            Ok(())
        },
        |_| Flow::Continue,
    )?;
    writer.finish()?;
    println!(
        "{} states, {} folds, {} branch points, written to {}",
        trace.states.len(),
        trace.folds.len(),
        trace.branch_points.len(),
        path.display()
    );
    Ok(())
}
