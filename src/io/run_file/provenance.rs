//! Where a run came from, kept so that it still resolves after the files move: the
//! run file a start was taken from (`init_run`, relative to the run file's directory,
//! and `init_run_absolute`), and the settings of every `vesicle trace` invocation that
//! wrote to the run (`/trace_segments/NNNNNN`, one group per segment, with the first
//! state it wrote).
//!
//! A relative path survives moving a directory that holds both runs; the absolute one
//! survives moving only the new run. The reader tries the relative path first
//! ([`RunFile::init_run`]).

use super::{
    attr_names, get_attr, get_opt, get_opt_str, get_str, set_attr, set_str, RunFile, RunWriter,
};
use crate::io::IoError;
use crate::model::{ModelError, Parameter};
use hdf5_metno as h5;
use std::path::{Component, Path, PathBuf};

/// The group of the trace segments.
pub const TRACE_SEGMENTS: &str = "trace_segments";

/// The path of `target` relative to the directory `base` (both made absolute and
/// normalized first); `None` when one of them cannot be resolved.
pub fn relative_path(target: &Path, base: &Path) -> Option<PathBuf> {
    let target = std::fs::canonicalize(target).ok()?;
    let base = std::fs::canonicalize(base).ok()?;
    let (t, b): (Vec<Component>, Vec<Component>) =
        (target.components().collect(), base.components().collect());
    let common = t.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut out = PathBuf::new();
    for _ in common..b.len() {
        out.push("..");
    }
    for c in &t[common..] {
        out.push(c.as_os_str());
    }
    Some(if out.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        out
    })
}

