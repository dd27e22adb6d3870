//! The campaign file (TOML): a base scene, a parameter grid and the recipe run at
//! every grid point.
//!
//! ```toml
//! name = "tbar-study"                  # optional; default: the file's stem
//! scene = "../scenes/composite.toml"   # optional base scene, relative to this file
//! mesh = "../icosphere-3.off"          # optional: the control mesh (else the scene's)
//!
//! [grid]                               # every key optional; at least one present
//! solid_fraction = [0.1, 0.15]         # a list ...
//! tbar = { from = 1e-3, to = 1e-1, count = 3 }   # ... or a range (log-spaced by default,
//!                                                #     spacing = "linear" for even steps)
//! beta = [1.0]
//! poisson = [0.3]
//! spontaneous_curvature = [0.0]
//! mesh = ["../icosphere-3.off", "../icosphere-4.off"]   # net resolution
//!
//! [[steps]]
//! name = "start"                       # letters, digits, '-' and '_'
//! command = "solve"                    # solve | trace | analyze
//! args = ["--vbar", "0.95"]
//!
//! [[steps]]
//! name = "deflate"
//! command = "trace"
//! args = ["--from", "{start}", "--vbar-end", "0.85"]   # {start}: that step's run file
//!
//! [[steps]]
//! name = "shapes"
//! command = "analyze"
//! args = ["{deflate}", "--all", "--store"]
//! ```
//!
//! A step depends on every step whose `{name}` its arguments use, and on the steps
//! listed in `after`. Steps with no dependency ("roots") of a command that builds a
//! vesicle (`solve`, `trace`) get the grid point's parameters as flags (`--scene`,
//! `--mesh`, `--solid-fraction`, `--tbar`, `--beta`, `--nu`, `--spontaneous-curvature`:
//! only those the file sets); a later step takes them from the run file it starts from.
//! Every table refuses unknown keys, and every error names the key and its line.

use crate::error::{Error, Result};
use crate::io::Scene;
use crate::model::Parameters;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// The subcommands a step may name, with whether they build a vesicle from the
/// physical parameters and write a run file (`-o`).
pub const COMMANDS: [(&str, bool); 3] = [("solve", true), ("trace", true), ("analyze", false)];

/// The allowed names of [`COMMANDS`], for messages.
const COMMAND_NAMES: &str = "solve, trace, analyze";

/// Largest number of points in a range (a typo in `count` must not plan a million jobs).
const MAX_COUNT: usize = 10_000;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CampaignFile {
    name: Option<Spanned<String>>,
    scene: Option<Spanned<PathBuf>>,
    mesh: Option<Spanned<PathBuf>>,
    grid: Option<Spanned<GridFile>>,
    #[serde(default)]
    steps: Vec<Spanned<StepFile>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct GridFile {
    solid_fraction: Option<Spanned<Values>>,
    tbar: Option<Spanned<Values>>,
    beta: Option<Spanned<Values>>,
    #[serde(alias = "nu")]
    poisson: Option<Spanned<Values>>,
    spontaneous_curvature: Option<Spanned<Values>>,
    mesh: Option<Spanned<Vec<PathBuf>>>,
}

/// A list of values or a range.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum Values {
    List(Vec<f64>),
    Range(RangeFile),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RangeFile {
    from: f64,
    to: f64,
    count: usize,
    #[serde(default)]
    spacing: Spacing,
}

#[derive(Debug, Default, Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum Spacing {
    #[default]
    Log,
    Linear,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StepFile {
    name: String,
    command: String,
    #[serde(default)]
    args: Vec<String>,
    #[serde(default)]
    after: Vec<String>,
}

/// A physical parameter a grid may vary, in the order of job names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GridKey {
    SolidFraction,
    Tbar,
    Beta,
    Poisson,
    SpontaneousCurvature,
}

