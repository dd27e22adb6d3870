//! Bias-free fluid equilibria: the radial fluid motion (module doc of
//! [`vesicle::model`], "The fluid's parametrization") on Loop-spaced sphere nets
//! ([`vesicle::subdivision::sphere`]) against the stabilized solver on the same nets,
//! converged on levels 3..=5 (6 with `--convergence-levels`) and checked against the
//! axisymmetric reference ([`vesicle::validation::axisymmetric`], 48 modes).
//!
//! Cases, each solved by the minimizing Newton solver from an ellipsoid with the
//! net's area: the prolate at v̄ = 0.8 (aspect 1.5) and v̄ = 0.6 (aspect 2.2) and the
//! oblate at v̄ = 0.7 (aspect 0.6), all stable there in the continuum. Per level:
//! the relative errors of Ē, γ̄, P̄ against the reference and the order observed
//! between successive levels, p = log₂(e_{L−1}/e_L) (levels halve h); the scale
//! identity (2γ̄ − P̄v̄)/2γ̄, exactly 0 at an equilibrium of a problem that contains
//! the scaling x → λx (the radial one does, the stabilized one's penalty does not);
//! the tangential residual (for the radial problem the force across the rays, which
//! it does not balance: a discretization error); n_neg; iterations; and the wall
//! time of the solve alone.
//!
//! Then the prolate branch v̄ = 0.95 → 0.6 on level 4 with radial motion, by solves
//! each started at the state before (the restricted problem's equilibrium does not
//! depend on the path, so this is the branch the trace follows): the energy error
//! against the reference table and the control net's quality (smallest angle,
//! longest over shortest edge) at each state, which the fixed rays decide.
//!
//! Verdict: the radial prolate at v̄ = 0.8 converges monotonically in Ē with order
//! ≥ 2 on every level pair and its scale identity holds to 1e-9 on every level. The
//! other cases are reported as measured (the module doc of [`vesicle::model`] says
//! where radial motion is the wrong parametrization: strongly elongated shapes).

use super::{fluid_state_on, Section};
use std::fmt::Write;
use std::time::Instant;
use vesicle::error::Result;
use vesicle::mesh::{MeshQuality, TriMesh};
use vesicle::model::{FluidMotion, Parameters, ReducedScalars, Targets, Vesicle};
use vesicle::solve::newton::{Mode, NewtonSettings, NewtonSolver};
use vesicle::subdivision::sphere::loop_sphere;
use vesicle::validation::axisymmetric::{self, Branch, REFERENCE_TABLE};

/// Sine modes of the axisymmetric reference.
const REFERENCE_MODES: usize = 48;
/// Smallest order of Ē the radial prolate at v̄ = 0.8 must show between levels.
const MIN_ORDER: f64 = 2.0;
/// Largest |scale identity| of a radial state.
const SCALE_IDENTITY_TOLERANCE: f64 = 1e-9;
/// Level of the branch part.
const BRANCH_LEVEL: u32 = 4;

struct Case {
    name: &'static str,
    branch: Branch,
    vbar: f64,
    aspect: f64,
}

const CASES: [Case; 3] = [
    Case {
        name: "prolate, v̄ = 0.8",
        branch: Branch::Prolate,
        vbar: 0.8,
        aspect: 1.5,
    },
    Case {
        name: "prolate, v̄ = 0.6",
        branch: Branch::Prolate,
        vbar: 0.6,
        aspect: 2.2,
    },
    Case {
        name: "oblate, v̄ = 0.7",
        branch: Branch::Oblate,
        vbar: 0.7,
        aspect: 0.6,
    },
];

/// What one level measured.
struct Row {
    level: u32,
    vertices: usize,
    /// Ē, γ̄, P̄, or the solve's failure.
    values: std::result::Result<[f64; 3], String>,
    scale_identity: f64,
    tangential: f64,
    n_neg: usize,
    iterations: usize,
    wall_s: f64,
}

fn parameters(motion: FluidMotion) -> Parameters {
    Parameters {
        fluid_motion: motion,
        ..Parameters::default()
    }
}

/// (2γ̄ − P̄v̄)/2γ̄ of a fluid state.
fn scale_identity(scalars: &ReducedScalars) -> f64 {
    (2.0 * scalars.tension - scalars.pressure * scalars.vbar) / (2.0 * scalars.tension)
}