/// The directory of the run file at `run`.
fn directory_of(run: &Path) -> PathBuf {
    match run.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Writes `{prefix}` (relative to the run's directory) and `{prefix}_absolute` for the
/// existing file `target`.
fn write_paths(loc: &h5::Location, prefix: &str, run: &Path, target: &Path) -> h5::Result<()> {
    if let Some(relative) = relative_path(target, &directory_of(run)) {
        set_str(loc, prefix, &relative.to_string_lossy())?;
    }
    if let Ok(absolute) = std::fs::canonicalize(target) {
        set_str(
            loc,
            &format!("{prefix}_absolute"),
            &absolute.to_string_lossy(),
        )?;
    }
    Ok(())
}

/// The stored-state start `FILE:K` of `init`, if it is one and FILE exists.
fn stored_start(init: &str) -> Option<(PathBuf, usize)> {
    let (file, k) = init.rsplit_once(':')?;
    let k = k.parse().ok()?;
    Path::new(file).is_file().then(|| (PathBuf::from(file), k))
}

/// The root attributes `init_run`, `init_run_absolute`, `init_state` of a run started
/// from a stored state (nothing for a shape).
pub(super) fn write_init_run(file: &h5::File, run: &Path, init: &str) -> h5::Result<()> {
    let Some((source, k)) = stored_start(init) else {
        return Ok(());
    };
    write_paths(file, "init_run", run, &source)?;
    set_attr(file, "init_state", &(k as u64))
}

/// The settings of one `vesicle trace` invocation that wrote to a run.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceSegment {
    /// The first state the segment wrote (the run's state count when it began).
    pub first_state: usize,
    pub command_line: String,
    /// Where it started, as text (a state, a branch point, a shape).
    pub from: String,
    /// The run file it started from, if any, resolved as [`RunFile::init_run`] does.
    pub from_run: Option<PathBuf>,
    pub ds: f64,
    pub ds_min: f64,
    pub ds_max: f64,
    pub vbar_end: Option<f64>,
    /// The parameter traced in and whether in its logarithm (old files: v̄, linear).
    pub parameter: Parameter,
    pub logarithmic: bool,
    /// The end value of a parameter other than v̄.
    pub parameter_end: Option<f64>,
    pub max_steps: Option<usize>,
    pub resumed: bool,
    /// Every continuation setting, as JSON.
    pub settings: String,
}

impl RunWriter {
    /// Records a trace segment that starts writing at the current state count.
    pub fn begin_trace_segment(&self, segment: &TraceSegment) -> crate::io::Result<()> {
        let p = self.path.as_str();
        (|| -> h5::Result<()> {
            let group = match self.file.group(TRACE_SEGMENTS) {
                Ok(g) => g,
                Err(_) => self.file.create_group(TRACE_SEGMENTS)?,
            };
            let k = segment_count(&self.file);
            let g = group.create_group(&format!("{k:06}"))?;
            set_attr(&g, "first_state", &(self.n_states() as u64))?;
            set_str(&g, "command_line", &segment.command_line)?;
            set_str(&g, "from", &segment.from)?;
            if let Some(run) = &segment.from_run {
                write_paths(&g, "from_run", Path::new(&self.path), run)?;
            }
            set_attr(&g, "ds", &segment.ds)?;
            set_attr(&g, "ds_min", &segment.ds_min)?;
            set_attr(&g, "ds_max", &segment.ds_max)?;
            if let Some(v) = segment.vbar_end {
                set_attr(&g, "vbar_end", &v)?;
            }
            set_str(&g, "continuation_parameter", segment.parameter.name())?;
            set_attr(
                &g,
                "continuation_logarithmic",
                &u8::from(segment.logarithmic),
            )?;
            if let Some(v) = segment.parameter_end {
                set_attr(&g, "parameter_end", &v)?;
            }
            if let Some(n) = segment.max_steps {
                set_attr(&g, "max_steps", &(n as u64))?;
            }
            set_attr(&g, "resumed", &u8::from(segment.resumed))?;
            set_str(&g, "settings", &segment.settings)?;
            set_attr(&self.file, "n_trace_segments", &((k + 1) as u64))?;
            self.file.flush()
        })()
        .map_err(|e| super::RunFileError::Hdf5 {
            path: p.into(),
            what: "write a trace segment".into(),
            message: e.to_string(),
        })?;
        Ok(())
    }
}

fn segment_count(file: &h5::File) -> usize {
    get_opt::<u64>(file, "n_trace_segments")
        .ok()
        .flatten()
        .unwrap_or(0) as usize
}

/// Removes the segments that wrote no finished state (a kill before their first one):
/// a resumed trace records its own.
pub(super) fn truncate(file: &h5::File, n_states: usize) -> h5::Result<()> {
    let Ok(group) = file.group(TRACE_SEGMENTS) else {
        return Ok(());
    };
    let mut keep = 0;
    for k in 0..segment_count(file) {
        let name = format!("{k:06}");
        let Ok(g) = group.group(&name) else { break };
        if get_attr::<u64>(&g, "first_state")? as usize >= n_states {
            group.unlink(&name)?;
        } else {
            keep = k + 1;
        }
    }
    set_attr(file, "n_trace_segments", &(keep as u64))
}

/// A stored path pair resolved: the relative one from the run's directory if that
/// file exists, else the absolute one if it exists, else the relative one as stored.
fn resolve(loc: &h5::Location, prefix: &str, run: &Path) -> h5::Result<Option<PathBuf>> {
    let names = attr_names(loc);
    let has = |n: &str| names.iter().any(|m| m == n);
    let relative = if has(prefix) {
        Some(directory_of(run).join(get_str(loc, prefix)?))
    } else {
        None
    };
    let absolute_name = format!("{prefix}_absolute");
    let absolute = if has(&absolute_name) {
        Some(PathBuf::from(get_str(loc, &absolute_name)?))
    } else {
        None
    };
    Ok(match (relative, absolute) {
        (Some(r), _) if r.is_file() => Some(r),
        (_, Some(a)) if a.is_file() => Some(a),
        (r, a) => r.or(a),
    })
}

impl RunFile {
    /// The run file and state this run started from (`--init FILE:K`), resolved
    /// (module doc); `None` for a start from a shape or a file of format version 1
    /// (whose `init` holds the path as it was typed).
    pub fn init_run(&self) -> crate::io::Result<Option<(PathBuf, usize)>> {
        let p = self.path.as_str();
        let run = resolve(&self.file, "init_run", Path::new(p)).map_err(|e| hdf5(p, e))?;
        let state = get_opt::<u64>(&self.file, "init_state").map_err(|e| hdf5(p, e))?;
        Ok(run.zip(state.map(|k| k as usize)))
    }

    /// The trace segments that wrote to this run, in order (none for a `solve` run or
    /// a file of format version 1).
    pub fn trace_segments(&self) -> crate::io::Result<Vec<TraceSegment>> {
        let p = self.path.as_str();
        let Ok(group) = self.file.group(TRACE_SEGMENTS) else {
            return Ok(Vec::new());
        };
        (0..segment_count(&self.file))
            .map(|k| {
                let g = group.group(&format!("{k:06}"))?;
                Ok(TraceSegment {
                    first_state: get_attr::<u64>(&g, "first_state")? as usize,
                    command_line: get_str(&g, "command_line")?,
                    from: get_str(&g, "from")?,
                    from_run: resolve(&g, "from_run", Path::new(p))?,
                    ds: get_attr(&g, "ds")?,
                    ds_min: get_attr(&g, "ds_min")?,
                    ds_max: get_attr(&g, "ds_max")?,
                    vbar_end: get_opt(&g, "vbar_end")?,
                    parameter: match get_opt_str(&g, "continuation_parameter")? {
                        Some(name) => name
                            .parse()
                            .map_err(|e: ModelError| h5::Error::from(e.to_string()))?,
                        None => Parameter::Vbar,
                    },
                    logarithmic: get_opt::<u8>(&g, "continuation_logarithmic")?.unwrap_or(0) != 0,
                    parameter_end: get_opt(&g, "parameter_end")?,
                    max_steps: get_opt::<u64>(&g, "max_steps")?.map(|n| n as usize),
                    resumed: get_attr::<u8>(&g, "resumed")? != 0,
                    settings: get_str(&g, "settings")?,
                })
            })
            .collect::<h5::Result<Vec<_>>>()
            .map_err(|e| hdf5(p, e))
    }
}

fn hdf5(path: &str, e: h5::Error) -> IoError {
    super::RunFileError::Hdf5 {
        path: path.into(),
        what: "read the provenance".into(),
        message: e.to_string(),
    }
    .into()
}
