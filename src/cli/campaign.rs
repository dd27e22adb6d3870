//! `vesicle campaign plan|run|submit|status|resubmit|collect`: parameter studies
//! ([`vesicle::campaign`]): a campaign file planned into a directory of jobs, run here
//! with N processes or on Slurm as job arrays, watched, resumed, and collected into
//! one table (CSV or HDF5) that `vesicle plot phase` draws.
//!
//! Every subcommand but `plan` takes the campaign directory; each job is a `vesicle`
//! subcommand run by this same executable, so the program that planned is the one
//! that runs (on a cluster: the path of this executable must be visible on the nodes).

use super::{check_overwrite, shown, Report};
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};
use vesicle::campaign::collect::collect;
use vesicle::campaign::local::run_local;
use vesicle::campaign::plan::{plan, Index, Job};
use vesicle::campaign::slurm::{
    arrays, combined_state, find_program, is_active, slurm_states, submissions, submit, Resources,
};
use vesicle::campaign::spec::Campaign;
use vesicle::campaign::state::{execute, job_state, JobState, Outcome};
use vesicle::error::{Error, Result};

#[derive(Subcommand, Debug)]
pub enum CampaignCommand {
    /// Expand a campaign file into one job directory per grid point and step, and an
    /// index; planning again adds only new jobs and refuses changed recipes.
    Plan(PlanArgs),
    /// Run the jobs here in dependency order, skipping finished ones and resuming
    /// interrupted ones.
    Run(RunArgs),
    /// Submit the jobs to Slurm: one job array per step level, each after the last.
    Submit(SubmitArgs),
    /// Done / running / failed / pending of every job, with the reasons of failures.
    Status(DirArgs),
    /// Submit again every job that is not done (failed, interrupted, never run).
    Resubmit(ResubmitArgs),
    /// One table of every state, special point and crossing of the campaign.
    Collect(CollectArgs),
    /// Run one job of a job list (what a Slurm array task runs).
    #[command(hide = true)]
    Task(TaskArgs),
}

#[derive(Args, Debug)]
pub struct PlanArgs {
    /// The campaign file (TOML; format in the module doc of vesicle::campaign::spec,
    /// examples in meshes/campaigns/).
    #[arg(value_name = "FILE")]
    file: PathBuf,
    /// The campaign directory (created if missing).
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    out: PathBuf,
}

#[derive(Args, Debug)]
pub struct DirArgs {
    /// The campaign directory (written by `vesicle campaign plan`).
    #[arg(value_name = "DIR")]
    dir: PathBuf,
}

#[derive(Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    dir: DirArgs,
    /// Jobs run at the same time (each a process).
    #[arg(long, value_name = "N", default_value_t = 1)]
    jobs: usize,
}

#[derive(Args, Debug)]
pub struct SlurmArgs {
    /// Slurm partition.
    #[arg(long, value_name = "P")]
    partition: Option<String>,
    /// Time limit of each task (Slurm's format, e.g. 2:00:00).
    #[arg(long, value_name = "T")]
    time: Option<String>,
    /// Memory of each task (e.g. 4G).
    #[arg(long, value_name = "M")]
    mem: Option<String>,
    /// CPUs of each task (also its RAYON_NUM_THREADS).
    #[arg(long, value_name = "C")]
    cpus_per_task: Option<u32>,
    /// At most K tasks of an array at once.
    #[arg(long, value_name = "K")]
    array_limit: Option<u32>,
    /// Print the scripts and the sbatch commands instead of submitting.
    #[arg(long)]
    dry_run: bool,
}

#[derive(Args, Debug)]
pub struct SubmitArgs {
    #[command(flatten)]
    dir: DirArgs,
    #[command(flatten)]
    slurm: SlurmArgs,
}

#[derive(Args, Debug)]
pub struct ResubmitArgs {
    #[command(flatten)]
    dir: DirArgs,
    /// Resubmit the failed and interrupted jobs and those after them (required: the
    /// only kind of resubmission).
    #[arg(long, required = true)]
    failed: bool,
    #[command(flatten)]
    slurm: SlurmArgs,
}

