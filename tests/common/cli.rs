//! Running the `vesicle` binary as a user does, for the tests of the command line.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use vesicle::io::run_file::xdmf_path;

/// Runs the binary from the repository root, so that `meshes/...` paths work.
pub fn vesicle(args: &[&str]) -> Output {
    vesicle_with(&[], args)
}

/// [`vesicle`] with environment variables set for the run (e.g. one thread, for a
/// result that must not depend on the order of the parallel sums).
pub fn vesicle_with(env: &[(&str, &str)], args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vesicle"))
        .args(args)
        .envs(env.iter().copied())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the vesicle binary runs")
}

pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Runs a command that must succeed and parses the last line of its stdout, which
/// `--json` guarantees to be exactly one JSON object.
pub fn json(args: &[&str]) -> Value {
    json_with(&[], args)
}

/// [`json`] with environment variables set for the run ([`vesicle_with`]).
pub fn json_with(env: &[(&str, &str)], args: &[&str]) -> Value {
    let out = vesicle_with(env, args);
    assert!(out.status.success(), "{args:?} failed: {}", stderr(&out));
    let text = stdout(&out);
    let last = text.lines().last().expect("some output");
    let value: Value = serde_json::from_str(last)
        .unwrap_or_else(|e| panic!("last stdout line is not JSON ({e}): {last}"));
    assert!(value.is_object(), "not an object: {last}");
    value
}

/// Runs `vesicle trace --from RUN --branch-point 0` (leaving the run's first special
/// point for `steps` steps, the first of length `ds`) into `out` with `extra` flags
/// and the environment `env` ([`vesicle_with`]); returns its summary.
pub fn switch_branch(
    env: &[(&str, &str)],
    (run, out): (&Path, &Path),
    (steps, ds): (&str, &str),
    extra: &[&str],
) -> Value {
    let mut args = vec![
        "trace",
        "--from",
        arg(run),
        "--branch-point",
        "0",
        "--steps",
        steps,
        "--ds",
        ds,
        "--out",
        arg(out),
        "--json",
    ];
    args.extend_from_slice(extra);
    json_with(env, &args)
}

/// A finite number field of a JSON summary.
pub fn number(summary: &Value, field: &str) -> f64 {
    let x = summary[field]
        .as_f64()
        .unwrap_or_else(|| panic!("field `{field}` missing or not a number in {summary}"));
    assert!(x.is_finite(), "field `{field}` = {x}");
    x
}

/// Runs a command that must fail as a user error: exit code 2, `error:` on stderr with
/// every one of `needles`, and no panic.
pub fn fails_with(args: &[&str], needles: &[&str]) {
    let out = vesicle(args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: stderr: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert!(err.starts_with("error:"), "{args:?}: stderr: {err}");
    for needle in needles {
        assert!(err.contains(needle), "{args:?}: `{needle}` not in: {err}");
    }
}

/// A path in the temporary directory unique to this process and test (no file yet).
pub fn scratch(name: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!("vesicle-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_file(&path);
    path
}

/// Removes a run file and its XDMF sidecar, either of which may be missing.
pub fn remove_run(path: &Path) {
    let _ = std::fs::remove_file(path);
    let _ = std::fs::remove_file(xdmf_path(path));
}

pub fn arg(path: &Path) -> &str {
    path.to_str().expect("temporary paths are UTF-8")
}

pub fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("meshes")
        .join(name)
}

/// Writes the level-`level` icosphere to `path` with `vesicle mesh icosphere`, with a
/// solid cap of `solid_fraction` if given; returns its JSON summary.
pub fn icosphere_mesh(level: u32, solid_fraction: Option<&str>, path: &Path) -> Value {
    let level = level.to_string();
    let mut args = vec!["mesh", "icosphere", "--level", &level];
    if let Some(phi) = solid_fraction {
        args.extend(["--solid-fraction", phi]);
    }
    args.extend(["-o", arg(path), "--json"]);
    json(&args)
}

/// Writes the level-`level` icosphere to `path` with `vesicle mesh icosphere`.
pub fn write_icosphere(level: u32, path: &Path) {
    icosphere_mesh(level, None, path);
}

/// The level-2 icosphere written to `scratch(name)` (the trace tests' net).
pub fn level2_mesh(name: &str) -> PathBuf {
    let path = scratch(name);
    write_icosphere(2, &path);
    path
}

/// Runs `vesicle solve ARGS -o scratch(name)`, which must succeed; returns the run.
pub fn solved(name: &str, args: &[&str]) -> PathBuf {
    let run = scratch(name);
    let mut all = vec!["solve"];
    all.extend_from_slice(args);
    all.extend(["-o", arg(&run)]);
    let out = vesicle(&all);
    assert!(out.status.success(), "{all:?}: {}", stderr(&out));
    run
}
