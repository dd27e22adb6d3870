//! Tests of `vesicle campaign` run here (no Slurm): planning is idempotent and refuses
//! changed recipes, bad campaign files fail naming key and line with nothing written,
//! a local run with two processes survives a kill -9 and completes on a rerun, and the
//! collected table draws as a phase diagram.

mod common;

use common::campaign::{
    collect, count, ok, plan, running_trace_states, scratch_dir, state_bits, states, status,
    write_campaign, StateBits,
};
use common::cli::{arg, fails_with, stderr, vesicle};
use std::os::unix::process::ExitStatusExt as _;
use std::process::Command;
use std::time::{Duration, Instant};

#[test]
fn planning_twice_gives_the_same_jobs_and_a_changed_recipe_is_refused() {
    let folder = scratch_dir("campaign-plan");
    let file = write_campaign(&folder, "[0.05, 0.1]", "0.9");
    let dir = folder.join("run");
    plan(&file, &dir);
    let index = std::fs::read_to_string(dir.join("campaign.json")).unwrap();
    let jobs: serde_json::Value = serde_json::from_str(&index).unwrap();
    assert_eq!(jobs["jobs"].as_array().unwrap().len(), 6);
    assert!(dir.join("jobs/phi0.15_tbar0.05/deflate/job.json").exists());
    // Again: the same index, no job added.
    let out = ok(&["campaign", "plan", arg(&file), "-o", arg(&dir), "--json"]);
    let summary: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).lines().last().unwrap()).unwrap();
    assert_eq!(summary["added"].as_array().unwrap().len(), 0);
    assert_eq!(summary["unchanged"], 6);
    assert_eq!(
        std::fs::read_to_string(dir.join("campaign.json")).unwrap(),
        index
    );

    // A new grid value adds only its three jobs.
    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::write(&file, text.replace("[0.05, 0.1]", "[0.05, 0.1, 0.2]")).unwrap();
    let out = ok(&["campaign", "plan", arg(&file), "-o", arg(&dir), "--json"]);
    let summary: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).lines().last().unwrap()).unwrap();
    assert_eq!(summary["added"].as_array().unwrap().len(), 3, "{summary}");
    assert!(summary["added"][0]
        .as_str()
        .unwrap()
        .starts_with("phi0.15_tbar0.2/"));
    let index = std::fs::read_to_string(dir.join("campaign.json")).unwrap();

    // A changed recipe (the trace's end) is refused, and nothing is written.
    std::fs::write(&file, text.replace("\"0.9\"", "\"0.85\"")).unwrap();
    fails_with(
        &["campaign", "plan", arg(&file), "-o", arg(&dir)],
        &[
            "recipe of job phi0.15_tbar0.05/deflate changed",
            "new directory",
        ],
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("campaign.json")).unwrap(),
        index
    );
}

#[test]
fn bad_campaign_files_fail_naming_key_and_line_with_nothing_written() {
    let folder = scratch_dir("campaign-bad");
    let file = write_campaign(&folder, "[0.05]", "0.9");
    let good = std::fs::read_to_string(&file).unwrap();
    let cases: [(&str, &str, &[&str]); 4] = [
        ("tbar = [0.05]", "tbra = [0.05]", &["tbra", "line 6"]),
        (
            "tbar = [0.05]",
            "tbar = []",
            &["grid.tbar", "line 6", "empty"],
        ),
        (
            "solid_fraction = [0.15]",
            "solid_fraction = [0.5]",
            &["grid.solid_fraction", "line 5", "0.5", "(0, 1/3)"],
        ),
        (
            "\"{deflate}\"",
            "\"{deflat}\"",
            &["unknown step \"deflat\""],
        ),
    ];
    for (from, to, needles) in cases {
        std::fs::write(&file, good.replace(from, to)).unwrap();
        let dir = folder.join("never");
        fails_with(&["campaign", "plan", arg(&file), "-o", arg(&dir)], needles);
        assert!(!dir.exists(), "{to}: a directory was written");
    }
    // A grid with no key.
    std::fs::write(
        &file,
        good.replace("solid_fraction = [0.15]\ntbar = [0.05]\n", ""),
    )
    .unwrap();
    fails_with(
        &[
            "campaign",
            "plan",
            arg(&file),
            "-o",
            arg(&folder.join("never")),
        ],
        &["[grid]", "empty"],
    );

    // submit without sbatch on PATH: a clear error, no script written.
    std::fs::write(&file, &good).unwrap();
    let dir = folder.join("planned");
    plan(&file, &dir);
    let out = Command::new(env!("CARGO_BIN_EXE_vesicle"))
        .args(["campaign", "submit", arg(&dir)])
        .env("PATH", "/nonexistent")
        .output()
        .unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.starts_with("error:") && err.contains("sbatch"), "{err}");
    assert!(!dir.join("slurm").exists());
}