#[derive(Args, Debug)]
pub struct CollectArgs {
    #[command(flatten)]
    dir: DirArgs,
    /// The table: .csv or .h5.
    #[arg(short = 'o', long = "out", value_name = "TABLE")]
    out: PathBuf,
    /// Replace the table if it exists.
    #[arg(long)]
    force: bool,
}

#[derive(Args, Debug)]
pub struct TaskArgs {
    #[command(flatten)]
    dir: DirArgs,
    /// The job list of the array (one job name a line).
    #[arg(long, value_name = "FILE")]
    jobs_file: PathBuf,
    /// The line (0-based): the array task id.
    #[arg(long, value_name = "I")]
    index: usize,
}

pub fn run(command: &CampaignCommand) -> Result<Report> {
    match command {
        CampaignCommand::Plan(a) => plan_command(a),
        CampaignCommand::Run(a) => run_command(a),
        CampaignCommand::Submit(a) => submit_command(&a.dir, &a.slurm, false),
        CampaignCommand::Status(a) => status_command(a),
        CampaignCommand::Resubmit(a) => submit_command(&a.dir, &a.slurm, a.failed),
        CampaignCommand::Collect(a) => collect_command(a),
        CampaignCommand::Task(a) => task_command(a),
    }
}

fn program() -> Result<PathBuf> {
    std::env::current_exe().map_err(|source| Error::Io {
        path: "the vesicle executable".into(),
        source,
    })
}

/// The campaign directory, absolute (scripts and tasks run from elsewhere).
fn campaign_dir(dir: &Path) -> Result<(PathBuf, Index)> {
    let index = Index::read(dir)?;
    let abs = dir.canonicalize().map_err(|source| Error::Io {
        path: shown(dir),
        source,
    })?;
    Ok((abs, index))
}

fn plan_command(a: &PlanArgs) -> Result<Report> {
    let campaign = Campaign::read(&a.file)?;
    if a.out.exists() && !a.out.is_dir() {
        return Err(Error::Parameter {
            field: "out",
            value: shown(&a.out),
            allowed: "a directory (the campaign directory)",
        });
    }
    std::fs::create_dir_all(&a.out).map_err(|source| Error::Io {
        path: shown(&a.out),
        source,
    })?;
    let summary = plan(&campaign, &a.file, &a.out)?;
    let mut r = Report::new(format!(
        "campaign {} planned in {}: {} jobs ({} new, {} unchanged{})",
        campaign.name,
        shown(&a.out),
        summary.jobs,
        summary.added.len(),
        summary.kept,
        if summary.retained.is_empty() {
            String::new()
        } else {
            format!(", {} of an earlier plan kept", summary.retained.len())
        }
    ));
    r.put("campaign", &campaign.name)?;
    r.put("dir", shown(&a.out))?;
    r.put("jobs", summary.jobs)?;
    r.put("added", &summary.added)?;
    r.put("unchanged", summary.kept)?;
    r.put("retained", &summary.retained)?;
    Ok(r)
}

fn run_command(a: &RunArgs) -> Result<Report> {
    if a.jobs == 0 {
        return Err(Error::Parameter {
            field: "jobs",
            value: "0".into(),
            allowed: "at least 1",
        });
    }
    let (dir, index) = campaign_dir(&a.dir.dir)?;
    let s = run_local(&dir, &index, &program()?, a.jobs)?;
    if !s.failed.is_empty() {
        let list: Vec<String> = s.failed.iter().map(|(j, r)| format!("{j}: {r}")).collect();
        return Err(Error::Campaign {
            path: shown(&a.dir.dir),
            message: format!(
                "{} jobs failed ({} not started after them): {}; see each job's log, fix, and run again",
                s.failed.len(),
                s.blocked.len(),
                list.join("; ")
            ),
        });
    }
    let mut r = Report::new(format!(
        "campaign {}: {} jobs done ({} ran, {} of them resumed; {} were done already)",
        index.campaign, s.jobs, s.finished, s.resumed, s.skipped
    ));
    r.put("jobs", s.jobs)?;
    r.put("finished", s.finished)?;
    r.put("resumed", s.resumed)?;
    r.put("skipped", s.skipped)?;
    Ok(r)
}

