//! A small campaign for the tests of `vesicle campaign`: level-2 icosphere, composite
//! vesicles at a few t̄, a start solve, a short v̄ trace and the analysis of every state.

use super::cli::{arg, scratch, stderr, vesicle, write_icosphere};
use std::path::{Path, PathBuf};
use std::process::Output;

/// A fresh scratch directory.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = scratch(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes the level-2 mesh and a campaign file over `tbar` into `folder`; returns the
/// campaign file. `vbar_end` sets how far each trace goes.
pub fn write_campaign(folder: &Path, tbar: &str, vbar_end: &str) -> PathBuf {
    write_icosphere(2, &folder.join("icosphere-2.off"));
    let file = folder.join("small.toml");
    std::fs::write(
        &file,
        format!(
            "name = \"small\"\nmesh = \"icosphere-2.off\"\n\n[grid]\nsolid_fraction = [0.15]\ntbar = {tbar}\n\n\
             [[steps]]\nname = \"start\"\ncommand = \"solve\"\nargs = [\"--vbar\", \"0.95\", \"--escapes\", \"0\"]\n\n\
             [[steps]]\nname = \"deflate\"\ncommand = \"trace\"\nargs = [\"--from\", \"{{start}}\", \"--vbar-end\", \"{vbar_end}\", \"--fixed-anchor\"]\n\n\
             [[steps]]\nname = \"shapes\"\ncommand = \"analyze\"\nargs = [\"{{deflate}}\", \"--all\", \"--store\"]\n"
        ),
    )
    .unwrap();
    file
}

/// Runs `vesicle ARGS` that must succeed; returns its output.
pub fn ok(args: &[&str]) -> Output {
    let out = vesicle(args);
    assert!(out.status.success(), "{args:?} failed: {}", stderr(&out));
    out
}

/// `campaign plan FILE -o DIR`.
pub fn plan(file: &Path, dir: &Path) -> Output {
    ok(&["campaign", "plan", arg(file), "-o", arg(dir)])
}

/// The status JSON of a campaign directory.
pub fn status(dir: &Path) -> serde_json::Value {
    let out = ok(&["campaign", "status", arg(dir), "--json"]);
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    serde_json::from_str(text.lines().last().unwrap()).unwrap()
}

/// The number of jobs in a state.
pub fn count(status: &serde_json::Value, state: &str) -> u64 {
    status["counts"][state].as_u64().unwrap_or(0)
}

/// `campaign collect DIR -o TABLE` and the table's text.
pub fn collect(dir: &Path, table: &Path) -> String {
    let _ = std::fs::remove_file(table);
    ok(&["campaign", "collect", arg(dir), "-o", arg(table)]);
    std::fs::read_to_string(table).unwrap()
}

/// The table without the `job`/`other_job` columns (paths differ between campaign
/// directories only there, if at all).
pub fn physics_columns(table: &str) -> Vec<Vec<String>> {
    table
        .lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| *i != 1 && *i != 2)
                .map(|(_, c)| c.to_string())
                .collect()
        })
        .collect()
}

/// The state rows of a table: (job, state, vbar, class).
pub fn states(table: &str) -> Vec<(String, String, String, String)> {
    let header: Vec<&str> = table.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let (job, state, vbar, class) = (col("job"), col("state"), col("vbar"), col("class"));
    table
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|c| c[0] == "state")
        .map(|c| {
            (
                c[job].into(),
                c[state].into(),
                c[vbar].into(),
                c[class].into(),
            )
        })
        .collect()
}

/// How many states the trace of a running job has stored so far (`None` while the job
/// is not running): the trace writes a `state K: step ...` line to the job's log after
/// each stored and flushed state. The log, not the run file, is watched because the
/// run file is being written in place.
pub fn running_trace_states(job_dir: &Path) -> Option<usize> {
    if !job_dir.join("running.json").exists() {
        return None;
    }
    let log = std::fs::read_to_string(job_dir.join("log")).ok()?;
    // Only this attempt's lines: the log is appended across attempts.
    let attempt = log
        .rfind("campaign: running:")
        .into_iter()
        .chain(log.rfind("campaign: resuming:"))
        .max()?;
    Some(
        log[attempt..]
            .lines()
            .filter(|l| l.starts_with("state ") && l.contains(": step "))
            .count(),
    )
}

/// A stored state as bits: v̄, γ, P and every control point coordinate, so two reads
/// compare bit for bit.
pub type StateBits = Vec<u64>;

/// Every stored state of a run file as bits ([`StateBits`]).
pub fn state_bits(run: &Path) -> Vec<StateBits> {
    let r = vesicle::io::run_file::RunFile::open(run)
        .unwrap_or_else(|e| panic!("{}: {e}", run.display()));
    (0..r.n_states())
        .map(|k| {
            let s = r.state(k).unwrap();
            [s.scalars.vbar, s.state.tension, s.state.pressure]
                .into_iter()
                .chain(s.state.x.iter().flat_map(|p| [p.x, p.y, p.z]))
                .map(f64::to_bits)
                .collect()
        })
        .collect()
}
