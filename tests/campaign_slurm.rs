//! Tests of `vesicle campaign submit` against a real Slurm (the single-node cluster of
//! .ci/slurm-start; `SLURM_CONF` names its configuration): a submitted campaign gives
//! the same table as the same campaign run here, bit for bit; a running array task
//! cancelled with scancel is finished by `resubmit --failed` with no state lost.
//!
//! Without sbatch the tests print why and return, except under CI=true, where a
//! missing Slurm is a failure.

mod common;

use common::campaign::{
    collect, count, ok, physics_columns, plan, running_trace_states, scratch_dir, state_bits,
    status, write_campaign,
};
use common::cli::{arg, stderr};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};
use vesicle::campaign::slurm::find_program;

/// Slurm is here (else the reason to skip, or a panic under CI).
fn slurm_available() -> bool {
    let why = if find_program("sbatch").is_none() {
        Some("sbatch is not on PATH (.ci/setup installs slurm-wlm)".to_string())
    } else {
        match Command::new("sinfo").arg("-h").output() {
            Ok(o) if o.status.success() => None,
            Ok(o) => Some(format!(
                "sinfo cannot reach a controller (SLURM_CONF={}; .ci/slurm-start starts one): {}",
                std::env::var("SLURM_CONF").unwrap_or_default(),
                String::from_utf8_lossy(&o.stderr).trim()
            )),
            Err(e) => Some(format!("sinfo does not run: {e}")),
        }
    };
    let Some(why) = why else {
        return true;
    };
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true but no Slurm to submit to: {why}");
    }
    eprintln!("skipping the Slurm campaign test: {why}");
    false
}

/// Cancels every Slurm job of a campaign directory (also when a test fails).
struct Cancel<'a>(&'a Path);
impl Drop for Cancel<'_> {
    fn drop(&mut self) {
        for s in vesicle::campaign::slurm::submissions(self.0) {
            let _ = Command::new("scancel").arg(&s.slurm_job).status();
        }
    }
}

/// Waits until none of the campaign's tasks is queued or running.
fn wait_idle(dir: &Path, limit: Duration) {
    let start = Instant::now();
    loop {
        let active = vesicle::campaign::slurm::slurm_states(dir)
            .values()
            .filter(|(s, _)| vesicle::campaign::slurm::is_active(s))
            .count();
        if active == 0 {
            return;
        }
        assert!(
            start.elapsed() < limit,
            "Slurm tasks still active after {limit:?}: {}",
            status(dir)
        );
        std::thread::sleep(Duration::from_millis(500));
    }
}

#[test]
fn a_submitted_campaign_collects_the_same_table_as_a_local_run() {
    if !slurm_available() {
        return;
    }
    let folder = scratch_dir("slurm-same");
    let file = write_campaign(&folder, "[0.05, 0.1]", "0.9");
    let (local, cluster) = (folder.join("local"), folder.join("cluster"));
    plan(&file, &local);
    plan(&file, &cluster);
    let _cancel = Cancel(&cluster);
    let dry = ok(&[
        "campaign",
        "submit",
        arg(&cluster),
        "--dry-run",
        "--array-limit",
        "2",
    ]);
    let text = String::from_utf8_lossy(&dry.stdout);
    assert!(
        text.contains("#SBATCH --array=0-1%2") && text.contains("afterok"),
        "{text}"
    );
    assert!(!cluster.join("slurm").exists(), "a dry run writes nothing");

    let out = ok(&[
        "campaign",
        "submit",
        arg(&cluster),
        "--cpus-per-task",
        "1",
        "--json",
    ]);
    let summary: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).lines().last().unwrap()).unwrap();
    assert_eq!(
        summary["slurm_jobs"].as_array().unwrap().len(),
        3,
        "one array per level: {summary}"
    );
    let run = Command::new(env!("CARGO_BIN_EXE_vesicle"))
        .args(["campaign", "run", arg(&local), "--jobs", "1"])
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", stderr(&run));
    wait_idle(&cluster, Duration::from_secs(240));
    let s = status(&cluster);
    assert_eq!(count(&s, "done"), 6, "{s}");
    let (a, b) = (
        collect(&local, &folder.join("local.csv")),
        collect(&cluster, &folder.join("cluster.csv")),
    );
    assert!(a.lines().count() > 6);
    assert_eq!(
        physics_columns(&a),
        physics_columns(&b),
        "local:\n{a}\ncluster:\n{b}"
    );
}

#[test]
fn a_cancelled_array_task_is_finished_by_resubmit_with_nothing_lost() {
    if !slurm_available() {
        return;
    }
    let folder = scratch_dir("slurm-cancel");
    let file = write_campaign(&folder, "[0.05]", "0.88");
    let dir = folder.join("cluster");
    plan(&file, &dir);
    let _cancel = Cancel(&dir);
    ok(&["campaign", "submit", arg(&dir)]);
    // Cancel the trace's task once it has stored three states (its job log says so).
    let job = dir.join("jobs/phi0.15_tbar0.05/deflate");
    let run = job.join("run.h5");
    let start = Instant::now();
    let task = loop {
        let slurm = vesicle::campaign::slurm::slurm_states(&dir);
        if let Some((state, id)) = slurm.get("phi0.15_tbar0.05/deflate") {
            if state == "RUNNING" && running_trace_states(&job).is_some_and(|n| n >= 3) {
                break id.clone();
            }
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the trace task never ran: {}",
            status(&dir)
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    Command::new("scancel").arg(&task).status().unwrap();
    wait_idle(&dir, Duration::from_secs(60));
    let s = status(&dir);
    assert_eq!(count(&s, "failed"), 1, "{s}");
    assert_eq!(count(&s, "done"), 1, "only the start solve finished: {s}");
    // The cancel landed mid-trace: states stored, the run not complete.
    assert!(!vesicle::io::run_file::RunFile::open(&run)
        .unwrap()
        .is_complete());
    let kept = state_bits(&run);
    assert!(kept.len() >= 3, "{} states before the cancel", kept.len());

    ok(&["campaign", "resubmit", arg(&dir), "--failed"]);
    wait_idle(&dir, Duration::from_secs(180));
    let s = status(&dir);
    assert_eq!(count(&s, "done"), 3, "{s}");
    let r = vesicle::io::run_file::RunFile::open(&run).unwrap();
    assert!(r.is_complete());
    let now = state_bits(&run);
    assert!(
        now.len() > kept.len(),
        "the resubmitted trace added no state"
    );
    for (k, (a, b)) in kept.iter().zip(&now).enumerate() {
        assert!(a == b, "state {k}, stored before the cancel, changed");
    }
    // The trace lands on its end (v̄ of the volume: to the corrector's tolerance).
    let vbar = r.branch_column("vbar").unwrap();
    assert!((vbar.last().unwrap() - 0.88).abs() < 1e-9, "{vbar:?}");
    let log = std::fs::read_to_string(dir.join("jobs/phi0.15_tbar0.05/deflate/log")).unwrap();
    assert!(log.contains("campaign: resuming:"), "{log}");
    let table = collect(&dir, &folder.join("table.csv"));
    let analysed = table
        .lines()
        .filter(|l| l.starts_with("state,phi0.15_tbar0.05/deflate"))
        .count();
    assert_eq!(analysed, now.len(), "every state is in the table: {table}");
}
