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
//!
//! [newton]
//! tolerance = 1e-10
//! max_iterations = 40
//! ```
//!
//! Every table refuses unknown keys (`deny_unknown_fields`): a misspelt `tbar` must be
//! an error naming the key and the line, not a run at the default. The command line
//! overrides the file field by field (the CLI merges; this module only reads), so a
//! scene is also a base for parameter sweeps. Relative mesh paths are resolved against
//! the scene file's folder, so a scene means the same from any working directory.

use super::error::{IoError, Result};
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
        toml::from_str(text).map_err(|e| e.to_string().trim_end().to_string())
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
    fn a_misspelt_key_is_an_error_naming_it_and_its_line() {
        let e = Scene::parse("vbar = 0.9\n[parameters]\ntbra = 1e-3\n").unwrap_err();
        assert!(e.contains("tbra") && e.contains("line 3"), "{e}");
        let e = Scene::parse("vbar = 'high'\n").unwrap_err();
        assert!(e.contains("vbar") || e.contains("line 1"), "{e}");
    }
}