impl GridKey {
    pub const ALL: [GridKey; 5] = [
        GridKey::SolidFraction,
        GridKey::Tbar,
        GridKey::Beta,
        GridKey::Poisson,
        GridKey::SpontaneousCurvature,
    ];
    /// The key in the campaign file and the column of the collected table.
    pub fn name(self) -> &'static str {
        match self {
            GridKey::SolidFraction => "solid_fraction",
            GridKey::Tbar => "tbar",
            GridKey::Beta => "beta",
            GridKey::Poisson => "poisson",
            GridKey::SpontaneousCurvature => "spontaneous_curvature",
        }
    }
    /// The short prefix in a job name.
    pub fn short(self) -> &'static str {
        match self {
            GridKey::SolidFraction => "phi",
            GridKey::Tbar => "tbar",
            GridKey::Beta => "beta",
            GridKey::Poisson => "nu",
            GridKey::SpontaneousCurvature => "c0",
        }
    }
    /// The `vesicle solve` flag.
    pub fn flag(self) -> &'static str {
        match self {
            GridKey::SolidFraction => "--solid-fraction",
            GridKey::Tbar => "--tbar",
            GridKey::Beta => "--beta",
            GridKey::Poisson => "--nu",
            GridKey::SpontaneousCurvature => "--spontaneous-curvature",
        }
    }
    fn set(self, p: &mut Parameters, value: f64) {
        match self {
            GridKey::SolidFraction => p.solid_fraction = Some(value),
            GridKey::Tbar => p.tbar = value,
            GridKey::Beta => p.beta = value,
            GridKey::Poisson => p.poisson = value,
            GridKey::SpontaneousCurvature => p.spontaneous_curvature = value,
        }
    }
}

/// One step of the recipe.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub name: String,
    pub command: String,
    pub args: Vec<String>,
    /// The steps it needs, in file order (from `after` and the `{name}` arguments).
    pub after: Vec<String>,
    /// The step builds a vesicle and writes a run file.
    pub writes_run: bool,
}

/// A parsed and checked campaign.
#[derive(Clone, Debug)]
pub struct Campaign {
    pub name: String,
    /// Absolute paths (resolved against the campaign file's folder).
    pub scene: Option<PathBuf>,
    pub mesh: Option<PathBuf>,
    /// The values of every grid key the file sets, in [`GridKey::ALL`] order.
    pub grid: Vec<(GridKey, Vec<f64>)>,
    /// The meshes of the grid (net resolutions), if it sets them.
    pub meshes: Option<Vec<PathBuf>>,
    /// In dependency order (a step after every step it needs).
    pub steps: Vec<Step>,
}

/// One point of the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct GridPoint {
    pub values: Vec<(GridKey, f64)>,
    pub mesh: Option<PathBuf>,
}

impl GridPoint {
    /// The deterministic name of the point: its grid values, shortest round-trip
    /// decimal, e.g. `phi0.15_tbar0.001_mesh-icosphere-3`.
    pub fn name(&self) -> String {
        let mut parts: Vec<String> = self
            .values
            .iter()
            .map(|(k, v)| format!("{}{}", k.short(), v))
            .collect();
        if let Some(mesh) = &self.mesh {
            let stem = mesh.file_stem().map_or_else(String::new, |s| {
                s.to_string_lossy().replace(
                    |c: char| !c.is_ascii_alphanumeric() && c != '-' && c != '.',
                    "_",
                )
            });
            parts.push(format!("mesh-{stem}"));
        }
        if parts.is_empty() {
            "point".into()
        } else {
            parts.join("_")
        }
    }
}

fn scene_error(path: &Path, message: String) -> Error {
    Error::Campaign {
        path: path.display().to_string(),
        message,
    }
}

/// The 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    1 + text[..offset.min(text.len())].matches('\n').count()
}

