//! `--what sim`: the bare simulation. The shipped world files run unchanged with random actions (bodies
//! never sleep), no observations, one environment on one thread and a batch of environments on every core.
//!
//! The world loop and the record here serve [`super::env`] too, which measures the same with the task's
//! observations and rewards, and [`super::rapier`], the bare Rapier world. Right before and right after
//! each `sim` and `env` measurement the bare Rapier world of the same world is measured at the same thread
//! count, environments and steps, and the record carries its rate over both runs and the ratio to it.

use super::{par_max, record, shipped_worlds, BenchOptions, Measurement};
use crate::error::Result;
use crate::sim::{random_actions, Sim};
use crate::world::World;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::time::Instant;

/// One record of `sim` or `env`: a world at a thread count.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ThroughputRecord {
    /// `sim` or `env`.
    pub what: &'static str,
    /// The world file as given.
    pub world: String,
    /// The world file's SHA-256.
    pub world_hash: String,
    /// The `--set` overrides applied to it.
    pub set: Vec<String>,
    /// Robots per environment.
    pub agents: usize,
    /// Threads.
    pub threads: usize,
    /// Environments, spread over the threads.
    pub envs: usize,
    /// Steps per environment.
    pub steps: u64,
    /// Agent-steps per second, all environments together.
    pub agent_steps_per_s: f64,
    /// The worst overlap of two bodies (or a body and a wall) seen, relative to the smaller radius.
    pub worst_overlap: f64,
    /// Agent-steps per second of the bare Rapier world of the same world, environments, threads and
    /// steps, measured right before and right after (their agent-steps over their total time;
    /// [`super::rapier`]).
    pub rapier_agent_steps_per_s: f64,
    /// `agent_steps_per_s / rapier_agent_steps_per_s`: the share of the engine's speed swarmlens keeps
    /// (1.0: no overhead; 0.5: swarmlens's own work takes as long as the engine's).
    pub ratio_to_rapier: f64,
}

/// One record of `rapier`: the bare Rapier world of a world at a thread count.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RapierRecord {
    /// `rapier`.
    pub what: &'static str,
    /// The world file as given.
    pub world: String,
    /// The world file's SHA-256.
    pub world_hash: String,
    /// The `--set` overrides applied to it.
    pub set: Vec<String>,
    /// Robots per environment.
    pub agents: usize,
    /// Threads.
    pub threads: usize,
    /// Environments, spread over the threads.
    pub envs: usize,
    /// Steps per environment.
    pub steps: u64,
    /// Agent-steps per second, all environments together.
    pub agent_steps_per_s: f64,
    /// Wall-clock milliseconds per step of all the environments together.
    pub ms_per_step: f64,
}

/// Measure `opts.what` (`sim`, `env` or `rapier`) on every world of `opts` (default: the shipped ones): one
/// environment on one thread, then `threads * envs_per_thread` environments on `threads` threads.
pub fn run(opts: &BenchOptions, emit: &mut dyn FnMut(serde_json::Value)) -> Result<()> {
    let worlds = if opts.worlds.is_empty() {
        shipped_worlds()?
    } else {
        opts.worlds.clone()
    };
    let what = opts.what.name();
    for w in &worlds {
        let world = World::load_with(w, &opts.set)?;
        for (t, envs) in [
            (1, 1),
            (opts.threads, opts.threads * opts.envs_per_thread.max(1)),
        ] {
            let measure_bare = || super::rapier::bench_rapier(&world, opts.steps, t, envs);
            let before = measure_bare()?;
            let world_name = w.display().to_string();
            let agents = world.agent_count();
            let (rate, worst) = match opts.what {
                Measurement::Rapier => {
                    emit(record(&RapierRecord {
                        what,
                        world: world_name,
                        world_hash: world.hash.clone(),
                        set: opts.set.clone(),
                        agents,
                        threads: t,
                        envs,
                        steps: opts.steps,
                        agent_steps_per_s: before,
                        ms_per_step: 1e3 * (envs * agents) as f64 / before,
                    })?);
                    continue;
                }
                Measurement::Sim => bench_sim(&world, opts.steps, t, envs)?,
                _ => super::env::bench_env(&world, opts.steps, t, envs)?,
            };
            // the same agent-steps before and after: their rate over the total time of both
            let bare = 2.0 / (1.0 / before + 1.0 / measure_bare()?);
            emit(record(&ThroughputRecord {
                what,
                world: world_name,
                world_hash: world.hash.clone(),
                set: opts.set.clone(),
                agents,
                threads: t,
                envs,
                steps: opts.steps,
                agent_steps_per_s: rate,
                worst_overlap: worst,
                rapier_agent_steps_per_s: bare,
                ratio_to_rapier: rate / bare,
            })?);
        }
    }
    Ok(())
}

/// Agent-steps per second and the worst overlap: the bare simulation (random actions, no observations),
/// `envs` environments on `threads` threads.
pub fn bench_sim(world: &World, steps: u64, threads: usize, envs: usize) -> Result<(f64, f64)> {
    let mut sims = (0..envs)
        .map(|e| Sim::new(world, world.spec.seed + e as u64))
        .collect::<Result<Vec<_>>>()?;
    let start = Instant::now();
    let worst = par_max(&mut sims, threads, |e, sim| {
        let mut rng = ChaCha8Rng::seed_from_u64(e as u64);
        let mut act = vec![[0.0; 2]; sim.len()];
        let mut worst: f64 = 0.0;
        for _ in 0..steps {
            random_actions(&mut rng, &mut act);
            worst = worst.max(sim.step(&act)?.worst_overlap);
        }
        Ok(worst)
    })?;
    let agent_steps = (envs * world.agent_count()) as f64 * steps as f64;
    Ok((agent_steps / start.elapsed().as_secs_f64(), worst))
}
