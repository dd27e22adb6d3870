//! The command line: argument parsing (clap derive), the input handling shared by the
//! subcommands, and the dispatch to one module per subcommand.
//!
//! A subcommand parses, calls the library and returns a [`Report`]; printing it (human
//! or `--json`) and turning errors into `error: <message>` with exit code 2 happen once,
//! here. Every failure a user can cause is a [`vesicle::error::Error`], so none of them
//! shows up as a panic. Cheap checks (parameter ranges, output path) come before the
//! mesh is read, so that a typo fails at once rather than after a long set-up.
//!
//! Flags carry the physics names of docs/conventions.md (`--solid-fraction`, `--tbar`, ...);
//! their defaults are read from [`Parameters::default`], the single source of them.

mod analyze;
mod campaign;
mod compare;
mod control_mesh;
mod energy;
mod geometry;
mod info;
mod mesh;
mod phase;
mod plot;
mod render;
mod report;
mod solve;
mod stability;
mod trace;
mod validate;

use clap::parser::ValueSource;
use clap::{ArgMatches, Args, CommandFactory, FromArgMatches, Parser, Subcommand};
use report::Report;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use vesicle::error::{Error, Result};
use vesicle::io::run_file::{RunFile, StoredState};
use vesicle::io::Scene;
use vesicle::mesh::{read_mesh, SolidDomain, TriMesh};
use vesicle::model::{check_solid_fraction, flat_cap_start};
use vesicle::model::{FluidMotion, MembraneQuadrature, Parameters};
use vesicle::solve::newton::Failure;
use vesicle::subdivision::TriangleRule;

/// Exit code of every failure: clap uses 2 for usage errors, and a wrong value is one.
const FAILURE: u8 = 2;
/// Exit code of a solve that stopped at a state which is not an equilibrium of the
/// physical energy (its report is printed, marked `converged: false`).
const NOT_AN_EQUILIBRIUM: u8 = 3;

/// Shapes and energies of lipid vesicles carrying a solid domain, discretized with C1
/// Loop-subdivision thin-shell elements. Energies are reduced by 8πB_f; see README.md
/// and docs/conventions.md for units and signs.
#[derive(Parser, Debug)]
#[command(name = "vesicle", version)]
struct Cli {
    /// Print one JSON object as the last line of standard output instead of the
    /// human-readable report.
    #[arg(long, global = true)]
    json: bool,
    /// Print long series (a solve's residual history) in full in the human-readable
    /// report instead of as first, last and count.
    #[arg(long, global = true)]
    verbose: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Write control meshes.
    #[command(subcommand)]
    Mesh(mesh::MeshCommand),
    /// Area, volume and curvature integrals of the limit surface of a control mesh.
    Geometry(geometry::GeometryArgs),
    /// Energies (reduced by 8πB_f) of a vesicle at the shape of a control mesh.
    Energy(energy::EnergyArgs),
    /// Equilibrium shape (Newton-KKT) at a reduced volume v̄, from an ellipsoid or,
    /// with a solid, from the flat-cap shape.
    Solve(solve::SolveArgs),
    /// Follow a branch of equilibria in v̄ (or in t̄, β, ν, c̄0 at fixed v̄) by
    /// pseudo-arclength continuation, through folds, locating folds and branch points;
    /// every state goes to a run file.
    Trace(Box<trace::TraceArgs>),
    /// Run the validation studies and write validation/RESULTS.md.
    Validate(validate::ValidateArgs),
    /// Picture (PNG) of a stored state, coloured by H, K, the strain or the solid.
    Render(render::RenderArgs),
    /// Branch diagram (PNG) of one or more runs from their branch tables.
    Plot(plot::PlotArgs),
    /// The lowest eigenvalues of the constrained Hessian at a stored state.
    Stability(stability::StabilityArgs),
    /// Where the energies of two traced branches cross in v̄ (a first-order
    /// transition), or which one is lower where both exist.
    Compare(compare::CompareArgs),
    /// Shape features and class (roll, edge-fold, polygonal-fold, crumple, wrinkle,
    /// cap) of a stored state's solid domain.
    Analyze(analyze::AnalyzeArgs),
    /// What a run file holds: recipe, states, special points, trace segments,
    /// completeness.
    Info(info::InfoArgs),
    /// Parameter studies: plan a campaign file into jobs, run them here or on Slurm,
    /// follow them, collect every state into one table.
    #[command(subcommand)]
    Campaign(campaign::CampaignCommand),
}

