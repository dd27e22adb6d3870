//! Running a campaign on a Slurm cluster: one job array per step level, one array
//! task per job, each level after the previous one (`--dependency=afterok`, with
//! `--kill-on-invalid-dep=yes` so a failed level cancels the ones after it instead of
//! leaving them pending forever).
//!
//! A task runs `vesicle campaign task DIR --jobs-file LIST --index $SLURM_ARRAY_TASK_ID`,
//! which executes the job on line INDEX of LIST exactly as a local run does
//! ([`super::state::execute`]): a done job is skipped, an interrupted one resumed, so
//! any task may be rerun. Scripts and job lists go to `DIR/slurm/`, the Slurm job ids
//! to `DIR/slurm/submissions.json` (appended by every submission).

use super::plan::{Index, Job};
use super::state::{job_state, JobState};
use crate::error::{Error, Result};
use crate::io::write_atomically;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

pub const SLURM_DIR: &str = "slurm";
pub const SUBMISSIONS: &str = "submissions.json";

/// The `#SBATCH` resources of every task.
#[derive(Clone, Debug, Default)]
pub struct Resources {
    pub partition: Option<String>,
    pub time: Option<String>,
    pub mem: Option<String>,
    pub cpus_per_task: Option<u32>,
    /// At most this many tasks of an array at once.
    pub array_limit: Option<u32>,
}

/// One submitted array.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Submission {
    pub slurm_job: String,
    pub level: usize,
    pub script: PathBuf,
    /// The job list: line i is the job of array task i.
    pub jobs_file: PathBuf,
    pub jobs: Vec<String>,
}

/// A planned array before submission.
#[derive(Clone, Debug)]
pub struct Array {
    pub level: usize,
    pub script_path: PathBuf,
    pub script: String,
    pub jobs_file: PathBuf,
    pub jobs: Vec<String>,
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> Error {
    let path = path.display().to_string();
    move |source| Error::Io { path, source }
}

/// `program` is on PATH (or is a path that exists).
pub fn find_program(program: &str) -> Option<PathBuf> {
    if program.contains('/') {
        return Path::new(program).exists().then(|| program.into());
    }
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|p| p.join(program))
            .find(|p| p.is_file())
    })
}

