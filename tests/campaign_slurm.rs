//! Tests of `vesicle campaign submit` against a real Slurm (the single-node cluster of
//! .ci/slurm-start; `SLURM_CONF` names its configuration): a submitted campaign gives
//! the same table as the same campaign run here, bit for bit; a running array task
//! cancelled with scancel is finished by `resubmit --failed` with no state lost.
//!
//! Without sbatch the tests print why and return, except under CI=true, where a
//! missing Slurm is a failure.

mod common;

use common::campaign::{
    collect, count, ok, physics_columns, plan, scratch_dir, status, write_campaign,
};
use common::cli::arg;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};
use vesicle::campaign::slurm::find_program;

/// Slurm is here (else the reason to skip, or a panic under CI).
fn slurm_available() -> bool {
    let up = find_program("sbatch").is_some()
        && Command::new("sinfo")
            .arg("-h")
            .output()
            .is_ok_and(|o| o.status.success());
    if !up {
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("CI=true but no running Slurm (sbatch/sinfo): .ci/run starts one with .ci/slurm-start");
        }
        eprintln!("skipping: no Slurm here (sbatch/sinfo missing or no controller); .ci/slurm-start starts one");
    }
    up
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
#[ignore = "not yet run against the CI Slurm: .ci/run starts no Slurm until the campaign tests are verified (bash .ci/slurm-start, then run it with --ignored)"]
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
    Command::new(env!("CARGO_BIN_EXE_vesicle"))
        .args(["campaign", "run", arg(&local), "--jobs", "1"])
        .env("RAYON_NUM_THREADS", "1")
        .status()
        .unwrap();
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
#[ignore = "unverified: its trigger opens the run file of a running trace, which fails while the trace writes it; to be fixed (watch the job log) before it runs in CI"]
fn a_cancelled_array_task_is_finished_by_resubmit_with_nothing_lost() {
    if !slurm_available() {
        return;
    }
    let folder = scratch_dir("slurm-cancel");
    let file = write_campaign(&folder, "[0.05]", "0.85");
    let dir = folder.join("cluster");
    plan(&file, &dir);
    let _cancel = Cancel(&dir);
    ok(&["campaign", "submit", arg(&dir)]);
    // Cancel the trace's task once it has stored a few states.
    let run = dir.join("jobs/phi0.15_tbar0.05/deflate/run.h5");
    let start = Instant::now();
    let task = loop {
        let states = vesicle::io::run_file::RunFile::open(&run).map_or(0, |r| r.n_states());
        let slurm = vesicle::campaign::slurm::slurm_states(&dir);
        if let Some((state, id)) = slurm.get("phi0.15_tbar0.05/deflate") {
            if state == "RUNNING" && states >= 3 {
                break id.clone();
            }
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the trace task never ran: {}",
            status(&dir)
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    Command::new("scancel").arg(&task).status().unwrap();
    wait_idle(&dir, Duration::from_secs(60));
    let s = status(&dir);
    assert_eq!(count(&s, "failed"), 1, "{s}");
    let kept = vesicle::io::run_file::RunFile::open(&run)
        .unwrap()
        .branch_column("vbar")
        .unwrap();

    ok(&["campaign", "resubmit", arg(&dir), "--failed"]);
    wait_idle(&dir, Duration::from_secs(180));
    let s = status(&dir);
    assert_eq!(count(&s, "done"), 3, "{s}");
    let r = vesicle::io::run_file::RunFile::open(&run).unwrap();
    assert!(r.is_complete());
    let now = r.branch_column("vbar").unwrap();
    assert_eq!(
        &now[..kept.len()],
        &kept[..],
        "a state stored before the cancel changed"
    );
    assert!(*now.last().unwrap() <= 0.85);
    let log = std::fs::read_to_string(dir.join("jobs/phi0.15_tbar0.05/deflate/log")).unwrap();
    assert!(log.contains("campaign: resuming:"), "{log}");
    let table = collect(&dir, &folder.join("table.csv"));
    let analysed = table
        .lines()
        .filter(|l| l.starts_with("state,phi0.15_tbar0.05/deflate"))
        .count();
    assert_eq!(analysed, now.len(), "every state is in the table: {table}");
}