/// Why a subcommand failed: a user error of the library, or an equilibrium solve that
/// did not converge (kept apart because a [`Failure`] is not an input mistake, but must
/// reach the user the same way: `error: ...`, exit code 2, never a report).
#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    #[error(transparent)]
    Input(#[from] vesicle::error::Error),
    #[error(
        "the Newton solve did not converge: {failure} (last relative residual {last_residual:e})"
    )]
    NotConverged {
        failure: Box<Failure>,
        last_residual: f64,
    },
    /// The solve ended at a state that is a stationary point of a stabilized problem
    /// whose stabilization could not be brought down, not an equilibrium of the
    /// physical energy: its report (with `converged` false) is still printed, so that a
    /// script sees the numbers, but the exit code is [`NOT_AN_EQUILIBRIUM`].
    #[error("{reason}")]
    NotAnEquilibrium {
        report: Box<report::Report>,
        reason: String,
    },
}

/// The layers' own errors reach the command line through the crate-wide error.
macro_rules! input_error {
    ($($from:ty),*) => {$(
        impl From<$from> for CommandError {
            fn from(e: $from) -> Self {
                CommandError::Input(e.into())
            }
        }
    )*};
}
input_error!(
    vesicle::io::IoError,
    vesicle::model::ModelError,
    vesicle::checks::OutOfRange,
    vesicle::numerics::continuation::ContinuationError
);

impl From<Failure> for CommandError {
    fn from(failure: Failure) -> Self {
        // Not every reason carries a residual (a failed factorization does not), but the
        // history always ends with the last iterate's.
        let last_residual = failure.history.last().map_or(f64::NAN, |h| h.residual);
        CommandError::NotConverged {
            failure: Box::new(failure),
            last_residual,
        }
    }
}

/// Runs the command line of this process and returns its exit code.
pub fn run() -> ExitCode {
    // Clap prints its own usage errors and exits with its code (2), or 0 for --help.
    // The matches are kept beside the parsed arguments: a scene file's value is
    // overridden only by a flag the user actually gave, not by a flag's default.
    let matches = Cli::command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    let sub = matches
        .subcommand()
        .map_or(&matches, |(_, sub_matches)| sub_matches);
    let report: std::result::Result<Report, CommandError> = match &cli.command {
        Command::Mesh(command) => mesh::run(command).map_err(Into::into),
        Command::Geometry(args) => geometry::run(args, &Layers::flags(sub)).map_err(Into::into),
        Command::Energy(args) => energy::run(args, &Layers::flags(sub)).map_err(Into::into),
        Command::Solve(args) => solve::run(args, sub),
        Command::Trace(args) => trace::run(args, sub),
        Command::Validate(args) => validate::run(args).map_err(Into::into),
        Command::Render(args) => render::run(args).map_err(Into::into),
        Command::Plot(args) => plot::run(args).map_err(Into::into),
        Command::Stability(args) => stability::run(args).map_err(Into::into),
        Command::Compare(args) => compare::run(args).map_err(Into::into),
        Command::Analyze(args) => analyze::run(args, cli.json).map_err(Into::into),
        Command::Info(args) => info::run(args).map_err(Into::into),
        Command::Campaign(command) => campaign::run(command).map_err(Into::into),
    };
    match report.and_then(|r| Ok(r.print(cli.json, cli.verbose)?)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(CommandError::NotAnEquilibrium { report, reason }) => {
            let _ = writeln!(std::io::stderr(), "error: {reason}");
            match report.print(cli.json, cli.verbose) {
                Ok(()) => ExitCode::from(NOT_AN_EQUILIBRIUM),
                Err(error) => {
                    let _ = writeln!(std::io::stderr(), "error: {error}");
                    ExitCode::from(FAILURE)
                }
            }
        }
        Err(error) => {
            // Nothing sensible is left to do if stderr itself is gone.
            let _ = writeln!(std::io::stderr(), "error: {error}");
            ExitCode::from(FAILURE)
        }
    }
}

