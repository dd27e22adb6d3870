//! Scene files: a run's inputs written down once, in TOML, instead of on the command
//! line.
//!
//! A scene names the control mesh, the initial shape, the target reduced volume, the
//! physical parameters (the reduced groups of docs/conventions.md, the same names and ranges as
//! [`Parameters`]) and the Newton settings a user may tune:
//!
//! ```toml
//! mesh = "../icosphere-4.off"   # relative to this file
//! init = "prolate"              # sphere | prolate | oblate | flat-cap
//! aspect = 1.5
//! vbar = 0.9                   # or a list: a sweep
//!
//! [parameters]                  # omitted fields take their defaults
//! solid_fraction = 0.15
//! tbar = 1e-2
//! beta = 1.0
//! poisson = 0.333
//! fluid_motion = "stabilized"  # or "radial" (module doc of crate::model)
//!
//! [newton]
//! tolerance = 1e-10
//! max_iterations = 40
//! ```
//!
//! Instead of a mesh file, a scene may describe a problem-fitted composite net
//! ([`crate::mesh::composite`]) that the run generates in memory, with the parameters,
//! names, defaults and checks of `vesicle mesh composite`:
//!
//! ```toml
//! [composite_net]
//! rim_vertices = 24             # N, 12 or more
//! solid_fraction = 0.15         # Φ; omitted: the run's (it must be the run's)
//! fluid_spacing = 0.3           # H; omitted: 3 rim spacings, at most 0.25
//! grading = 1.2                 # G, in [1.05, 1.5]
//! seed = 1
//! rotation_deg = 0.0
//! ```
//!
//! A labelled PLY net written by `vesicle mesh composite` is named with `mesh` like any
//! other mesh. A scene names one control mesh: `mesh` and `[composite_net]` together
//! are refused.
//!
//! Every table refuses unknown keys (`deny_unknown_fields`): a misspelt `tbar` must be
//! an error naming the key and the line, not a run at the default. The command line
//! overrides the file field by field (the CLI merges; this module only reads), so a
//! scene is also a base for parameter sweeps. Relative mesh paths are resolved against
//! the scene file's folder, so a scene means the same from any working directory.

use super::error::{IoError, Result};
use crate::mesh::CompositeNetSpec;
use crate::model::Parameters;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Newton settings a scene may set (the others are internal tunables).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NewtonScene {
    pub tolerance: Option<f64>,
    pub max_iterations: Option<usize>,
}

/// A composite net to generate (the flags of `vesicle mesh composite`, the same
/// defaults; the ranges are checked by the generator, [`crate::mesh::composite_net`]).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompositeNetScene {
    /// Φ the net is made for; `None`: the run's solid fraction.
    pub solid_fraction: Option<f64>,
    pub rim_vertices: usize,
    pub fluid_spacing: Option<f64>,
    pub grading: Option<f64>,
    pub seed: Option<u64>,
    pub rotation_deg: Option<f64>,
}

impl CompositeNetScene {
    /// The generator's input, Φ the net's own or else `run_solid_fraction`; `None`
    /// when neither is given.
    pub fn spec(&self, run_solid_fraction: Option<f64>) -> Option<CompositeNetSpec> {
        let phi = self.solid_fraction.or(run_solid_fraction)?;
        let defaults = CompositeNetSpec::new(phi, self.rim_vertices);
        Some(CompositeNetSpec {
            fluid_spacing: self.fluid_spacing,
            grading: self.grading.unwrap_or(defaults.grading),
            seed: self.seed.unwrap_or(defaults.seed),
            rotation: self.rotation_deg.map_or(defaults.rotation, f64::to_radians),
            ..defaults
        })
    }
}

/// A number or a list of numbers.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum OneOrMany {
    One(f64),
    Many(Vec<f64>),
}

impl From<OneOrMany> for Vec<f64> {
    fn from(v: OneOrMany) -> Vec<f64> {
        match v {
            OneOrMany::One(x) => vec![x],
            OneOrMany::Many(xs) => xs,
        }
    }
}