impl Campaign {
    /// Reads, parses and checks a campaign file; every error names the file, the key
    /// and its line.
    pub fn read(path: &Path) -> Result<Campaign> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.display().to_string(),
            source,
        })?;
        let folder = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let folder = folder.canonicalize().map_err(|source| Error::Io {
            path: folder.display().to_string(),
            source,
        })?;
        let default_name = path
            .file_stem()
            .map_or("campaign".into(), |s| s.to_string_lossy().into_owned());
        Campaign::parse(&text, &folder, &default_name).map_err(|m| scene_error(path, m))
    }

    /// Parses campaign text; relative paths are resolved against `folder`.
    pub fn parse(
        text: &str,
        folder: &Path,
        default_name: &str,
    ) -> std::result::Result<Campaign, String> {
        let file: CampaignFile =
            toml::from_str(text).map_err(|e| e.to_string().trim_end().to_string())?;
        let at = |span: std::ops::Range<usize>| format!("line {}", line_of(text, span.start));
        let resolve = |p: &Path,
                       span: std::ops::Range<usize>,
                       key: &str|
         -> std::result::Result<PathBuf, String> {
            let full = folder.join(p);
            full.canonicalize().map_err(|e| {
                format!(
                    "{key} = \"{}\" ({}): cannot read {}: {e}",
                    p.display(),
                    at(span),
                    full.display()
                )
            })
        };
        let name = match &file.name {
            Some(n) => {
                check_name(n.get_ref()).map_err(|m| format!("name ({}): {m}", at(n.span())))?;
                n.get_ref().clone()
            }
            None => default_name
                .chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                        c
                    } else {
                        '_'
                    }
                })
                .collect(),
        };
        let scene = file
            .scene
            .as_ref()
            .map(|s| resolve(s.get_ref(), s.span(), "scene"))
            .transpose()?;
        let mut base = Parameters::default();
        if let Some(path) = &scene {
            let s = Scene::read(path).map_err(|e| e.to_string())?;
            if let Some(p) = s.parameters {
                base = p;
            }
        }
        let mesh = file
            .mesh
            .as_ref()
            .map(|m| resolve(m.get_ref(), m.span(), "mesh"))
            .transpose()?;

        let Some(grid_file) = &file.grid else {
            return Err(
                "[grid] is missing: a campaign varies at least one parameter \
                        (solid_fraction, tbar, beta, poisson, spontaneous_curvature or mesh)"
                    .into(),
            );
        };
        let g = grid_file.get_ref();
        let mut grid = Vec::new();
        for (key, values) in [
            (GridKey::SolidFraction, &g.solid_fraction),
            (GridKey::Tbar, &g.tbar),
            (GridKey::Beta, &g.beta),
            (GridKey::Poisson, &g.poisson),
            (GridKey::SpontaneousCurvature, &g.spontaneous_curvature),
        ] {
            let Some(values) = values else { continue };
            let where_ = format!("grid.{} ({})", key.name(), at(values.span()));
            let list = expand(values.get_ref()).map_err(|m| format!("{where_}: {m}"))?;
            for &v in &list {
                let mut p = base;
                if key != GridKey::SolidFraction && p.solid_fraction.is_none() {
                    // The range of a solid's parameter is checked on a composite.
                    p.solid_fraction = Some(0.1);
                }
                key.set(&mut p, v);
                p.validate().map_err(|e| format!("{where_}: {e}"))?;
            }
            grid.push((key, list));
        }
        let meshes = match &g.mesh {
            Some(m) => {
                if m.get_ref().is_empty() {
                    return Err(format!(
                        "grid.mesh ({}): the list is empty; give at least one mesh",
                        at(m.span())
                    ));
                }
                Some(
                    m.get_ref()
                        .iter()
                        .map(|p| resolve(p, m.span(), "grid.mesh"))
                        .collect::<std::result::Result<Vec<_>, _>>()?,
                )
            }
            None => None,
        };
        if grid.is_empty() && meshes.is_none() {
            return Err(format!(
                "[grid] ({}) is empty: set at least one of solid_fraction, tbar, beta, poisson, \
                 spontaneous_curvature, mesh",
                at(grid_file.span())
            ));
        }

        if file.steps.is_empty() {
            return Err("no [[steps]]: a campaign needs at least one step \
                        (command = \"solve\", \"trace\" or \"analyze\")"
                .into());
        }
        let mut steps: Vec<Step> = Vec::new();
        let names: Vec<&str> = file
            .steps
            .iter()
            .map(|s| s.get_ref().name.as_str())
            .collect();
        for spanned in &file.steps {
            let s = spanned.get_ref();
            let where_ = format!("steps \"{}\" ({})", s.name, at(spanned.span()));
            check_name(&s.name).map_err(|m| format!("{where_}: name: {m}"))?;
            if steps.iter().any(|t| t.name == s.name) {
                return Err(format!("{where_}: a second step of this name"));
            }
            let writes_run = COMMANDS
                .iter()
                .find(|(c, _)| *c == s.command)
                .map(|&(_, w)| w)
                .ok_or_else(|| {
                    format!(
                        "{where_}: command = \"{}\" is not one of the allowed values: {COMMAND_NAMES}",
                        s.command
                    )
                })?;
            let mut after = Vec::new();
            for dep in s
                .after
                .iter()
                .map(String::as_str)
                .chain(s.args.iter().flat_map(|a| placeholders(a)))
            {
                if !names.contains(&dep) {
                    return Err(format!(
                        "{where_}: depends on the unknown step \"{dep}\" (steps: {})",
                        names.join(", ")
                    ));
                }
                if !steps.iter().any(|t| t.name == dep) {
                    return Err(format!(
                        "{where_}: depends on the step \"{dep}\", which must come before it in the file"
                    ));
                }
                if !after.iter().any(|a| a == dep) {
                    after.push(dep.to_string());
                }
            }
            for a in &s.args {
                if a == "-o"
                    || a == "--out"
                    || a.starts_with("--out=")
                    || a == "--resume"
                    || a == "--force"
                {
                    return Err(format!(
                        "{where_}: args must not set {a}: the campaign chooses each job's output and resumes it"
                    ));
                }
            }
            steps.push(Step {
                name: s.name.clone(),
                command: s.command.clone(),
                args: s.args.clone(),
                after,
                writes_run,
            });
        }
        Ok(Campaign {
            name,
            scene,
            mesh,
            grid,
            meshes,
            steps,
        })
    }

    /// Every grid point, the last key varying fastest.
    pub fn points(&self) -> Vec<GridPoint> {
        let mut points = vec![GridPoint {
            values: Vec::new(),
            mesh: None,
        }];
        for (key, values) in &self.grid {
            points = points
                .into_iter()
                .flat_map(|p| {
                    values.iter().map(move |&v| {
                        let mut q = p.clone();
                        q.values.push((*key, v));
                        q
                    })
                })
                .collect();
        }
        if let Some(meshes) = &self.meshes {
            points = points
                .into_iter()
                .flat_map(|p| {
                    meshes.iter().map(move |m| GridPoint {
                        mesh: Some(m.clone()),
                        ..p.clone()
                    })
                })
                .collect();
        }
        points
    }
}

