//! The state of a job, from the files in its directory, and the execution of one job.
//!
//! - `done.json` {recipe}: written (atomically) after the command exited 0 and every
//!   run file it writes is marked complete (the run file's root attribute `complete`).
//!   A job is done when this marker carries the job's recipe and its run file is
//!   still complete.
//! - `running.json` {pid, host, started, slurm}: the process running the command; a
//!   marker whose process no longer runs on this host is an interrupted job.
//! - `failed.json` {recipe, exit, reason}: the last attempt failed; the reason is the
//!   command's last `error:` line from `log`.
//! - `log`: the standard output and error of every attempt, appended.
//!
//! Executing a job is idempotent: a done job is skipped; a job whose run file holds
//! states continues it with the resume command; a run file that holds none or cannot
//! be read (a process killed while creating it) is moved aside and the job starts
//! over. So a local rerun and a Slurm array task run the same code.
//!
//! A local run executes jobs on several threads of one process, so one thread may
//! start a job's command while another has a run file open. The HDF5 library opens
//! files without close-on-exec and locks them with `flock`, and a lock belongs to the
//! open file, which a child inherits and keeps through `exec`: the command would hold
//! the other job's run file locked for its whole life, and that job's next open for
//! writing fails (`unable to lock file`). So every run file this module opens is
//! opened, read and closed under [`RUN_FILES`], and commands are started under it
//! too: no HDF5 file of this process is open when it forks.

use super::plan::{Job, JOB_FILE};
use crate::error::{Error, Result};
use crate::io::run_file::RunFile;
use crate::io::write_atomically;
use serde::{Deserialize, Serialize};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// Held while a run file is open in this process and while a command is started
/// (module doc).
static RUN_FILES: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// `read` applied to the run file at `path`, opened and closed under [`RUN_FILES`].
fn with_run_file<T>(
    path: &Path,
    read: impl FnOnce(std::result::Result<RunFile, crate::io::IoError>) -> T,
) -> T {
    // A worker that panicked holding the guard left no file open: the guard stays usable.
    let _guard = RUN_FILES
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    read(RunFile::open(path))
}

/// Every run file of `outputs` (relative to `dir`) exists and is marked complete.
fn outputs_complete(dir: &Path, outputs: &[PathBuf]) -> bool {
    outputs
        .iter()
        .all(|o| with_run_file(&dir.join(o), |r| r.is_ok_and(|r| r.is_complete())))
}

pub const DONE: &str = "done.json";
pub const RUNNING: &str = "running.json";
pub const FAILED: &str = "failed.json";
pub const LOG: &str = "log";

#[derive(Debug, Serialize, Deserialize)]
pub struct Done {
    pub recipe: String,
}

#[derive(Debug, Serialize, Deserialize)]
pub struct Running {
    pub pid: u32,
    pub host: String,
    pub started: u64,
    pub slurm: Option<String>,
    /// The command line it runs (to tell it from a process that reused the pid).
    pub command: Vec<String>,
}

#[derive(Debug, Serialize, Deserialize)]
pub struct Failed {
    pub recipe: String,
    pub exit: Option<i32>,
    pub reason: String,
}

/// What a job's directory says about it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum JobState {
    Done,
    Running { pid: u32, host: String },
    Failed { reason: String },
    Pending,
}

impl JobState {
    pub fn name(&self) -> &'static str {
        match self {
            JobState::Done => "done",
            JobState::Running { .. } => "running",
            JobState::Failed { .. } => "failed",
            JobState::Pending => "pending",
        }
    }
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> Error {
    let path = path.display().to_string();
    move |source| Error::Io { path, source }
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Option<T> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

/// This machine's name (Slurm's node name on a cluster).
pub fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

/// The process `pid` runs on this machine and is running `marker` (its command line
/// contains it), so a reused pid is not mistaken for the job.
fn alive(pid: u32, marker: &str) -> bool {
    std::fs::read(format!("/proc/{pid}/cmdline"))
        .map(|c| {
            let c = String::from_utf8_lossy(&c).replace('\0', " ");
            c.contains(marker)
        })
        .unwrap_or(false)
}

/// The job is done (module doc).
pub fn is_done(dir: &Path, job: &Job) -> bool {
    let jd = dir.join(job.dir());
    let Some(done) = read_json::<Done>(&jd.join(DONE)) else {
        return false;
    };
    done.recipe == job.recipe && outputs_complete(dir, &job.outputs)
}

/// The state of a job from its directory (without asking Slurm).
pub fn job_state(dir: &Path, job: &Job) -> JobState {
    if is_done(dir, job) {
        return JobState::Done;
    }
    let jd = dir.join(job.dir());
    if let Some(r) = read_json::<Running>(&jd.join(RUNNING)) {
        if r.host != host() {
            // Another node's process: only Slurm knows (the caller asks it).
            return JobState::Running {
                pid: r.pid,
                host: r.host,
            };
        }
        if alive(r.pid, &r.command.join(" ")) {
            return JobState::Running {
                pid: r.pid,
                host: r.host,
            };
        }
        return JobState::Failed {
            reason: format!(
                "interrupted: process {} on {} stopped without finishing{}",
                r.pid,
                r.host,
                last_error(&jd).map_or(String::new(), |e| format!(" ({e})"))
            ),
        };
    }
    if let Some(f) = read_json::<Failed>(&jd.join(FAILED)) {
        return JobState::Failed { reason: f.reason };
    }
    JobState::Pending
}

/// The last `error:` line of the job's log, else its last line.
pub fn last_error(job_dir: &Path) -> Option<String> {
    let log = std::fs::read_to_string(job_dir.join(LOG)).ok()?;
    let lines: Vec<&str> = log.lines().filter(|l| !l.trim().is_empty()).collect();
    lines
        .iter()
        .rev()
        .find(|l| l.starts_with("error:"))
        .or(lines.last())
        .map(|l| l.trim().to_string())
}

/// How executing a job ended.
#[derive(Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Already done: nothing ran.
    Skipped,
    Finished {
        resumed: bool,
    },
    Failed {
        reason: String,
    },
}

