//! Planning: a campaign expanded into one job per (grid point, step), each a directory
//! `jobs/POINT/STEP/` holding its recipe (`job.json`), and an index (`campaign.json`).
//!
//! A job is exactly its command line: the `vesicle` subcommand and its arguments, run
//! with the campaign directory as working directory (its paths are relative to it, the
//! inputs absolute). A job that writes a run file also has a resume command line: the
//! same with `--resume`, without the arguments that only start a run (`--from`,
//! `--init`, `--branch-point`, `--direction`, `--mode`, `--refine`), used when its run
//! file already holds states. The recipe hash (FNV-1a, 64 bit) covers both command
//! lines and the contents of the input files, so an edited mesh or scene is a changed
//! recipe too.
//!
//! Planning again into the same directory keeps every job whose recipe is unchanged,
//! adds the new ones, and refuses, before writing anything, when a job's recipe
//! changed (its results would silently belong to another recipe).

use super::spec::{placeholders, point_map, Campaign, GridPoint};
use crate::error::{Error, Result};
use crate::io::write_atomically;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The index file of a campaign directory.
pub const INDEX: &str = "campaign.json";
/// A job's recipe file in its directory.
pub const JOB_FILE: &str = "job.json";
/// The run file a job writes (when its command writes one).
pub const RUN_FILE: &str = "run.h5";

/// An input file and the hash of its contents.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Input {
    pub path: PathBuf,
    pub fnv: String,
}

/// One job: a step at a grid point.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Job {
    /// `POINT/STEP`; also its directory under `jobs/`.
    pub name: String,
    pub step: String,
    pub point: BTreeMap<String, String>,
    /// 0 for steps that need none, else 1 + the largest level of those it needs.
    pub level: usize,
    /// Names of the jobs it needs.
    pub after: Vec<String>,
    /// The subcommand and its arguments (without the program).
    pub command: Vec<String>,
    /// The command continuing an interrupted run (jobs that write a run file).
    pub resume_command: Option<Vec<String>>,
    /// Files the job writes, relative to the campaign directory.
    pub outputs: Vec<PathBuf>,
    pub inputs: Vec<Input>,
    pub recipe: String,
}

impl Job {
    /// The job's directory, relative to the campaign directory.
    pub fn dir(&self) -> PathBuf {
        Path::new("jobs").join(&self.name)
    }
    /// The run file it writes, if any.
    pub fn run_file(&self) -> Option<&PathBuf> {
        self.outputs.first()
    }
}

/// The index: every job of the campaign directory, in plan order.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Index {
    pub campaign: String,
    /// The campaign file planned last.
    pub file: PathBuf,
    pub jobs: Vec<Job>,
}

impl Index {
    /// Reads `DIR/campaign.json`.
    pub fn read(dir: &Path) -> Result<Index> {
        let path = dir.join(INDEX);
        let text = std::fs::read_to_string(&path).map_err(|source| Error::Io {
            path: path.display().to_string(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|e| Error::Campaign {
            path: path.display().to_string(),
            message: format!("not a campaign index ({e}); plan it with `vesicle campaign plan`"),
        })
    }
    pub fn job(&self, name: &str) -> Option<&Job> {
        self.jobs.iter().find(|j| j.name == name)
    }
}

/// FNV-1a, 64 bit: a stable hash of bytes (the standard library's is not stable).
pub fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

fn input(path: &Path) -> Result<Input> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.display().to_string(),
        source,
    })?;
    Ok(Input {
        path: path.to_path_buf(),
        fnv: fnv1a(&bytes),
    })
}

/// Arguments (with their value) a resumed run must not repeat.
const START_ONLY: [&str; 6] = [
    "--from",
    "--init",
    "--branch-point",
    "--direction",
    "--mode",
    "--refine",
];

/// The resume command line of a start command line (module doc).
fn resume_of(command: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    let mut skip = false;
    for a in command {
        if std::mem::take(&mut skip) {
            continue;
        }
        if START_ONLY.contains(&a.as_str()) {
            skip = true;
            continue;
        }
        if START_ONLY.iter().any(|f| a.starts_with(&format!("{f}="))) {
            continue;
        }
        out.push(a.clone());
    }
    out.push("--resume".into());
    out
}

/// The jobs of a campaign, in plan order (point by point, steps in dependency order).
pub fn jobs(campaign: &Campaign) -> Result<Vec<Job>> {
    let mut jobs = Vec::new();
    let mut level: BTreeMap<&str, usize> = BTreeMap::new();
    for step in &campaign.steps {
        let l = step
            .after
            .iter()
            .map(|a| level[a.as_str()] + 1)
            .max()
            .unwrap_or(0);
        level.insert(&step.name, l);
    }
    for point in campaign.points() {
        let pname = point.name();
        for step in &campaign.steps {
            jobs.push(job_of(
                campaign,
                &point,
                &pname,
                step,
                level[step.name.as_str()],
            )?);
        }
    }
    Ok(jobs)
}