/// Where an input's value comes from: a flag the user gave wins over the scene file,
/// which wins over the flag's default (see [`vesicle::io::scene`]).
pub struct Layers<'a> {
    matches: &'a ArgMatches,
    pub scene: Option<&'a Scene>,
}

impl<'a> Layers<'a> {
    /// Only the command line (a subcommand that reads no scene).
    pub fn flags(matches: &'a ArgMatches) -> Self {
        Layers {
            matches,
            scene: None,
        }
    }
    pub fn with_scene(matches: &'a ArgMatches, scene: Option<&'a Scene>) -> Self {
        Layers { matches, scene }
    }
    /// The user wrote the flag whose clap id (its field name) is `id`.
    pub fn given(&self, id: &str) -> bool {
        self.matches.value_source(id) == Some(ValueSource::CommandLine)
    }
    /// A flag with a default: its value if given, else the scene's, else the default.
    pub fn pick<T>(&self, id: &str, flag: T, scene: Option<T>) -> T {
        match scene {
            Some(value) if !self.given(id) => value,
            _ => flag,
        }
    }
}

/// The control mesh to read.
#[derive(Args, Debug)]
pub struct MeshInput {
    /// Control mesh (.off or .ply): closed, oriented, genus 0, faces counter-clockwise
    /// seen from outside (or `mesh` in the scene file).
    #[arg(long, value_name = "FILE")]
    pub mesh: Option<PathBuf>,
}

impl MeshInput {
    /// The mesh path from the flag or the scene.
    pub fn path(&self, layers: &Layers) -> Result<PathBuf> {
        self.mesh
            .clone()
            .or_else(|| layers.scene.and_then(|s| s.mesh.clone()))
            .ok_or(Error::Missing {
                field: "mesh",
                how: "--mesh FILE (or mesh = \"FILE\" in the scene file)",
            })
    }
    /// Reads and validates the mesh (every problem is reported with the file's name).
    pub fn load(&self, layers: &Layers) -> Result<(PathBuf, TriMesh)> {
        let path = self.path(layers)?;
        let mesh = read_mesh(&path)?;
        Ok((path, mesh))
    }
}

/// The solid domain, if any.
#[derive(Args, Debug)]
pub struct SolidInput {
    /// Solid area fraction Φ = A_s0/A in (0, 1/3): a solid cap around +z, in the
    /// flat-cap initial shape (the mesh must then be a unit-sphere control mesh).
    /// Without it the vesicle is a pure fluid.
    #[arg(long, value_name = "PHI", allow_negative_numbers = true)]
    pub solid_fraction: Option<f64>,
}

impl SolidInput {
    /// The solid fraction, checked against its range.
    pub fn validated(&self) -> Result<Option<f64>> {
        Ok(self.solid_fraction.map(check_solid_fraction).transpose()?)
    }
}

/// The quadrature rule of the elements.
#[derive(Args, Debug)]
pub struct QuadratureInput {
    /// Polynomial degree of the Dunavant rule on each element (1, 2, 4, 5 or 6);
    /// elements at extraordinary vertices get a composite rule on top.
    #[arg(long, value_name = "D", default_value_t = Parameters::default().quadrature_degree)]
    pub quadrature_degree: u32,
}

impl QuadratureInput {
    pub fn rule(&self) -> Result<TriangleRule> {
        Ok(TriangleRule::dunavant(self.quadrature_degree)?)
    }
}

