//! Running a campaign on this machine: the jobs in dependency order, at most `n`
//! processes at a time, each job executed by [`super::state::execute`] (done jobs
//! skipped, interrupted ones resumed). A job whose dependency failed is not started
//! (reported as blocked); the others go on. One progress line per job goes to
//! stderr as it finishes.

use super::plan::{Index, Job};
use super::state::{execute, Outcome};
use crate::error::Result;
use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::Path;
use std::sync::{Condvar, Mutex};
use std::time::Instant;

/// What a local run did.
#[derive(Debug, Default, serde::Serialize)]
pub struct RunSummary {
    pub jobs: usize,
    pub skipped: usize,
    pub finished: usize,
    pub resumed: usize,
    /// Failed jobs and their reasons.
    pub failed: Vec<(String, String)>,
    /// Jobs not started because a job they need failed.
    pub blocked: Vec<String>,
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Slot {
    Waiting,
    Taken,
    Ok,
    Bad,
}

/// Runs every job of `index` in `dir` with `n` processes (module doc).
pub fn run_local(dir: &Path, index: &Index, program: &Path, n: usize) -> Result<RunSummary> {
    let jobs = &index.jobs;
    let position: BTreeMap<&str, usize> = jobs
        .iter()
        .enumerate()
        .map(|(i, j)| (j.name.as_str(), i))
        .collect();
    let state = Mutex::new((
        vec![Slot::Waiting; jobs.len()],
        RunSummary {
            jobs: jobs.len(),
            ..RunSummary::default()
        },
        0usize,
        None::<crate::error::Error>,
    ));
    let wake = Condvar::new();
    let total = jobs.len();
    // The next job whose dependencies all finished; dependents of a failure are
    // marked and reported.
    let next = |slots: &mut Vec<Slot>, summary: &mut RunSummary| -> Option<usize> {
        loop {
            let mut changed = false;
            for (i, job) in jobs.iter().enumerate() {
                if slots[i] == Slot::Waiting
                    && job.after.iter().any(|a| {
                        position
                            .get(a.as_str())
                            .is_some_and(|&p| slots[p] == Slot::Bad)
                    })
                {
                    slots[i] = Slot::Bad;
                    summary.blocked.push(job.name.clone());
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        jobs.iter().enumerate().position(|(i, job)| {
            slots[i] == Slot::Waiting
                && job.after.iter().all(|a| {
                    position
                        .get(a.as_str())
                        .is_none_or(|&p| slots[p] == Slot::Ok)
                })
        })
    };
    std::thread::scope(|scope| {
        for _ in 0..n.max(1) {
            scope.spawn(|| loop {
                let i = {
                    let mut guard = state.lock().expect("no worker panics holding the lock");
                    loop {
                        let (slots, summary, _, error) = &mut *guard;
                        if error.is_some() {
                            return;
                        }
                        if let Some(i) = next(slots, summary) {
                            slots[i] = Slot::Taken;
                            break i;
                        }
                        if !slots.contains(&Slot::Taken) {
                            wake.notify_all();
                            return;
                        }
                        guard = wake.wait(guard).expect("no worker panics holding the lock");
                    }
                };
                let job: &Job = &jobs[i];
                let start = Instant::now();
                let outcome = execute(dir, job, program, None);
                let mut guard = state.lock().expect("no worker panics holding the lock");
                let (slots, summary, count, error) = &mut *guard;
                *count += 1;
                let seconds = start.elapsed().as_secs_f64();
                let line = match outcome {
                    Ok(Outcome::Skipped) => {
                        slots[i] = Slot::Ok;
                        summary.skipped += 1;
                        format!("done already  {}", job.name)
                    }
                    Ok(Outcome::Finished { resumed }) => {
                        slots[i] = Slot::Ok;
                        summary.finished += 1;
                        if resumed {
                            summary.resumed += 1;
                        }
                        format!(
                            "{}  {} ({seconds:.1} s)",
                            if resumed { "resumed, done" } else { "done" },
                            job.name
                        )
                    }
                    Ok(Outcome::Failed { reason }) => {
                        slots[i] = Slot::Bad;
                        summary.failed.push((job.name.clone(), reason.clone()));
                        format!("FAILED  {} ({seconds:.1} s): {reason}", job.name)
                    }
                    Err(e) => {
                        slots[i] = Slot::Bad;
                        let line = format!("FAILED  {}: {e}", job.name);
                        *error = Some(e);
                        line
                    }
                };
                let _ = writeln!(std::io::stderr(), "[{count}/{total}] {line}");
                wake.notify_all();
            });
        }
    });
    let (_, summary, _, error) = state.into_inner().expect("no worker panicked");
    match error {
        Some(e) => Err(e),
        None => Ok(summary),
    }
}