fn job_of(
    campaign: &Campaign,
    point: &GridPoint,
    pname: &str,
    step: &super::spec::Step,
    level: usize,
) -> Result<Job> {
    let name = format!("{pname}/{}", step.name);
    let run_of = |s: &str| Path::new("jobs").join(pname).join(s).join(RUN_FILE);
    let mut command = vec![step.command.clone()];
    let mut inputs = Vec::new();
    for a in &step.args {
        let mut arg = a.clone();
        for dep in placeholders(a) {
            arg = arg.replace(&format!("{{{dep}}}"), &run_of(dep).display().to_string());
        }
        command.push(arg);
    }
    if step.writes_run && step.after.is_empty() {
        if let Some(scene) = &campaign.scene {
            command.extend(["--scene".into(), scene.display().to_string()]);
            inputs.push(input(scene)?);
        }
        if let Some(mesh) = point.mesh.as_ref().or(campaign.mesh.as_ref()) {
            command.extend(["--mesh".into(), mesh.display().to_string()]);
            inputs.push(input(mesh)?);
        }
        for (key, value) in &point.values {
            command.extend([key.flag().to_string(), value.to_string()]);
        }
    }
    let (outputs, resume_command) = if step.writes_run {
        let out = run_of(&step.name);
        command.extend(["-o".into(), out.display().to_string()]);
        (vec![out], Some(resume_of(&command)))
    } else {
        (Vec::new(), None)
    };
    let after: Vec<String> = step.after.iter().map(|s| format!("{pname}/{s}")).collect();
    let recipe =
        fnv1a(serde_json::to_string(&(&command, &resume_command, &inputs, &after))?.as_bytes());
    Ok(Job {
        name,
        step: step.name.clone(),
        point: point_map(point),
        level,
        after,
        command,
        resume_command,
        outputs,
        inputs,
        recipe,
    })
}

/// What planning did.
#[derive(Debug, Default, Serialize)]
pub struct PlanSummary {
    pub jobs: usize,
    pub added: Vec<String>,
    pub kept: usize,
    /// Jobs of an earlier plan that this campaign file no longer has (kept in the index).
    pub retained: Vec<String>,
}

/// Plans `campaign` (read from `file`) into `dir` (module doc).
pub fn plan(campaign: &Campaign, file: &Path, dir: &Path) -> Result<PlanSummary> {
    let new_jobs = jobs(campaign)?;
    let old = if dir.join(INDEX).exists() {
        Some(Index::read(dir)?)
    } else {
        None
    };
    // Every refusal before the first write.
    let mut summary = PlanSummary {
        jobs: new_jobs.len(),
        ..PlanSummary::default()
    };
    for job in &new_jobs {
        let recorded = dir.join(job.dir()).join(JOB_FILE);
        let previous: Option<Job> = match std::fs::read_to_string(&recorded) {
            Ok(text) => Some(serde_json::from_str(&text).map_err(|e| Error::Campaign {
                path: recorded.display().to_string(),
                message: format!("not a job file ({e})"),
            })?),
            Err(_) => old.as_ref().and_then(|o| o.job(&job.name).cloned()),
        };
        match previous {
            Some(p) if p.recipe != job.recipe => {
                return Err(Error::Campaign {
                    path: file.display().to_string(),
                    message: format!(
                        "the recipe of job {} changed (was {:?}, now {:?}); refusing to reuse its \
                         directory {}: plan into a new directory, or remove that job's directory \
                         to recompute it",
                        job.name,
                        p.command.join(" "),
                        job.command.join(" "),
                        dir.join(job.dir()).display()
                    ),
                });
            }
            Some(_) => summary.kept += 1,
            None => summary.added.push(job.name.clone()),
        }
    }
    let mut all = new_jobs.clone();
    if let Some(old) = &old {
        for job in &old.jobs {
            if !new_jobs.iter().any(|j| j.name == job.name) {
                summary.retained.push(job.name.clone());
                all.push(job.clone());
            }
        }
    }
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |source| Error::Io { path, source }
    };
    for job in &new_jobs {
        let jd = dir.join(job.dir());
        std::fs::create_dir_all(&jd).map_err(io(&jd))?;
        let path = jd.join(JOB_FILE);
        if !path.exists() {
            write_atomically(&path, serde_json::to_string_pretty(job)?.as_bytes())
                .map_err(io(&path))?;
        }
    }
    let index = Index {
        campaign: campaign.name.clone(),
        file: file.canonicalize().unwrap_or_else(|_| file.to_path_buf()),
        jobs: all,
    };
    let path = dir.join(INDEX);
    write_atomically(&path, serde_json::to_string_pretty(&index)?.as_bytes()).map_err(io(&path))?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resume_command_drops_the_start_arguments() {
        let c: Vec<String> = [
            "trace",
            "--from",
            "a.h5",
            "--vbar-end",
            "0.8",
            "--refine=1",
            "-o",
            "b.h5",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        assert_eq!(
            resume_of(&c),
            ["trace", "--vbar-end", "0.8", "-o", "b.h5", "--resume"]
        );
        assert_eq!(fnv1a(b""), "cbf29ce484222325");
    }
}
