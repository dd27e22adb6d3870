//! Campaigns: parameter studies of many runs, planned once, run locally or as Slurm
//! job arrays, resumable at every level, and collected into one table.
//!
//! - [`spec`]: the campaign file (a base scene, a parameter grid, a recipe of steps);
//! - [`plan`]: its expansion into jobs (one directory per grid point and step, with
//!   the job's exact command line and recipe hash) and the index;
//! - [`state`]: what a job's directory says (done, running, failed, pending) and the
//!   idempotent, resuming execution of one job;
//! - [`local`]: all jobs on this machine, in dependency order, N at a time;
//! - [`slurm`]: job arrays per step level, their submission and Slurm's view of them;
//! - [`collect`]: every stored state, special point and crossing in one table;
//! - [`phase`]: the phase map of a table (lowest-energy stable class per cell).
//!
//! A job runs `vesicle` itself as a subprocess, so what a job computes is exactly its
//! recorded command line, and a step is any subcommand that takes the run files of the
//! steps before it.

pub mod collect;
pub mod local;
pub mod phase;
pub mod plan;
pub mod slurm;
pub mod spec;
pub mod state;