/// One level solved from the control net `start` (its points and rays).
fn row(level: u32, start: TriMesh, vbar: f64, motion: FluidMotion) -> Result<Row> {
    let state = fluid_state_on(start, parameters(motion), vbar, Mode::Minimize)?;
    let v = &state.vesicle;
    Ok(match &state.result {
        Ok(eq) => {
            let s = ReducedScalars::of(v, &eq.energies, &eq.state);
            Row {
                level,
                vertices: v.n_vertices(),
                values: Ok([s.energy, s.tension, s.pressure]),
                scale_identity: scale_identity(&s),
                tangential: eq.last.tangential_residual,
                n_neg: eq.n_neg,
                iterations: eq.iterations(),
                wall_s: state.wall_s,
            }
        }
        Err(f) => Row {
            level,
            vertices: v.n_vertices(),
            values: Err(f.to_string()),
            scale_identity: f64::NAN,
            tangential: f64::NAN,
            n_neg: 0,
            iterations: f.history.len(),
            wall_s: state.wall_s,
        },
    })
}

fn relative(q: f64, q0: f64) -> f64 {
    (q - q0) / q0.abs()
}

/// The table of one case and motion; returns the observed orders of Ē and the
/// largest |scale identity|.
fn table(md: &mut String, rows: &[Row], reference: [f64; 3]) -> (Vec<f64>, f64) {
    writeln!(md, "| level | vertices | Ē | Ē − ref | γ̄ − ref | P̄ − ref | p(Ē) | p(γ̄) | p(P̄) | (2γ̄ − P̄v̄)/2γ̄ | tangential residual | n_neg | iterations | wall (s) |").ok();
    writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    )
    .ok();
    let mut orders = Vec::new();
    let mut worst_identity: f64 = 0.0;
    let mut previous: Option<[f64; 3]> = None;
    for r in rows {
        match &r.values {
            Ok(q) => {
                let e: [f64; 3] = std::array::from_fn(|k| relative(q[k], reference[k]));
                let p: [Option<f64>; 3] = std::array::from_fn(|k| {
                    previous.map(|prev| (prev[k].abs() / e[k].abs()).log2())
                });
                if let Some(pe) = p[0] {
                    // Monotone convergence in Ē: the same sign and a smaller error.
                    let monotone = previous.is_some_and(|prev| prev[0].signum() == e[0].signum());
                    orders.push(if monotone { pe } else { f64::NAN });
                }
                worst_identity = worst_identity.max(r.scale_identity.abs());
                let cell = |x: Option<f64>| x.map_or("—".to_string(), |x| format!("{x:.2}"));
                writeln!(
                    md,
                    "| {} | {} | {:.10} | {:+.2e} | {:+.2e} | {:+.2e} | {} | {} | {} | {:+.1e} | {:.1e} | {} | {} | {:.1} |",
                    r.level, r.vertices, q[0], e[0], e[1], e[2], cell(p[0]), cell(p[1]), cell(p[2]),
                    r.scale_identity, r.tangential, r.n_neg, r.iterations, r.wall_s
                )
                .ok();
                previous = Some(e);
            }
            Err(why) => {
                writeln!(
                    md,
                    "| {} | {} | failed: {why} | | | | | | | | | | {} | {:.1} |",
                    r.level, r.vertices, r.iterations, r.wall_s
                )
                .ok();
                orders.push(f64::NAN);
                worst_identity = f64::INFINITY;
                previous = None;
            }
        }
    }
    writeln!(md).ok();
    (orders, worst_identity)
}

/// The prolate branch v̄ = 0.95 → 0.6 on level [`BRANCH_LEVEL`], radial, each solve
/// from the state before (module doc).
fn branch_markdown(md: &mut String) -> Result<()> {
    let sphere = loop_sphere(BRANCH_LEVEL)?;
    let vesicle = Vesicle::new(&sphere.ellipsoid(1.2), parameters(FluidMotion::Radial))?;
    let mut solver = NewtonSolver::new(&vesicle, NewtonSettings::default())?;
    let mut start = solver.start_at(&vesicle.mesh.vertices);
    writeln!(md, "**Prolate branch, radial, level {BRANCH_LEVEL} ({} vertices), each v̄ from the state before**\n", vesicle.n_vertices()).ok();
    writeln!(
        md,
        "| v̄ | Ē | Ē − ref | n_neg | iterations | smallest angle (°) | longest/shortest edge |"
    )
    .ok();
    writeln!(md, "|---|---|---|---|---|---|---|").ok();
    for (vbar, prolate, _) in REFERENCE_TABLE {
        let targets = Targets::at(&vesicle, vbar);
        let t = Instant::now();
        match solver.solve(start.clone(), targets) {
            Ok(eq) => {
                let s = ReducedScalars::of(&vesicle, &eq.energies, &eq.state);
                let q = MeshQuality::of(&vesicle.mesh.with_vertices(eq.state.x.clone()));
                writeln!(
                    md,
                    "| {vbar:.2} | {:.10} | {:+.2e} | {} | {} | {:.1} | {:.2} |",
                    s.energy,
                    relative(s.energy, prolate[0]),
                    eq.n_neg,
                    eq.iterations(),
                    q.min_angle_deg,
                    q.edge_length_ratio
                )
                .ok();
                start = eq.state;
            }
            Err(f) => {
                writeln!(
                    md,
                    "| {vbar:.2} | failed after {:.0} s: {} | | | | | |",
                    t.elapsed().as_secs_f64(),
                    f.error
                )
                .ok();
                break;
            }
        }
    }
    writeln!(md).ok();
    Ok(())
}