/// The contents of a scene file (every field optional: flags may supply it).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The control mesh, resolved against the scene's folder by [`Scene::read`].
    pub mesh: Option<PathBuf>,
    /// A composite net to generate instead of reading `mesh`.
    pub composite_net: Option<CompositeNetScene>,
    /// Initial shape: `sphere`, `prolate`, `oblate`, `flat-cap`, or `RUN.h5[:K]`.
    pub init: Option<String>,
    pub aspect: Option<f64>,
    /// One v̄, or a list (a sweep).
    pub vbar: Option<OneOrMany>,
    pub parameters: Option<Parameters>,
    pub newton: Option<NewtonScene>,
}

impl Scene {
    /// Reads and parses a scene; errors name the file and, for syntax and unknown or
    /// mistyped keys, the line and column.
    pub fn read(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|source| IoError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let mut scene = Scene::parse(&text).map_err(|message| IoError::Scene {
            path: path.display().to_string(),
            message,
        })?;
        if let Some(mesh) = &scene.mesh {
            let folder = path.parent().unwrap_or(Path::new(""));
            scene.mesh = Some(folder.join(mesh));
        }
        Ok(scene)
    }

    /// Parses scene text (mesh paths left as written).
    pub fn parse(text: &str) -> std::result::Result<Scene, String> {
        let scene: Scene =
            toml::from_str(text).map_err(|e| e.to_string().trim_end().to_string())?;
        if scene.mesh.is_some() && scene.composite_net.is_some() {
            return Err(
                "mesh and [composite_net] are both given: a scene names one \
                        control mesh, a file or a net to generate"
                    .into(),
            );
        }
        Ok(scene)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_scene_parses_with_defaults_for_omitted_parameters() {
        let s = Scene::parse(
            "mesh = 'm.off'\nvbar = 0.9\ninit = 'flat-cap'\n[parameters]\nsolid_fraction = 0.15\ntbar = 1e-3\n[newton]\nmax_iterations = 80\n",
        )
        .unwrap();
        let p = s.parameters.unwrap();
        assert_eq!(p.solid_fraction, Some(0.15));
        assert_eq!(p.tbar, 1e-3);
        assert_eq!(p.beta, Parameters::default().beta);
        assert_eq!(s.newton.unwrap().max_iterations, Some(80));
        assert_eq!(s.vbar.map(Vec::from), Some(vec![0.9]));
        let s = Scene::parse("vbar = [0.95, 0.9]\n").unwrap();
        assert_eq!(s.vbar.map(Vec::from), Some(vec![0.95, 0.9]));
    }

    #[test]
    fn a_composite_net_takes_the_generators_defaults_and_the_runs_solid_fraction() {
        let s = Scene::parse("[composite_net]\nrim_vertices = 24\nrotation_deg = 90\n").unwrap();
        let net = s.composite_net.unwrap();
        assert_eq!(net.spec(None), None);
        let spec = net.spec(Some(0.15)).unwrap();
        assert_eq!(
            spec,
            CompositeNetSpec {
                rotation: 90f64.to_radians(),
                ..CompositeNetSpec::new(0.15, 24)
            }
        );
        let own = Scene::parse("[composite_net]\nrim_vertices = 24\nsolid_fraction = 0.1\n")
            .unwrap()
            .composite_net
            .unwrap();
        assert_eq!(own.spec(Some(0.15)).unwrap().solid_fraction, 0.1);
        let e = Scene::parse("mesh = 'm.ply'\n[composite_net]\nrim_vertices = 24\n").unwrap_err();
        assert!(e.contains("mesh and [composite_net]"), "{e}");
        let e = Scene::parse("[composite_net]\nrim_vertice = 24\n").unwrap_err();
        assert!(e.contains("rim_vertice") && e.contains("line 2"), "{e}");
    }

    #[test]
    fn a_misspelt_key_is_an_error_naming_it_and_its_line() {
        let e = Scene::parse("vbar = 0.9\n[parameters]\ntbra = 1e-3\n").unwrap_err();
        assert!(e.contains("tbra") && e.contains("line 3"), "{e}");
        let e = Scene::parse("vbar = 'high'\n").unwrap_err();
        assert!(e.contains("vbar") || e.contains("line 1"), "{e}");
    }
}