/// The run files of a campaign directory's traces and how many states each holds.
fn trace_states(dir: &std::path::Path) -> Vec<(std::path::PathBuf, usize)> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir.join("jobs")).unwrap() {
        let run = entry.unwrap().path().join("deflate/run.h5");
        if let Ok(r) = vesicle::io::run_file::RunFile::open(&run) {
            out.push((run, r.n_states()));
        }
    }
    out.sort();
    out
}

#[test]
fn a_local_campaign_killed_mid_run_completes_on_a_rerun_and_collects_into_a_phase_diagram() {
    let folder = scratch_dir("campaign-local");
    let file = write_campaign(&folder, "{ from = 0.05, to = 0.1, count = 2 }", "0.9");
    let dir = folder.join("run");
    plan(&file, &dir);
    let traces: Vec<std::path::PathBuf> = std::fs::read_dir(dir.join("jobs"))
        .unwrap()
        .map(|e| e.unwrap().path().join("deflate"))
        .collect();
    assert_eq!(traces.len(), 2);

    // Start with two processes; kill the whole process group with SIGKILL once a
    // trace has stored three states (its job log says so).
    let mut child = {
        use std::os::unix::process::CommandExt;
        Command::new(env!("CARGO_BIN_EXE_vesicle"))
            .args(["campaign", "run", arg(&dir), "--jobs", "2"])
            .env("RAYON_NUM_THREADS", "1")
            .process_group(0)
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap()
    };
    let start = Instant::now();
    loop {
        if traces
            .iter()
            .any(|t| running_trace_states(t).is_some_and(|n| n >= 3))
        {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no trace got going: {}",
            status(&dir)
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the campaign ended before it could be killed: {}",
            status(&dir)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // `--` so that the negative number is the process group, not an option.
    let group = format!("-{}", child.id());
    let killed = Command::new("kill")
        .args(["-s", "KILL", "--", &group])
        .status()
        .unwrap();
    assert!(killed.success());
    let ended = child.wait().unwrap();
    assert_eq!(ended.signal(), Some(9), "the campaign was killed: {ended}");
    let before = status(&dir);
    assert!(count(&before, "done") < 6, "{before}");
    assert!(
        count(&before, "failed") >= 1,
        "an interrupted job shows as failed: {before}"
    );

    // The kill landed mid-trace: a trace's run file holds states but is not complete.
    // Its states, to check after the rerun that none is lost or changed.
    let kept: Vec<(std::path::PathBuf, Vec<StateBits>)> = trace_states(&dir)
        .into_iter()
        .filter(|(run, _)| {
            !vesicle::io::run_file::RunFile::open(run)
                .unwrap()
                .is_complete()
        })
        .map(|(run, _)| {
            let bits = state_bits(&run);
            (run, bits)
        })
        .collect();
    assert!(
        kept.iter().any(|(_, s)| s.len() >= 3),
        "no interrupted trace holds the states seen before the kill: {before}"
    );

    let out = vesicle(&["campaign", "run", arg(&dir), "--jobs", "2"]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("resumed, done"),
        "an interrupted trace resumes: {err}"
    );
    assert!(
        err.contains("done already"),
        "finished jobs are skipped: {err}"
    );
    let after = status(&dir);
    assert_eq!(count(&after, "done"), 6, "{after}");
    for (run, bits) in &kept {
        let r = vesicle::io::run_file::RunFile::open(run).unwrap();
        assert!(r.is_complete());
        let now = state_bits(run);
        assert!(
            now.len() > bits.len(),
            "{}: the rerun added no state ({} before the kill)",
            run.display(),
            bits.len()
        );
        for (k, (a, b)) in bits.iter().zip(&now).enumerate() {
            assert!(a == b, "{}: state {k} changed on the rerun", run.display());
        }
        // The trace lands on its end (v̄ of the volume: to the corrector's tolerance).
        let vbar = r.branch_column("vbar").unwrap();
        assert!(
            (vbar.last().unwrap() - 0.9).abs() < 1e-9,
            "{} reaches its end: {vbar:?}",
            run.display()
        );
    }

    // Every state of every run is in the table, each trace state with its class.
    let table = collect(&dir, &folder.join("table.csv"));
    let rows = states(&table);
    let stored: usize = trace_states(&dir).iter().map(|(_, n)| n).sum::<usize>() + 2;
    assert_eq!(rows.len(), stored, "{table}");
    assert!(
        rows.iter()
            .filter(|r| r.0.ends_with("/deflate"))
            .all(|r| !r.3.is_empty()),
        "{table}"
    );
    // A rerun of a complete campaign runs nothing and collects the same table.
    let out = ok(&["campaign", "run", arg(&dir)]);
    assert!(!stderr(&out).contains("] done  "), "{}", stderr(&out));
    assert_eq!(collect(&dir, &folder.join("table2.csv")), table);
    // The HDF5 table holds the same rows.
    ok(&[
        "campaign",
        "collect",
        arg(&dir),
        "-o",
        arg(&folder.join("table.h5")),
    ]);
    let png = folder.join("phase.png");
    let out = ok(&[
        "plot",
        "phase",
        arg(&folder.join("table.h5")),
        "--x",
        "strain-tension",
        "--y",
        "tbar-inverse",
        "--log-y",
        "-o",
        arg(&png),
        "--json",
    ]);
    let summary: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).lines().last().unwrap()).unwrap();
    // Its rows are the t̄⁻¹ of the grid points with stable classified states (at
    // t̄ = 0.05 every traced state here has n_neg = 2), its classes theirs.
    let header: Vec<&str> = table.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let (tbar, stable, class) = (col("tbar"), col("stable"), col("class"));
    let mut rows: Vec<f64> = Vec::new();
    let mut classes: Vec<String> = Vec::new();
    for c in table
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
    {
        if c[0] == "state" && c[stable] == "1" && !c[class].is_empty() {
            let y = 1.0 / c[tbar].parse::<f64>().unwrap();
            if !rows.contains(&y) {
                rows.push(y);
            }
            if !classes.contains(&c[class].to_string()) {
                classes.push(c[class].to_string());
            }
        }
    }
    rows.sort_by(f64::total_cmp);
    assert!(!rows.is_empty(), "no stable classified state: {table}");
    let drawn: Vec<f64> = summary["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|y| y.as_f64().unwrap())
        .collect();
    assert_eq!(drawn, rows, "{summary}");
    let drawn = summary["classes"].as_array().unwrap();
    assert!(!drawn.is_empty(), "{summary}");
    assert!(
        drawn
            .iter()
            .all(|c| classes.iter().any(|k| k == c.as_str().unwrap())),
        "{summary}: classes of stable states {classes:?}"
    );
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
}

#[test]
fn the_shipped_example_campaign_plans_its_nine_jobs() {
    let dir = scratch_dir("campaign-example").join("tbar-phase");
    let file = common::cli::shipped("campaigns/tbar-phase.toml");
    let out = ok(&["campaign", "plan", arg(&file), "-o", arg(&dir), "--json"]);
    let summary: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).lines().last().unwrap()).unwrap();
    let added: Vec<&str> = summary["added"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j.as_str().unwrap())
        .collect();
    assert_eq!(added.len(), 9, "{summary}");
    for point in [
        "phi0.15_tbar0.01",
        "phi0.15_tbar0.0316227766017",
        "phi0.15_tbar0.1",
    ] {
        for step in ["start", "deflate", "shapes"] {
            let job = format!("{point}/{step}");
            assert!(added.contains(&job.as_str()), "{job} not in {summary}");
        }
    }
    // The start solve is the scene's (its level-3 mesh and flat-cap start) at the
    // point's parameters.
    let job: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("jobs/phi0.15_tbar0.01/start/job.json")).unwrap(),
    )
    .unwrap();
    let command: Vec<&str> = job["command"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap())
        .collect();
    let after = |flag: &str| command[command.iter().position(|a| *a == flag).unwrap() + 1];
    assert_eq!(command[0], "solve", "{command:?}");
    assert!(
        after("--scene").ends_with("meshes/scenes/composite.toml"),
        "{command:?}"
    );
    assert_eq!(after("--tbar"), "0.01", "{command:?}");
    assert_eq!(after("--solid-fraction"), "0.15", "{command:?}");
}