/// The study (module doc) on the given levels of Loop-spaced nets.
pub fn bias_free(levels: &[u32]) -> Result<Section> {
    let t0 = Instant::now();
    let mut md = String::new();
    let mut passed = true;
    let mut verdicts = Vec::new();
    for case in &CASES {
        let reference = match axisymmetric::solve(case.branch, case.vbar, REFERENCE_MODES) {
            Ok(a) => [a.energy, a.tension, a.pressure],
            Err(e) => {
                writeln!(md, "{}: no axisymmetric reference ({e}).\n", case.name).ok();
                passed = false;
                continue;
            }
        };
        for motion in [FluidMotion::Radial, FluidMotion::Stabilized] {
            let rows = levels
                .iter()
                .map(|&l| row(l, loop_sphere(l)?.ellipsoid(case.aspect), case.vbar, motion))
                .collect::<Result<Vec<_>>>()?;
            writeln!(md, "**{}, `fluid_motion = {motion}`, Loop-spaced nets** (reference Ē = {:.10}, γ̄ = {:.10}, P̄ = {:.10})\n", case.name, reference[0], reference[1], reference[2]).ok();
            let (orders, identity) = table(&mut md, &rows, reference);
            if case.vbar == 0.8 && motion == FluidMotion::Radial {
                let ordered = orders.iter().all(|p| *p >= MIN_ORDER);
                let exact = identity < SCALE_IDENTITY_TOLERANCE;
                verdicts.push(format!(
                    "radial prolate v̄ = 0.8: orders of Ē {orders:.2?} (each must be ≥ {MIN_ORDER}, with one sign of the error): {}; largest |scale identity| {identity:.1e} (must be < {SCALE_IDENTITY_TOLERANCE:e}): {}",
                    if ordered { "met" } else { "NOT met" },
                    if exact { "met" } else { "NOT met" }
                ));
                passed &= ordered && exact;
            }
        }
    }
    branch_markdown(&mut md)?;
    writeln!(md, "Verdict: {}.\n", verdicts.join("; ")).ok();
    Ok(Section {
        name: "bias-free",
        passed,
        markdown: md,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// Radial fluid motion on nets fitted to the shape (module doc of
/// [`vesicle::validation::axisymmetric::EqualAreaMap`]): each case's Loop-spaced sphere
/// net of every level mapped onto its axisymmetric reference by the equal-area map,
/// its points the start and its rays, solved as in [`bias_free`]; with the control
/// net's quality at the equilibrium. Reported as measured (no verdict): it measures
/// how much of the radial problem's error on the ellipsoid-started nets is the net.
pub fn fitted_nets(levels: &[u32]) -> Result<Section> {
    let t0 = Instant::now();
    let mut md = String::new();
    for case in &CASES {
        let shape = match axisymmetric::solve(case.branch, case.vbar, REFERENCE_MODES) {
            Ok(a) => a,
            Err(e) => {
                writeln!(md, "{}: no axisymmetric reference ({e}).\n", case.name).ok();
                continue;
            }
        };
        let reference = [shape.energy, shape.tension, shape.pressure];
        let map = shape.equal_area_map();
        let mut rows = Vec::new();
        let mut quality = Vec::new();
        for &level in levels {
            let sphere = loop_sphere(level)?;
            let net = sphere.with_vertices(sphere.vertices.iter().map(|p| map.point(p)).collect());
            quality.push((level, MeshQuality::of(&net)));
            rows.push(row(level, net, case.vbar, FluidMotion::Radial)?);
        }
        writeln!(md, "**{}, `fluid_motion = radial`, Loop-spaced nets fitted to the reference by the equal-area map** (reference Ē = {:.10}, γ̄ = {:.10}, P̄ = {:.10})\n", case.name, reference[0], reference[1], reference[2]).ok();
        table(&mut md, &rows, reference);
        let shown: Vec<String> = quality
            .iter()
            .map(|(l, q)| {
                format!(
                    "level {l}: smallest angle {:.1}°, longest/shortest edge {:.2}",
                    q.min_angle_deg, q.edge_length_ratio
                )
            })
            .collect();
        writeln!(md, "Fitted nets as generated: {}.\n", shown.join("; ")).ok();
    }
    Ok(Section {
        name: "fitted-nets",
        passed: true,
        markdown: md,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}
