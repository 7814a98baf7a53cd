//! `swarmlens sweep`: a sweep's jobs run on a local pool and gathered into one table, or, for another
//! scheduler, listed (`--list`), run one at a time (`--job ID`) and gathered (`--gather`)
//! ([`crate::study::sweep`]).

use crate::error::{Error, Result};
use crate::study::sweep::{self, Sweep};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `swarmlens sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The sweep file (TOML; docs/sweep.md).
    #[arg(long)]
    pub config: PathBuf,
    /// The sweep's directory: jobs/ID/ per job, results.csv, results.json and results.md.
    #[arg(long)]
    pub out: PathBuf,
    /// Jobs run at once (default: the cores divided by --threads-per-job, at least 1).
    #[arg(long)]
    pub workers: Option<usize>,
    /// Threads of each job's training (default 1). The results are the same bit for bit at the same
    /// value, whichever pool runs the jobs.
    #[arg(long, default_value_t = 1)]
    pub threads_per_job: usize,
    /// Print the jobs, one JSON line each (id, seed, settings, world, done), and run nothing.
    #[arg(long, conflicts_with_all = ["job", "gather", "workers"])]
    pub list: bool,
    /// Run this job only (nothing if it is finished), by its id from --list.
    #[arg(long, conflicts_with_all = ["gather", "workers"])]
    pub job: Option<String>,
    /// Only write the table from the finished jobs (refused, listing them, while any is unfinished).
    #[arg(long, conflicts_with = "workers")]
    pub gather: bool,
}

/// Run `swarmlens sweep`.
pub fn run(a: &SweepArgs) -> Result<()> {
    if a.threads_per_job == 0 {
        return Err(Error::flag("--threads-per-job", "must be > 0"));
    }
    if a.workers == Some(0) {
        return Err(Error::flag("--workers", "must be > 0"));
    }
    let sweep = Sweep::load(&a.config)?;
    if a.list {
        for job in sweep.jobs() {
            let mut line = serde_json::json!(job);
            line["done"] = sweep::job_done(&a.out, &job).into();
            println!("{line}");
        }
        return Ok(());
    }
    crate::io::probe_dir("--out", &a.out)?;
    if let Some(id) = &a.job {
        let job = sweep
            .jobs()
            .into_iter()
            .find(|j| &j.id == id)
            .ok_or_else(|| {
                Error::flag(
                    "--job",
                    format!(
                        "{} has no job {id:?} (--list lists them)",
                        a.config.display()
                    ),
                )
            })?;
        return sweep::run_job(&sweep, &job, &a.out, a.threads_per_job);
    }
    let csv = if a.gather {
        sweep::gather(&sweep, &a.out)?
    } else {
        let workers = a.workers.unwrap_or_else(|| {
            let cores = std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1);
            (cores / a.threads_per_job).max(1)
        });
        sweep::run_local(&sweep, &a.out, workers, a.threads_per_job)?
    };
    println!("{}", csv.display());
    Ok(())
}
