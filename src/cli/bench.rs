//! `swarmlens bench`: throughput figures, one JSON line per measurement.
//!
//! `--what sim`: the shipped world files run unchanged with the random controller (bodies never sleep), one
//! environment on one thread, and a batch of environments on every core.

use crate::control::{Controller, Random};
use crate::error::{Error, Result};
use crate::sim::Sim;
use crate::world::World;
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `swarmlens bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// World files (default: every shipped world in `worlds/`).
    #[arg(long)]
    pub world: Vec<PathBuf>,
    /// Steps per environment.
    #[arg(long, default_value_t = 2000)]
    pub steps: u64,
    /// What to measure: sim.
    #[arg(long, default_value = "sim")]
    pub what: String,
    /// Threads for the batched measurement (default: every core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Environments per thread in the batched measurement.
    #[arg(long, default_value_t = 4)]
    pub envs_per_thread: usize,
}

/// The shipped world files (`worlds/*.toml`), from the current directory or the source tree.
pub fn shipped_worlds() -> Result<Vec<PathBuf>> {
    let dir = if Path::new("worlds").is_dir() {
        PathBuf::from("worlds")
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("worlds")
    };
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| Error::io(&dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    Ok(v)
}

/// Run `swarmlens bench`.
pub fn run(a: &BenchArgs) -> Result<()> {
    let worlds = if a.world.is_empty() {
        shipped_worlds()?
    } else {
        a.world.clone()
    };
    let threads = a.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    match a.what.as_str() {
        "sim" => {
            for w in &worlds {
                let world = World::load(w)?;
                for (t, envs) in [(1, 1), (threads, threads * a.envs_per_thread.max(1))] {
                    let m = bench_sim(&world, a.steps, t, envs)?;
                    println!(
                        "{}",
                        serde_json::json!({
                            "what": "sim",
                            "world": w.display().to_string(),
                            "world_hash": world.hash,
                            "agents": world.agent_count(),
                            "threads": t,
                            "envs": envs,
                            "steps": a.steps,
                            "agent_steps_per_s": m.0,
                            "worst_overlap": m.1,
                        })
                    );
                }
            }
            Ok(())
        }
        other => Err(Error::input(
            "--what",
            "command line",
            "what",
            format!("unknown measurement {other:?} (known: sim)"),
        )),
    }
}

/// Agent-steps per second and the worst overlap for `envs` environments of `world` on `threads` threads.
pub fn bench_sim(world: &World, steps: u64, threads: usize, envs: usize) -> Result<(f64, f64)> {
    let mut sims = (0..envs)
        .map(|e| Sim::new(world, world.spec.seed + e as u64))
        .collect::<Result<Vec<_>>>()?;
    let chunk = envs.div_ceil(threads.max(1));
    let start = Instant::now();
    let worst = std::thread::scope(|s| {
        let handles: Vec<_> = sims
            .chunks_mut(chunk)
            .enumerate()
            .map(|(k, part)| {
                s.spawn(move || -> Result<f64> {
                    let mut worst: f64 = 0.0;
                    for (e, sim) in part.iter_mut().enumerate() {
                        let mut ctl = Random::new((k * chunk + e) as u64);
                        let mask = vec![true; sim.len()];
                        let mut act = vec![[0.0; 2]; sim.len()];
                        for _ in 0..steps {
                            ctl.act(sim, &mask, &mut act)?;
                            worst = worst.max(sim.step(&act)?.worst_overlap);
                        }
                    }
                    Ok(worst)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(Error::Invalid("bench thread panicked".into())))
            })
            .try_fold(0.0f64, |m, r| r.map(|w| m.max(w)))
    })?;
    let secs = start.elapsed().as_secs_f64();
    let agent_steps = (envs * world.agent_count()) as f64 * steps as f64;
    Ok((agent_steps / secs, worst))
}
