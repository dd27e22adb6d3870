//! Units and meaning of every name a run file uses, and the two helpers that attach
//! them, so that a file read without this program says what each number is.
//!
//! - Every **dataset** gets the string attributes `units` and `description` when it is
//!   written ([`describe_dataset`], called by the writer's one dataset helper).
//! - HDF5 attributes cannot carry attributes, so every **attribute** name used
//!   anywhere in the file (root, `/start`, the states, `/analysis`, ...) gets one entry
//!   `/quantities/<name>`: a scalar string dataset holding the description, with the
//!   same `units` and `description` attributes ([`register_attribute`], called by the
//!   writer's one attribute helper). The meaning of `states/000003.attrs["energy"]` is
//!   `quantities/energy.attrs["units"]`.
//!
//! A name means one thing throughout the file (the branch column `vbar`, the state
//! attribute `vbar` and the special-point column `vbar` are the same quantity), so the
//! catalogue is keyed by name alone. Units are those of docs/conventions.md: lengths
//! in mesh units with B_f = 1, reduced groups named by the scale they are measured in
//! (`8πB_f` for Ē = E/(8πB_f), `B_f/R^2` for γ̄ = γR²/B_f, ...), `1` for a pure number.
//! Writing a name that is not in [`CATALOGUE`] is an error naming it: code that adds
//! a dataset or a scalar to the run file adds its row here.

use hdf5_metno as h5;

/// Units and meaning of one name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Meaning {
    pub units: &'static str,
    pub description: &'static str,
}

/// Group of the meanings of attribute names.
pub const QUANTITIES: &str = "quantities";

const LEN: &str = "mesh unit";
const AREA: &str = "mesh unit^2";
const ONE: &str = "1";
const TEXT: &str = "text";
const COUNT: &str = "count";
const INDEX: &str = "index";
const FLAG: &str = "0/1";
const ENERGY: &str = "8πB_f";
const TENSION: &str = "B_f/R^2";
const EIGEN: &str = "B_f/R^4";