/// The step names `{name}` an argument refers to.
pub fn placeholders(arg: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = arg;
    while let Some(open) = rest.find('{') {
        let Some(close) = rest[open..].find('}') else {
            break;
        };
        out.push(&rest[open + 1..open + close]);
        rest = &rest[open + close + 1..];
    }
    out
}

fn check_name(name: &str) -> std::result::Result<(), String> {
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(format!(
            "\"{name}\" must be non-empty letters, digits, '-' and '_'"
        ));
    }
    Ok(())
}

/// The values of a list or range.
fn expand(values: &Values) -> std::result::Result<Vec<f64>, String> {
    let list = match values {
        Values::List(list) => {
            if list.is_empty() {
                return Err("the list is empty; give at least one value".into());
            }
            list.clone()
        }
        Values::Range(r) => {
            if r.count == 0 || r.count > MAX_COUNT {
                return Err(format!(
                    "count = {} is outside the allowed range [1, {MAX_COUNT}]",
                    r.count
                ));
            }
            if !r.from.is_finite() || !r.to.is_finite() {
                return Err("from and to must be finite".into());
            }
            if r.count == 1 {
                if r.from != r.to {
                    return Err("count = 1 needs from = to".into());
                }
                vec![r.from]
            } else {
                match r.spacing {
                    Spacing::Log => {
                        if r.from <= 0.0 || r.to <= 0.0 {
                            return Err(format!(
                                "a log-spaced range needs from > 0 and to > 0 (from = {}, to = {}); \
                                 use spacing = \"linear\"",
                                r.from, r.to
                            ));
                        }
                        let (a, b) = (r.from.log10(), r.to.log10());
                        (0..r.count)
                            .map(|i| {
                                tidy(10f64.powf(a + (b - a) * i as f64 / (r.count - 1) as f64))
                            })
                            .collect()
                    }
                    Spacing::Linear => (0..r.count)
                        .map(|i| tidy(r.from + (r.to - r.from) * i as f64 / (r.count - 1) as f64))
                        .collect(),
                }
            }
        }
    };
    let mut sorted = list.clone();
    sorted.sort_by(f64::total_cmp);
    if sorted.windows(2).any(|w| w[0] == w[1]) {
        return Err("a value appears twice".into());
    }
    Ok(list)
}