/// The physical parameters of a vesicle, in the reduced groups of docs/conventions.md.
#[derive(Args, Debug)]
pub struct ParameterInput {
    #[command(flatten)]
    pub solid: SolidInput,
    /// Reduced elastic thickness t̄ = sqrt(B_s/Y)/R of the solid, in (0, 10].
    #[arg(long, value_name = "T", allow_negative_numbers = true,
          default_value_t = Parameters::default().tbar)]
    pub tbar: f64,
    /// Bending ratio β = B_s/B_f, in (0, 1e4).
    #[arg(long, value_name = "B", allow_negative_numbers = true,
          default_value_t = Parameters::default().beta)]
    pub beta: f64,
    /// Poisson ratio ν of the solid, in (-1, 1) (the parameter `poisson`; the paper
    /// gives none).
    #[arg(long, visible_alias = "poisson", value_name = "NU",
          allow_negative_numbers = true, default_value_t = Parameters::default().poisson)]
    pub nu: f64,
    /// Reduced spontaneous curvature c̄0 = c0 R (preferred 2H, on fluid and solid);
    /// with the outward normal a sphere of radius R0 prefers c0 = -2/R0.
    #[arg(long, value_name = "C", allow_negative_numbers = true,
          default_value_t = Parameters::default().spontaneous_curvature)]
    pub spontaneous_curvature: f64,
    #[command(flatten)]
    pub quadrature: QuadratureInput,
    /// Quadrature of the solid's membrane (strain) term alone: `full` (the rule of
    /// every term), `reduced` (one point per element) or `vertex` (the limit points of
    /// the control vertices with a share of the full rule that holds spurious modes:
    /// no membrane locking of thin solids; for t̄ below about 1e-3).
    #[arg(long, value_name = "Q", value_parser = parse_choice::<MembraneQuadrature>,
          default_value_t = Parameters::default().membrane_quadrature)]
    pub membrane_quadrature: MembraneQuadrature,
    /// How the fluid's control points move: `stabilized` (freely, with the Newton
    /// solver's tangential penalty, which biases the state) or `radial` (along their
    /// rays from the origin: no penalty, the same state by any path; star-shaped
    /// shapes only) or `ale` (along their normals, placed on the surface by a
    /// harmonic spring net, both solved at once: no penalty, no rays for a
    /// composite's rim to cross, energies of first order in h; composites and
    /// `solve` only).
    #[arg(long, value_name = "M", value_parser = parse_choice::<FluidMotion>,
          default_value_t = Parameters::default().fluid_motion)]
    pub fluid_motion: FluidMotion,
}

/// A named choice (`--membrane-quadrature`, `--fluid-motion`): the error names the
/// field and its allowed values.
fn parse_choice<T>(s: &str) -> std::result::Result<T, String>
where
    T: std::str::FromStr<Err = vesicle::model::ModelError>,
{
    s.parse()
        .map_err(|e: vesicle::model::ModelError| e.to_string())
}

impl ParameterInput {
    /// The parameters as given: flags over the scene's `[parameters]` over the
    /// defaults, not validated (for comparing with a stored run's).
    pub fn merged(&self, layers: &Layers) -> Parameters {
        let scene = layers.scene.and_then(|s| s.parameters);
        Parameters {
            solid_fraction: self
                .solid
                .solid_fraction
                .or(scene.and_then(|p| p.solid_fraction)),
            tbar: layers.pick("tbar", self.tbar, scene.map(|p| p.tbar)),
            beta: layers.pick("beta", self.beta, scene.map(|p| p.beta)),
            poisson: layers.pick("nu", self.nu, scene.map(|p| p.poisson)),
            spontaneous_curvature: layers.pick(
                "spontaneous_curvature",
                self.spontaneous_curvature,
                scene.map(|p| p.spontaneous_curvature),
            ),
            quadrature_degree: layers.pick(
                "quadrature_degree",
                self.quadrature.quadrature_degree,
                scene.map(|p| p.quadrature_degree),
            ),
            membrane_quadrature: layers.pick(
                "membrane_quadrature",
                self.membrane_quadrature,
                scene.map(|p| p.membrane_quadrature),
            ),
            fluid_motion: layers.pick(
                "fluid_motion",
                self.fluid_motion,
                scene.map(|p| p.fluid_motion),
            ),
        }
    }