fn resources(s: &SlurmArgs) -> Resources {
    Resources {
        partition: s.partition.clone(),
        time: s.time.clone(),
        mem: s.mem.clone(),
        cpus_per_task: s.cpus_per_task,
        array_limit: s.array_limit,
    }
}

fn submit_command(d: &DirArgs, s: &SlurmArgs, again: bool) -> Result<Report> {
    let (dir, index) = campaign_dir(&d.dir)?;
    if !s.dry_run && find_program("sbatch").is_none() {
        return Err(Error::Missing {
            field: "sbatch",
            how: "a Slurm installation with sbatch on PATH (or run the campaign here with `vesicle campaign run DIR`)",
        });
    }
    let slurm = slurm_states(&dir);
    let active: Vec<&String> = slurm
        .iter()
        .filter(|(_, (st, _))| is_active(st))
        .map(|(j, _)| j)
        .collect();
    if !active.is_empty() {
        return Err(Error::Campaign {
            path: shown(&d.dir),
            message: format!(
                "{} of its Slurm tasks are still queued or running (e.g. {}): wait for them or scancel them before submitting again",
                active.len(),
                active[0]
            ),
        });
    }
    let todo: Vec<&Job> = index
        .jobs
        .iter()
        .filter(|j| {
            let state = job_state(&dir, j);
            state != JobState::Done && !matches!(state, JobState::Running { .. })
        })
        .collect();
    if todo.is_empty() {
        let mut r = Report::new(format!(
            "campaign {}: every job is done or running; nothing to submit",
            index.campaign
        ));
        r.put("submitted", Vec::<String>::new())?;
        return Ok(r);
    }
    if !again && !submissions(&dir).is_empty() && !s.dry_run {
        return Err(Error::Campaign {
            path: shown(&d.dir),
            message: "was submitted before; `vesicle campaign resubmit DIR --failed` submits what is not done".into(),
        });
    }
    let tag = if again {
        format!("resubmit{}", submissions(&dir).len())
    } else {
        "submit".into()
    };
    let planned = arrays(&dir, &index, &todo, &tag, &program()?, &resources(s));
    if s.dry_run {
        let mut text = String::new();
        for (i, a) in planned.iter().enumerate() {
            text += &format!(
                "# {} ({} tasks: {})\n# sbatch --parsable{} {}\n{}\n",
                a.script_path.display(),
                a.jobs.len(),
                a.jobs.join(" "),
                if i == 0 {
                    String::new()
                } else {
                    " --dependency=afterok:<previous level's job id>".into()
                },
                a.script_path.display(),
                a.script
            );
        }
        let mut r = Report::new(format!("{}dry run: nothing was written or submitted", text));
        r.put(
            "arrays",
            planned
                .iter()
                .map(|a| (&a.script_path, &a.jobs))
                .collect::<Vec<_>>(),
        )?;
        return Ok(r);
    }
    let subs = submit(&dir, &planned)?;
    let mut r = Report::new(format!(
        "campaign {}: {} jobs submitted as {} job arrays ({})",
        index.campaign,
        todo.len(),
        subs.len(),
        subs.iter()
            .map(|s| format!("level {}: {}", s.level, s.slurm_job))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    r.put(
        "slurm_jobs",
        subs.iter().map(|s| &s.slurm_job).collect::<Vec<_>>(),
    )?;
    r.put("jobs", todo.iter().map(|j| &j.name).collect::<Vec<_>>())?;
    Ok(r)
}

#[derive(serde::Serialize)]
struct JobStatus<'a> {
    job: &'a str,
    step: &'a str,
    status: &'static str,
    reason: Option<String>,
    slurm: Option<String>,
}

fn status_command(d: &DirArgs) -> Result<Report> {
    let (dir, index) = campaign_dir(&d.dir)?;
    let slurm = slurm_states(&dir);
    let mut rows = Vec::new();
    let mut counts = std::collections::BTreeMap::<&str, usize>::new();
    for job in &index.jobs {
        let (state, slurm_note) = combined_state(&dir, job, &slurm);
        *counts.entry(state.name()).or_default() += 1;
        let reason = match &state {
            JobState::Failed { reason } => Some(reason.clone()),
            JobState::Running { pid, host } if *pid != 0 => {
                Some(format!("process {pid} on {host}"))
            }
            _ => None,
        };
        rows.push(JobStatus {
            job: &job.name,
            step: &job.step,
            status: state.name(),
            reason,
            slurm: slurm_note,
        });
    }
    let mut title = format!(
        "campaign {}: {} jobs: {} done, {} running, {} failed, {} pending",
        index.campaign,
        index.jobs.len(),
        counts.get("done").unwrap_or(&0),
        counts.get("running").unwrap_or(&0),
        counts.get("failed").unwrap_or(&0),
        counts.get("pending").unwrap_or(&0)
    );
    for row in &rows {
        title += &format!("\n  {:8} {}", row.status, row.job);
        if let Some(reason) = &row.reason {
            title += &format!(": {reason}");
        }
        if let Some(s) = &row.slurm {
            title += &format!(" [{s}]");
        }
    }
    let mut r = Report::new(title);
    r.put("counts", &counts)?;
    r.put("jobs", &rows)?;
    Ok(r)
}

fn collect_command(a: &CollectArgs) -> Result<Report> {
    check_overwrite(&a.out, a.force, &[])?;
    if !matches!(
        a.out.extension().and_then(|e| e.to_str()),
        Some("csv" | "h5")
    ) {
        return Err(Error::OutputFormat {
            path: shown(&a.out),
        });
    }
    let (dir, index) = campaign_dir(&a.dir.dir)?;
    let (table, missing) = collect(&dir, &index)?;
    table.write(&a.out)?;
    let states = table
        .column("kind")
        .filter(|k| k.text() == Some("state"))
        .count();
    let mut r = Report::new(format!(
        "{}: {} rows ({} states) from {} jobs{}",
        shown(&a.out),
        table.rows.len(),
        states,
        index.jobs.len(),
        if missing.is_empty() {
            String::new()
        } else {
            format!(
                "; {} runs not complete yet, left out: {}",
                missing.len(),
                missing.join(", ")
            )
        }
    ));
    r.put("table", shown(&a.out))?;
    r.put("rows", table.rows.len())?;
    r.put("states", states)?;
    r.put("missing", &missing)?;
    Ok(r)
}

fn task_command(a: &TaskArgs) -> Result<Report> {
    let (dir, index) = campaign_dir(&a.dir.dir)?;
    let list = std::fs::read_to_string(&a.jobs_file).map_err(|source| Error::Io {
        path: shown(&a.jobs_file),
        source,
    })?;
    let name = list.lines().nth(a.index).ok_or(Error::Parameter {
        field: "index",
        value: a.index.to_string(),
        allowed: "a line of the job list",
    })?;
    let job = index.job(name).ok_or_else(|| Error::Campaign {
        path: shown(&a.jobs_file),
        message: format!("job {name} is not in the campaign's index"),
    })?;
    for dep in &job.after {
        let ok = index
            .job(dep)
            .is_some_and(|d| job_state(&dir, d) == JobState::Done);
        if !ok {
            return Err(Error::Campaign {
                path: shown(&a.jobs_file),
                message: format!("job {name} needs {dep}, which is not done"),
            });
        }
    }
    let slurm = std::env::var("SLURM_ARRAY_JOB_ID").ok().map(|id| {
        format!(
            "{id}_{}",
            std::env::var("SLURM_ARRAY_TASK_ID").unwrap_or_default()
        )
    });
    match execute(&dir, job, &program()?, slurm)? {
        Outcome::Failed { reason } => Err(Error::Campaign {
            path: shown(&dir.join(job.dir())),
            message: format!("job {name} failed: {reason}"),
        }),
        outcome => {
            let mut r = Report::new(format!("job {name}: {outcome:?}"));
            r.put("job", name)?;
            Ok(r)
        }
    }
}