/// (name, units, description) of every name of the run file.
pub const CATALOGUE: &[(&str, &str, &str)] = &[
    // Root attributes.
    ("format", TEXT, "format name, `vesicle-run`"),
    ("format_version", INDEX, "version of the layout of docs/hdf5-layout.md"),
    ("program_version", TEXT, "version of the vesicle program that wrote the file"),
    ("git_commit", TEXT, "commit the writing program was built from (`-dirty`: modified sources)"),
    ("command_line", TEXT, "the command that created the file"),
    ("complete", FLAG, "1 once the run finished; 0 while it runs or after it was killed"),
    ("n_states", COUNT, "finished states /states/000000 ... /states/{n_states-1}"),
    ("units", TEXT, "summary of the units of the scalars (every dataset's own `units` attribute and /quantities say the same per name)"),
    ("solid_fraction", ONE, "Φ = A_s0/A, the solid's share of the reference area"),
    ("tbar", ONE, "t̄ = sqrt(B_s/Y)/R, reduced thickness of the solid"),
    ("beta", ONE, "β = B_s/B_f, bending stiffness ratio solid/fluid"),
    ("poisson", ONE, "ν, Poisson ratio of the solid"),
    ("spontaneous_curvature", ONE, "c̄0 = c0 R, reduced spontaneous curvature"),
    ("quadrature_degree", INDEX, "Dunavant degree of the element quadrature"),
    ("membrane_quadrature", TEXT, "`full` (membrane on the main rule), `reduced` (one point per element) or `vertex` (the control vertices' limit points with a share of the main rule)"),
    ("fluid_motion", TEXT, "`stabilized` (fluid control points free, tangential penalty) or `radial` (fluid control points on their rays from the origin, no penalty) or `ale` (along their normals, placed by a harmonic spring net, no penalty; composites only)"),
    ("mesh", TEXT, "the control mesh as named on the command line"),
    ("mesh_level", INDEX, "icosphere level L of the control net (10·4^L + 2 vertices)"),
    ("refinements", COUNT, "global Loop subdivisions of the vesicle built on the input mesh"),
    ("init", TEXT, "the start as given: flat-cap, sphere, prolate, oblate or FILE:K (a stored state)"),
    ("init_run", TEXT, "with a stored-state start: the run file, relative to this file's directory"),
    ("init_run_absolute", TEXT, "with a stored-state start: the run file's absolute path when this file was created"),
    ("init_state", INDEX, "with a stored-state start: the state of `init_run` the run started from"),
    ("aspect", ONE, "aspect ratio of the ellipsoid a fluid run started on"),
    ("radius", LEN, "R = sqrt(A/4π), A = A_f0 + A_s0 the reference area"),
    ("total_area", AREA, "A = A_f0 + A_s0, the reference area"),
    ("fluid_area_target", AREA, "A_f0, the fluid area held fixed in every state"),
    ("tolerance", ONE, "relative residual tolerance of the Newton solves"),
    ("max_iterations", COUNT, "iteration limit of the Newton solves"),
    ("n_special_points", COUNT, "located special points: rows of /special_points and groups of /special_point_states"),
    ("n_trace_segments", COUNT, "trace invocations that wrote to the file: groups /trace_segments/000000 ..."),
    ("n_vertices", COUNT, "N, control vertices"),
    ("n_refined_vertices", COUNT, "vertices of the once-refined sampling mesh (N + edges)"),
    ("first_state", INDEX, "first state a column or segment holds"),
    // /mesh.
    ("faces", INDEX, "control-mesh faces (vertex indices), counter-clockwise seen from outside"),
    ("face_is_solid", FLAG, "1 on the solid's control faces"),
    ("input_points", LEN, "the control mesh as read (the recipe, before flat cap, ellipsoid or refinement)"),
    ("input_faces", INDEX, "faces of the input mesh (only when refined)"),
    (
        "input_face_is_solid",
        FLAG,
        "1 on the solid faces of the input net (only for a labelled composite net)",
    ),
    ("reference_points", LEN, "initial control net: the flat-cap start (the solid's stress-free reference), a fluid's start shape"),
    ("refined_triangles", INDEX, "once-Loop-refined triangulation of the sampled fields; face f has children 4f ... 4f+3"),
    ("refined_solid", FLAG, "1 on the solid's refined triangles"),
    ("boundary_edges", INDEX, "refined edges between a solid and a fluid triangle, oriented as in the solid one"),
    // States (and /start, /special_point_states).
    ("control_points", LEN, "control points X of the Loop surface (bitwise as solved)"),
    ("gamma", "B_f/mesh unit^2", "γ, the fluid-area multiplier (tension), unreduced: the exact restart value"),
    ("P", "B_f/mesh unit^3", "P, the volume multiplier (overpressure), unreduced: the exact restart value"),
    ("anchor_points", LEN, "anchor of the final stabilization level of the solve (exact restarts)"),
    ("anchor_theta", ONE, "stiffness factor of the final stabilization level (exact restarts)"),
    ("anchor_mean_diagonal", "B_f/mesh unit^2", "mean stiffness diagonal that scales the stabilization (exact restarts)"),
    ("limit_points", LEN, "limit-surface points of the control vertices"),
    ("surface_points", LEN, "limit-surface points at the refined mesh's vertices (XDMF geometry)"),
    ("normals", ONE, "outward unit normal of the limit surface at the refined mesh's vertices"),
    ("displacement", LEN, "surface_points minus those of state 0 (for readers that keep state 0's geometry)"),
    ("H", "1/mesh unit", "mean curvature H (−1/R on a sphere, outward normal); times `radius` it is the reduced H·R that `vesicle render` shows"),
    ("K", "1/mesh unit^2", "Gaussian curvature K; times radius^2 it is the reduced K·R² that `vesicle render` shows"),
    ("strain_norm", ONE, "‖ε‖ = sqrt(tr ε²) of the Green–Lagrange strain against the flat reference, 0 on the fluid"),
    ("eigenvalues", EIGEN, "lowest eigenvalues λ̄ = λR⁴/B_f of the physical constrained Hessian, ascending"),
    // State scalars (attributes of a state, columns of /branch).
    ("vbar_target", "4πR^3/3", "the reduced volume v̄ the solve was asked for"),
    ("vbar", "4πR^3/3", "reduced volume v̄ = V/(4πR³/3)"),
    ("energy", ENERGY, "Ē = (E_bend + E_strain)/(8πB_f), total energy"),
    ("bending", ENERGY, "E_bend/(8πB_f), bending energy"),
    ("strain", ENERGY, "E_strain/(8πB_f), strain energy of the solid (an energy; the per-vertex strain is `strain_norm`)"),
    ("tension", TENSION, "γ̄ = γR²/B_f, reduced tension"),
    ("strain_tension", "Y Φ", "γ̃ = γ/(YΦ) = t̄²γ̄/(βΦ), tension against the solid's stretching modulus"),
    ("pressure", "B_f/R^3", "P̄ = PR³/B_f, reduced overpressure"),
    ("n_neg", COUNT, "negative eigenvalues of the physical constrained Hessian (0: stable)"),
    ("stable", FLAG, "1 if n_neg = 0"),
    ("iterations", COUNT, "Newton steps of the solve"),
    ("residual", ONE, "final relative residual of the solve"),
    ("fluid_area", AREA, "A_f, the fluid area"),
    ("solid_area_fraction", ONE, "A_s/(A_f + A_s), the solid's share of the current area"),
    ("tangential_residual", ONE, "relative force left unbalanced across the fluid's surface directions: carried by the stabilization (fluid_motion = stabilized) or across the rays (radial, a discretization error); absent in older files"),
    ("stabilization_energy", ENERGY, "S/(8πB_f), energy of the fluid's tangential stabilization at the state (0 for radial fluid motion); absent in older files"),
    ("residual_floor", ONE, "the round-off floor of the residual at the state, ε‖|K||x|‖ relative as `residual`: the force that rounding the positions leaves at the exact equilibrium; a stiff solid's state is converged when it stagnates below it; absent in older files"),
    ("arclength", ONE, "scaled pseudo-arclength of the trace from its first state (≈ RMS displacement in units of R, plus δv̄)"),
    ("lowest_eigenvalue", EIGEN, "lowest eigenvalue λ̄ = λR⁴/B_f of the physical constrained Hessian"),
    // /special_points and /special_point_states.
    ("kind", INDEX, "0 fold, 1 branch point, 2 crossing"),
    ("step", INDEX, "the accepted trace step after which the point was found"),
    ("state_before", INDEX, "the stored state just before the point"),
    ("n_neg_before", COUNT, "stability count before the point (−1: unknown)"),
    ("n_neg_after", COUNT, "stability count after the point (−1: unknown)"),
    ("located", FLAG, "1 if the location met its tolerance"),
    ("vbar_error", "4πR^3/3", "estimated error of the point's v̄ (0 in a trace in another parameter: v̄ is held)"),
    ("eigenvalue", EIGEN, "test function at the point: the crossing eigenvalue λ̄ of a branch point, the scaled dv̄/ds of a fold (0 if not measured)"),
    ("eigenvalue_known", FLAG, "1 if `eigenvalue` was measured"),
    ("tangent", ONE, "unit tangent of the traced branch at the point, unknowns x0 y0 z0 ... γ P"),
    ("tangent_vbar", ONE, "dλ/ds of the tangent, λ the continuation variable (v̄, or the continuation_parameter or its logarithm)"),
    ("null_vectors", ONE, "null vectors of the physical constrained Hessian at the point, unknowns x0 y0 z0 ... γ P"),
    ("null_eigenvalues", EIGEN, "eigenvalues λ̄ of the null vectors"),
    ("null_residuals", EIGEN, "residual bounds of the null vectors' eigenvalues"),
    // /trace_segments.
    ("ds", ONE, "first step length of the segment (scaled arclength)"),
    ("ds_min", ONE, "smallest step length before the trace gives up"),
    ("ds_max", ONE, "largest step length"),
    ("vbar_end", "4πR^3/3", "the v̄ the segment traced towards"),
    ("continuation_parameter", TEXT, "the parameter the trace follows: vbar (its column is vbar_target), tbar, beta, poisson or spontaneous_curvature (the /branch and /special_points column of that name; the root attribute of that name is the start's value); absent in older files: vbar"),
    ("continuation_logarithmic", FLAG, "1 if the continuation variable was ln of the parameter (arclength and steps in ln p)"),
    ("parameter_end", ONE, "the value of continuation_parameter (not v̄) the segment traced towards"),
    ("tbar_error", ONE, "estimated error of the point's t̄"),
    ("beta_error", ONE, "estimated error of the point's β"),
    ("poisson_error", ONE, "estimated error of the point's ν"),
    ("spontaneous_curvature_error", ONE, "estimated error of the point's c̄0"),
    ("max_steps", COUNT, "accepted steps the segment was allowed"),
    ("resumed", FLAG, "1 if the segment continued the file's previous one (--resume)"),
    ("from", TEXT, "where the segment started: a state, a branch point or a shape"),
    ("from_run", TEXT, "run file the segment started from, relative to this file's directory"),
    ("from_run_absolute", TEXT, "run file the segment started from, absolute path when written"),
    ("settings", TEXT, "every continuation setting of the segment, as JSON"),
    // /analysis (vesicle analyze --store).
    ("class", TEXT, "shape class: roll, edge-fold, polygonal-fold, crumple, wrinkle, cap"),
    ("class_code", INDEX, "shape class 0 ... 5 in the order of `class`"),
    ("margin", ONE, "smallest relative distance of a deciding feature from its threshold"),
    ("solid_radius", LEN, "W = sqrt(A_s0/π)"),
    ("solid_radius_over_r", ONE, "W/R"),
    ("mean_abs_h_r", ONE, "⟨|H|⟩R on the solid"),
    ("mean_abs_k_r2", ONE, "⟨|K|⟩R² on the solid"),
    ("strain_fraction", ONE, "E_strain/E"),
    ("turning_angle", "rad", "turning angle of the solid's mid-line"),
    ("bend_direction", "rad", "ψ, bend direction from the reference's x axis"),
    ("principal_bend_1_r", ONE, "first principal bend of the solid times R"),
    ("principal_bend_2_r", ONE, "second principal bend of the solid times R"),
    ("wrinkle_length_over_w", ONE, "L/W, radial extent of the wrinkles"),
    ("wrinkle_onset_over_w", ONE, "r/W where the wrinkles start"),
    ("wrinkle_number", ONE, "dominant azimuthal mode of the wrinkles"),
    ("mode_concentration", ONE, "share of the dominant mode in the wrinkle spectrum"),
    ("max_wrinkle_slope", ONE, "largest wrinkle slope"),
    ("max_nonaxisymmetry", ONE, "largest non-axisymmetric share of the deflection"),
    ("max_mode", INDEX, "M, highest azimuthal mode of the spectra"),
    ("rim_median_kappa_r", ONE, "median fluid-side rim curvature κR"),
    ("rim_peaks", COUNT, "peaks of the rim curvature"),
    ("crumples", COUNT, "crumples of the solid"),
    ("crumple_max_k_w2", ONE, "largest |K|W² of a crumple"),
    ("profile_r", ONE, "r/W of the material circles"),
    ("profile_amplitude", ONE, "deflection amplitude a(r)/W"),
    ("profile_slope", ONE, "slope s(r)"),
    ("profile_nonaxisymmetry", ONE, "non-axisymmetric share t(r)"),
    ("profile_mode", INDEX, "dominant mode m(r)"),
    ("profile_concentration", ONE, "share of the dominant mode q(r)"),
    ("spectra", ONE, "a_m(r)/W, m = 0 ... M, one row per material circle"),
    ("rim_phi", "rad", "material azimuth of the fluid-side rim samples"),
    ("rim_kappa_r", ONE, "rim curvature κR"),
    ("rim_h_r", ONE, "HR at the rim"),
    ("rim_k_r2", ONE, "KR² at the rim"),
    ("peak_phi", "rad", "azimuth of the rim-curvature peaks"),
    ("peak_ratio", ONE, "κ/median of the rim-curvature peaks"),
    ("crumple_ring_k_w2", ONE, "KW² on the material circle r = 0.9W"),
];