    /// The merged parameters, validated (the error names the first field out of
    /// range).
    pub fn parameters(&self, layers: &Layers) -> Result<Parameters> {
        let parameters = self.merged(layers);
        // A pure fluid has no solid: silently ignoring a solid flag would hide a
        // forgotten --solid-fraction.
        if parameters.solid_fraction.is_none() {
            for (id, flag) in [("tbar", "--tbar"), ("beta", "--beta"), ("nu", "--nu")] {
                if layers.given(id) {
                    return Err(Error::NeedsSolid { flag });
                }
            }
        }
        parameters.validate()?;
        Ok(parameters)
    }
}

/// The initial shape on a control mesh: with a solid fraction the flat-cap shape and its
/// solid domain (the mesh must be a control mesh of the unit sphere), else the mesh itself.
pub fn initial_shape(
    mesh: &TriMesh,
    solid_fraction: Option<f64>,
) -> Result<(TriMesh, Option<SolidDomain>)> {
    Ok(match solid_fraction {
        Some(phi) => {
            let (shape, domain) = flat_cap_start(mesh, phi)?;
            (shape, Some(domain))
        }
        None => (mesh.clone(), None),
    })
}

/// A path as the user wrote it, for messages and reports.
pub fn shown(path: &Path) -> String {
    path.display().to_string()
}

/// Refuses to replace an existing output unless `--force` was given, and never lets
/// the output be one of the inputs (`--force` would otherwise turn a run file into a
/// picture).
pub fn check_overwrite(path: &Path, force: bool, inputs: &[PathBuf]) -> Result<()> {
    check_not_an_input(path, inputs)?;
    if path.exists() && !force {
        return Err(Error::WouldOverwrite { path: shown(path) });
    }
    Ok(())
}

/// Refuses an output that is one of the files read (compared as canonical paths, so
/// `./run.h5` and `run.h5` are the same file), whatever `--force` says: replacing it
/// would lose what was read from it.
pub fn check_not_an_input(path: &Path, inputs: &[PathBuf]) -> Result<()> {
    let same = |input: &PathBuf| matches!((path.canonicalize(), input.canonicalize()), (Ok(a), Ok(b)) if a == b);
    if inputs.iter().any(same) {
        return Err(Error::Parameter {
            field: "out",
            value: shown(path),
            allowed: "a file other than the run files read",
        });
    }
    Ok(())
}

/// A stored state of a run file: state `k`, or the last one when none is asked for.
/// A run without states and an index out of range are the reader's errors.
pub fn stored_state(path: &Path, k: Option<usize>) -> Result<(RunFile, StoredState)> {
    let run = RunFile::open(path)?;
    let k = k.unwrap_or(run.n_states().saturating_sub(1));
    let state = run.state(k)?;
    Ok((run, state))
}

/// The reduced groups of a state as picture text (the bitmap font has no macron:
/// v̄, Ē, γ̄ are spelled as their definitions).
pub fn state_caption(state: &StoredState) -> String {
    let s = &state.scalars;
    format!(
        "state {}   v = {}   E/8πB_{{f}} = {}   γR^{{2}}/B_{{f}} = {}",
        state.index,
        significant(s.vbar),
        significant(s.energy),
        significant(s.tension)
    )
}

/// Four significant digits, positional for ordinary magnitudes (for picture text).
pub fn significant(x: f64) -> String {
    let m = x.abs();
    if m == 0.0 || !(1e-3..1e5).contains(&m) {
        return format!("{x:.3e}");
    }
    let decimals = (3 - m.log10().floor() as i32).max(0) as usize;
    format!("{x:.decimals$}")
}