/// A computed grid value rounded to 12 significant digits, so that 10^(-2) is named
/// 0.01 and not 0.010000000000000002 (the names and flags of jobs are this decimal).
fn tidy(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// The grid values of a point as a map, for the index.
pub fn point_map(point: &GridPoint) -> BTreeMap<String, String> {
    let mut m: BTreeMap<String, String> = point
        .values
        .iter()
        .map(|(k, v)| (k.name().to_string(), v.to_string()))
        .collect();
    if let Some(mesh) = &point.mesh {
        m.insert("mesh".into(), mesh.display().to_string());
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> std::result::Result<Campaign, String> {
        Campaign::parse(text, Path::new("/"), "c")
    }

    const STEPS: &str = "[[steps]]\nname = 'start'\ncommand = 'solve'\nargs = ['--vbar', '0.95']\n";

    #[test]
    fn a_log_range_expands_to_round_decimals() {
        let c = parse(&format!(
            "[grid]\ntbar = {{ from = 1e-3, to = 1e-1, count = 3 }}\n{STEPS}"
        ))
        .unwrap();
        assert_eq!(c.grid, vec![(GridKey::Tbar, vec![1e-3, 1e-2, 1e-1])]);
        assert_eq!(c.points()[1].name(), "tbar0.01");
    }

    #[test]
    fn bad_files_name_the_key_and_line() {
        let e = parse(&format!("[grid]\ntbra = [1e-2]\n{STEPS}")).unwrap_err();
        assert!(e.contains("tbra") && e.contains("line 2"), "{e}");
        let e = parse(&format!("[grid]\ntbar = []\n{STEPS}")).unwrap_err();
        assert!(
            e.contains("grid.tbar") && e.contains("line 2") && e.contains("empty"),
            "{e}"
        );
        let e = parse(&format!("[grid]\n{STEPS}")).unwrap_err();
        assert!(e.contains("[grid]") && e.contains("empty"), "{e}");
        let e = parse(&format!("[grid]\nsolid_fraction = [0.1, 0.5]\n{STEPS}")).unwrap_err();
        assert!(
            e.contains("grid.solid_fraction") && e.contains("0.5") && e.contains("line 2"),
            "{e}"
        );
        let e = parse(&format!(
            "[grid]\ntbar = [0.01]\n{STEPS}[[steps]]\nname = 'b'\ncommand = 'trace'\nargs = ['--from', '{{strat}}']\n"
        ))
        .unwrap_err();
        assert!(
            e.contains("unknown step \"strat\"") && e.contains("line 7"),
            "{e}"
        );
        let e = parse(&format!(
            "[grid]\ntbar = [0.01]\n{STEPS}[[steps]]\nname = 'b'\ncommand = 'trace'\nafter = ['nope']\n"
        ))
        .unwrap_err();
        assert!(e.contains("unknown step \"nope\""), "{e}");
    }

    #[test]
    fn dependencies_come_from_placeholders_and_after() {
        let c = parse(&format!(
            "[grid]\ntbar = [0.01, 0.1]\nbeta = [1.0, 2.0]\n{STEPS}[[steps]]\nname = 'b'\ncommand = 'trace'\nargs = ['--from', '{{start}}']\n"
        ))
        .unwrap();
        assert_eq!(c.steps[1].after, vec!["start".to_string()]);
        assert_eq!(c.points().len(), 4);
        assert_eq!(placeholders("{a}:{b}"), vec!["a", "b"]);
    }
}