/// Single-quoted for the shell.
fn quoted(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The arrays of the given jobs, one per level present, named `TAG-level-L`.
pub fn arrays(
    dir: &Path,
    index: &Index,
    jobs: &[&Job],
    tag: &str,
    program: &Path,
    r: &Resources,
) -> Vec<Array> {
    let mut levels: BTreeMap<usize, Vec<&Job>> = BTreeMap::new();
    for job in jobs {
        levels.entry(job.level).or_default().push(*job);
    }
    let slurm_dir = dir.join(SLURM_DIR);
    levels
        .into_iter()
        .map(|(level, jobs)| {
            let base = format!("{tag}-level-{level}");
            let jobs_file = slurm_dir.join(format!("{base}.jobs"));
            let script_path = slurm_dir.join(format!("{base}.sbatch"));
            let mut s = String::from("#!/bin/bash\n");
            s += &format!("#SBATCH --job-name={}-{base}\n", index.campaign);
            let limit = r.array_limit.map_or(String::new(), |k| format!("%{k}"));
            s += &format!("#SBATCH --array=0-{}{limit}\n", jobs.len() - 1);
            s += &format!(
                "#SBATCH --output={}\n",
                slurm_dir.join(format!("{base}-%A_%a.out")).display()
            );
            s += &format!("#SBATCH --chdir={}\n", dir.display());
            s += "#SBATCH --kill-on-invalid-dep=yes\n";
            if let Some(p) = &r.partition {
                s += &format!("#SBATCH --partition={p}\n");
            }
            if let Some(t) = &r.time {
                s += &format!("#SBATCH --time={t}\n");
            }
            if let Some(m) = &r.mem {
                s += &format!("#SBATCH --mem={m}\n");
            }
            if let Some(c) = r.cpus_per_task {
                s += &format!("#SBATCH --cpus-per-task={c}\n");
            }
            s += "# One task per job of the list; a task skips a finished job and resumes an\n";
            s += "# interrupted one, so any task may be rerun.\n";
            s += "export RAYON_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-1}\"\n";
            s += &format!(
                "exec {} campaign task {} --jobs-file {} --index \"$SLURM_ARRAY_TASK_ID\"\n",
                quoted(&program.display().to_string()),
                quoted(&dir.display().to_string()),
                quoted(&jobs_file.display().to_string())
            );
            Array {
                level,
                script_path,
                script: s,
                jobs_file,
                jobs: jobs.iter().map(|j| j.name.clone()).collect(),
            }
        })
        .collect()
}

/// The recorded submissions of a campaign directory.
pub fn submissions(dir: &Path) -> Vec<Submission> {
    std::fs::read_to_string(dir.join(SLURM_DIR).join(SUBMISSIONS))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default()
}

/// Writes the arrays' scripts and lists and submits them in level order, each after
/// the previous (`afterok`); records each id as soon as sbatch returns it.
pub fn submit(dir: &Path, arrays: &[Array]) -> Result<Vec<Submission>> {
    let sbatch = find_program("sbatch").ok_or(Error::Missing {
        field: "sbatch",
        how: "a Slurm installation with sbatch on PATH (or run the campaign here with `vesicle campaign run DIR`)",
    })?;
    let slurm_dir = dir.join(SLURM_DIR);
    std::fs::create_dir_all(&slurm_dir).map_err(io_error(&slurm_dir))?;
    let mut recorded = submissions(dir);
    let mut new = Vec::new();
    let mut previous: Option<String> = None;
    for a in arrays {
        write_atomically(&a.jobs_file, (a.jobs.join("\n") + "\n").as_bytes())
            .map_err(io_error(&a.jobs_file))?;
        write_atomically(&a.script_path, a.script.as_bytes()).map_err(io_error(&a.script_path))?;
        let mut command = Command::new(&sbatch);
        command.arg("--parsable");
        if let Some(id) = &previous {
            command.arg(format!("--dependency=afterok:{id}"));
        }
        command.arg(&a.script_path);
        let output = command.output().map_err(io_error(&sbatch))?;
        if !output.status.success() {
            return Err(Error::Campaign {
                path: a.script_path.display().to_string(),
                message: format!(
                    "sbatch refused it ({}): {}{}",
                    output.status,
                    String::from_utf8_lossy(&output.stderr).trim(),
                    if new.is_empty() {
                        String::new()
                    } else {
                        format!("; the arrays before it were submitted and are recorded in {SLURM_DIR}/{SUBMISSIONS}")
                    }
                ),
            });
        }
        // --parsable prints "id" or "id;cluster".
        let id = String::from_utf8_lossy(&output.stdout)
            .trim()
            .split(';')
            .next()
            .unwrap_or_default()
            .to_string();
        let s = Submission {
            slurm_job: id.clone(),
            level: a.level,
            script: a.script_path.clone(),
            jobs_file: a.jobs_file.clone(),
            jobs: a.jobs.clone(),
        };
        recorded.push(s.clone());
        new.push(s);
        let path = slurm_dir.join(SUBMISSIONS);
        write_atomically(&path, serde_json::to_string_pretty(&recorded)?.as_bytes())
            .map_err(io_error(&path))?;
        previous = Some(id);
    }
    Ok(new)
}

/// What Slurm says of the campaign's tasks: job name → (Slurm state, task id).
/// From `squeue` (queued and running tasks), then `sacct` where accounting is
/// available (finished ones). Empty without Slurm.
pub fn slurm_states(dir: &Path) -> BTreeMap<String, (String, String)> {
    let mut out = BTreeMap::new();
    let subs = submissions(dir);
    if subs.is_empty() {
        return out;
    }
    let ids: Vec<&str> = subs.iter().map(|s| s.slurm_job.as_str()).collect();
    let task_job = |array: &str, task: &str| -> Option<String> {
        let s = subs.iter().find(|s| s.slurm_job == array)?;
        s.jobs.get(task.parse::<usize>().ok()?).cloned()
    };
    // sacct first, so that squeue's live view wins for tasks it still lists.
    if find_program("sacct").is_some() {
        if let Ok(o) = Command::new("sacct")
            .args(["-n", "-P", "-X", "-o", "JobID,State", "-j", &ids.join(",")])
            .output()
        {
            if o.status.success() {
                for line in String::from_utf8_lossy(&o.stdout).lines() {
                    if let Some((id, state)) = line.split_once('|') {
                        if let Some((array, task)) = id.split_once('_') {
                            if let Some(job) = task_job(array, task) {
                                out.insert(
                                    job,
                                    (
                                        state.split_whitespace().next().unwrap_or("").to_string(),
                                        id.to_string(),
                                    ),
                                );
                            }
                        }
                    }
                }
            }
        }
    }
    if find_program("squeue").is_some() {
        if let Ok(o) = Command::new("squeue")
            .args(["-h", "-r", "-o", "%i %T", "-j", &ids.join(",")])
            .output()
        {
            for line in String::from_utf8_lossy(&o.stdout).lines() {
                if let Some((id, state)) = line.split_once(' ') {
                    if let Some((array, task)) = id.split_once('_') {
                        if let Some(job) = task_job(array, task) {
                            out.insert(job, (state.trim().to_string(), id.to_string()));
                        }
                    }
                }
            }
        }
    }
    out
}

/// The Slurm states of a task that is queued or running.
pub fn is_active(state: &str) -> bool {
    matches!(
        state,
        "PENDING"
            | "RUNNING"
            | "CONFIGURING"
            | "COMPLETING"
            | "REQUEUED"
            | "RESIZING"
            | "SUSPENDED"
    )
}

/// A job's state with Slurm's view folded in: a task Slurm runs or queues is
/// running/queued; a task Slurm ended without a done marker failed, with Slurm's
/// reason.
pub fn combined_state(
    dir: &Path,
    job: &Job,
    slurm: &BTreeMap<String, (String, String)>,
) -> (JobState, Option<String>) {
    let local = job_state(dir, job);
    let Some((state, id)) = slurm.get(&job.name) else {
        return (local, None);
    };
    let note = Some(format!("Slurm task {id}: {state}"));
    match local {
        JobState::Done => (JobState::Done, note),
        _ if state == "PENDING" => (JobState::Pending, note),
        _ if is_active(state) => (
            JobState::Running {
                pid: 0,
                host: "slurm".into(),
            },
            note,
        ),
        JobState::Failed { reason } => (JobState::Failed { reason }, note),
        JobState::Running { .. } | JobState::Pending
            if !is_active(state) && state != "COMPLETED" =>
        {
            (
                JobState::Failed {
                    reason: format!("Slurm task {id} ended {state}"),
                },
                note,
            )
        }
        other => (other, note),
    }
}