/// The meaning of `name`, `None` for a name the catalogue lacks.
pub fn meaning(name: &str) -> Option<Meaning> {
    CATALOGUE
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|&(_, units, description)| Meaning { units, description })
}

fn known(name: &str) -> h5::Result<Meaning> {
    meaning(name).ok_or_else(|| {
        h5::Error::from(format!(
            "`{name}` has no units and description: add it to the catalogue of \
             src/io/run_file/meaning.rs"
        ))
    })
}

fn text(value: &str) -> h5::Result<h5::types::VarLenUnicode> {
    value
        .parse()
        .map_err(|e| h5::Error::from(format!("text `{value}`: {e}")))
}

fn set_text(loc: &h5::Location, name: &str, value: &str) -> h5::Result<()> {
    let value = text(value)?;
    let attr = if loc.attr_names()?.iter().any(|n| n == name) {
        loc.attr(name)?
    } else {
        loc.new_attr::<h5::types::VarLenUnicode>()
            .shape(())
            .create(name)?
    };
    attr.write_scalar(&value)
}

/// Writes `units` and `description` of the dataset's own name onto it.
pub fn describe_dataset(ds: &h5::Dataset, name: &str) -> h5::Result<()> {
    let m = known(name)?;
    set_text(ds, "units", m.units)?;
    set_text(ds, "description", m.description)
}

/// Makes sure `/quantities/<name>` describes the attribute `name` of the file of `loc`.
pub fn register_attribute(loc: &h5::Location, name: &str) -> h5::Result<()> {
    let m = known(name)?;
    let root = loc.file()?;
    let group = match root.group(QUANTITIES) {
        Ok(g) => g,
        Err(_) => root.create_group(QUANTITIES)?,
    };
    if group.link_exists(name) {
        return Ok(());
    }
    let ds = group
        .new_dataset::<h5::types::VarLenUnicode>()
        .shape(())
        .create(name)?;
    ds.write_scalar(&text(m.description)?)?;
    set_text(&ds, "units", m.units)?;
    set_text(&ds, "description", m.description)
}