fn now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// The command line to run and whether it resumes (module doc); moves an unusable
/// run file aside.
fn command_for(dir: &Path, job: &Job, log: &mut std::fs::File) -> Result<(Vec<String>, bool)> {
    let (Some(run), Some(resume)) = (job.run_file(), &job.resume_command) else {
        return Ok((job.command.clone(), false));
    };
    let path = dir.join(run);
    if !path.exists() {
        return Ok((job.command.clone(), false));
    }
    match with_run_file(&path, |r| r.map(|r| r.n_states())) {
        Ok(n) if n > 0 => Ok((resume.clone(), true)),
        found => {
            let why = match found {
                Ok(_) => "it holds no state".to_string(),
                Err(e) => format!("it cannot be read: {e}"),
            };
            let aside = path.with_extension(format!("h5.unusable-{}", now()));
            std::fs::rename(&path, &aside).map_err(io_error(&path))?;
            let _ = std::fs::remove_file(crate::io::run_file::xdmf_path(&path));
            let _ = writeln!(
                log,
                "campaign: {} moved to {} ({why}); starting over",
                path.display(),
                aside.display()
            );
            Ok((job.command.clone(), false))
        }
    }
}

/// Runs one job with `program` (the `vesicle` executable) in the campaign directory
/// `dir`, idempotently (module doc). `Err` is a failure of the campaign itself (an
/// unwritable directory); a failed command is `Ok(Outcome::Failed)`.
pub fn execute(dir: &Path, job: &Job, program: &Path, slurm: Option<String>) -> Result<Outcome> {
    if is_done(dir, job) {
        return Ok(Outcome::Skipped);
    }
    let jd = dir.join(job.dir());
    if !jd.join(JOB_FILE).exists() {
        return Err(Error::Missing {
            field: "job directory",
            how: "`vesicle campaign plan FILE -o DIR` before running it",
        });
    }
    if let JobState::Running { pid, host: h } = job_state(dir, job) {
        if h == host() {
            return Ok(Outcome::Failed {
                reason: format!("already running as process {pid}"),
            });
        }
    }
    let log_path = jd.join(LOG);
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .map_err(io_error(&log_path))?;
    let (command, resumed) = command_for(dir, job, &mut log)?;
    writeln!(
        log,
        "campaign: {} vesicle {}",
        if resumed { "resuming:" } else { "running:" },
        command.join(" ")
    )
    .map_err(io_error(&log_path))?;
    let err_log = log.try_clone().map_err(io_error(&log_path))?;
    let mut command_line = Command::new(program);
    command_line
        .args(&command)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(log.try_clone().map_err(io_error(&log_path))?)
        .stderr(err_log);
    let mut child = {
        let _guard = RUN_FILES
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        command_line.spawn().map_err(io_error(program))?
    };
    let running = Running {
        pid: child.id(),
        host: host(),
        started: now(),
        slurm,
        command: command.clone(),
    };
    let marker = jd.join(RUNNING);
    write_atomically(&marker, serde_json::to_string(&running)?.as_bytes())
        .map_err(io_error(&marker))?;
    let status = child.wait().map_err(io_error(program))?;
    let outputs_complete = outputs_complete(dir, &job.outputs);
    let outcome = if status.success() && outputs_complete {
        let done = jd.join(DONE);
        write_atomically(
            &done,
            serde_json::to_string(&Done {
                recipe: job.recipe.clone(),
            })?
            .as_bytes(),
        )
        .map_err(io_error(&done))?;
        let _ = std::fs::remove_file(jd.join(FAILED));
        Outcome::Finished { resumed }
    } else {
        let reason = if status.success() {
            "the command exited 0 but its run file is not marked complete".to_string()
        } else {
            let what = match status.code() {
                Some(c) => format!("exit code {c}"),
                None => "killed by a signal".to_string(),
            };
            format!("{what}: {}", last_error(&jd).unwrap_or_default())
        };
        let failed = jd.join(FAILED);
        write_atomically(
            &failed,
            serde_json::to_string(&Failed {
                recipe: job.recipe.clone(),
                exit: status.code(),
                reason: reason.clone(),
            })?
            .as_bytes(),
        )
        .map_err(io_error(&failed))?;
        Outcome::Failed { reason }
    };
    let _ = std::fs::remove_file(&marker);
    Ok(outcome)
}

/// The path of a job's directory file.
pub fn job_file(dir: &Path, job: &Job, file: &str) -> PathBuf {
    dir.join(job.dir()).join(file)
}
