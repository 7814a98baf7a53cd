//! A job's run and the local pool. A job writes, in `DIR/jobs/ID/`: `train.toml` (its training config),
//! `run/` (the training run, as `swarmlens train --out` writes it), `eval.json` (its model's evaluation,
//! the `summary.json` of `swarmlens eval`) and, last, `done.json`, the marker that it is finished. Every
//! file is written atomically, so a job stopped at any point has no marker and runs again: from its
//! training checkpoint when it has one (bit for bit the run it would have been), else from the start.

use super::{Job, Sweep};
use crate::error::{Error, Result};
use crate::eval::EvalOptions;
use crate::train::RunOutcome;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The marker of a finished job, in its directory.
pub const DONE: &str = "done.json";

/// The evaluation of a job's model, in its directory.
pub const EVAL: &str = "eval.json";

/// The directory of `job` in the sweep's output `out`: `out/jobs/ID/`.
pub fn job_dir(out: &Path, job: &Job) -> PathBuf {
    out.join("jobs").join(&job.id)
}

/// Whether `job` is finished in `out` (its `done.json` exists).
pub fn job_done(out: &Path, job: &Job) -> bool {
    job_dir(out, job).join(DONE).is_file()
}

/// Run `job` of `sweep` into `out` (nothing when it is finished): its training with `threads` threads
/// (the config's `threads`, and a rayon pool of its own for the tensor kernels, so that jobs run side by
/// side give what each gives alone), then its evaluation, then its `done.json`.
pub fn run_job(sweep: &Sweep, job: &Job, out: &Path, threads: usize) -> Result<()> {
    if job_done(out, job) {
        return Ok(());
    }
    let threads = threads.max(1);
    let dir = job_dir(out, job);
    crate::io::create_dir(&dir)?;
    let cfg = sweep.train_config(job, threads)?;
    let text = format!(
        "# written by `swarmlens sweep --config {}`: job {}\n{}",
        sweep.path.display(),
        job.id,
        toml::to_string(&cfg).map_err(|e| Error::Invalid(e.to_string()))?
    );
    let config = dir.join("train.toml");
    crate::io::write_atomic(&config, text.as_bytes())?;
    let world = sweep.world_file(job)?.to_path_buf();
    let run = dir.join("run");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Invalid(format!("thread pool: {e}")))?;
    let (status, train_seconds, eval_seconds, summary) = pool.install(|| -> Result<_> {
        let start = std::time::Instant::now();
        let status = train(&config, &run)?;
        let train_seconds = start.elapsed().as_secs_f64();
        let start = std::time::Instant::now();
        let e = &sweep.file.eval;
        let options = EvalOptions {
            set: job.world_set(),
            model: Some(run.join("model")),
            episodes: e.episodes,
            seed: e.seed,
            steps: e.steps,
            ..EvalOptions::new(&world)
        };
        let rollouts = crate::eval::run_episodes(&options)?;
        let summary = crate::eval::summary::summary(&options, &rollouts);
        Ok((
            status,
            train_seconds,
            start.elapsed().as_secs_f64(),
            summary,
        ))
    })?;
    crate::io::write_json(dir.join(EVAL), &summary)?;
    crate::io::write_json(
        dir.join(DONE),
        &serde_json::json!({
            "job": job,
            "training": status,
            "threads": threads,
            "train_seconds": train_seconds,
            "eval_seconds": eval_seconds,
        }),
    )
}

/// Train the run of `config` in `run`: resumed from its checkpoint when it has one made from the same
/// config, else from the start (the files of an earlier attempt removed). Returns how: `trained`,
/// `resumed` or `finished before` (the checkpoint was the run's last, its model written).
fn train(config: &Path, run: &Path) -> Result<&'static str> {
    if run.join("checkpoint").join("counters.json").exists() {
        match crate::train::run_quiet(config, run, true) {
            Ok(RunOutcome::Finished { .. }) => return Ok("finished before"),
            Ok(RunOutcome::Trained(_)) => return Ok("resumed"),
            // the config changed since the attempt: start over
            Err(Error::Flag { flag, .. }) if flag == "--resume" => {}
            Err(e) => return Err(e),
        }
    }
    for f in crate::train::run_files(run) {
        let r = if f.is_dir() {
            std::fs::remove_dir_all(&f)
        } else {
            std::fs::remove_file(&f)
        };
        r.map_err(|e| Error::io(&f, e))?;
    }
    crate::train::run_quiet(config, run, false)?;
    Ok("trained")
}

/// Run every unfinished job of `sweep` into `out` on `workers` worker threads, each job with
/// `threads_per_job` threads ([`run_job`]), then write the table ([`super::gather()`]); returns the CSV's
/// path. A failed job stops the workers from taking new ones, and the first failure (in job order) is
/// returned, naming its job; the jobs finished meanwhile stay finished.
pub fn run_local(
    sweep: &Sweep,
    out: &Path,
    workers: usize,
    threads_per_job: usize,
) -> Result<PathBuf> {
    let jobs = sweep.jobs();
    let todo: Vec<&Job> = jobs.iter().filter(|j| !job_done(out, j)).collect();
    let bar = crate::io::progress(todo.len() as u64, "jobs");
    let done = pool(todo.len(), workers, |k| {
        let job = todo[k];
        bar.set_message(job.id.clone());
        run_job(sweep, job, out, threads_per_job)
            .map_err(|e| Error::Invalid(format!("job {}: {}", job.id, e.one_line())))?;
        bar.inc(1);
        Ok(())
    });
    bar.finish_and_clear();
    done?;
    super::gather(sweep, out)
}

/// Run `run(k)` for every `k` in `0..n` on `workers` threads (at most `n`), each thread taking the next
/// `k` as soon as its last one ends; after a failure no thread takes another. Returns every result in
/// the order of `k`, or the failure of the smallest `k` that failed. The pool of [`run_local`] and of
/// the ablations' training runs ([`crate::study::ablation::train_all`]).
pub(crate) fn pool<R: Send>(
    n: usize,
    workers: usize,
    run: impl Fn(usize) -> Result<R> + Sync,
) -> Result<Vec<R>> {
    let workers = workers.clamp(1, n.max(1));
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let mut results: Vec<(usize, Result<R>)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                s.spawn(|| {
                    let mut done = Vec::new();
                    while !failed.load(Ordering::SeqCst) {
                        let k = next.fetch_add(1, Ordering::SeqCst);
                        if k >= n {
                            break;
                        }
                        let r = run(k);
                        if r.is_err() {
                            failed.store(true, Ordering::SeqCst);
                        }
                        done.push((k, r));
                    }
                    done
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| {
                h.join().unwrap_or_else(|_| {
                    vec![(
                        usize::MAX,
                        Err(Error::Invalid("a worker thread panicked".into())),
                    )]
                })
            })
            .collect()
    });
    results.sort_by_key(|r| r.0);
    results.into_iter().map(|r| r.1).collect()
}
