//! [`EnvBatch`]: independent environments stepped together on a thread pool.

use super::{Env, StepInfo};
use crate::error::{Error, Result};
use crate::world::World;

/// Independent environments stepped together on a thread pool, each deterministic on its own seed.
pub struct EnvBatch {
    /// The environments.
    pub envs: Vec<Env>,
    pool: rayon::ThreadPool,
}

impl EnvBatch {
    /// `count` environments of `world` with seeds `seed, seed + 1, …`, on `threads` threads.
    pub fn new(world: &World, count: usize, seed: u64, threads: usize) -> Result<EnvBatch> {
        let envs = (0..count)
            .map(|k| Env::new(world, seed + k as u64))
            .collect::<Result<Vec<_>>>()?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .build()
            .map_err(|e| Error::Invalid(format!("thread pool: {e}")))?;
        Ok(EnvBatch { envs, pool })
    }

    /// Step every environment: `actions[e][t]` are environment `e`'s team-`t` actions.
    pub fn step(&mut self, actions: &[Vec<Vec<f32>>]) -> Result<Vec<StepInfo>> {
        use rayon::prelude::*;
        if actions.len() != self.envs.len() {
            return Err(Error::Invalid(format!(
                "actions for {} environments, the batch has {}",
                actions.len(),
                self.envs.len()
            )));
        }
        let envs = &mut self.envs;
        self.pool.install(|| {
            envs.par_iter_mut()
                .zip(actions.par_iter())
                .map(|(env, a)| {
                    let refs: Vec<&[f32]> = a.iter().map(|v| v.as_slice()).collect();
                    env.step(&refs)
                })
                .collect()
        })
    }

    /// Observations of team `t` in every environment.
    pub fn observe(&mut self, t: usize) -> Vec<Vec<f32>> {
        use rayon::prelude::*;
        let envs = &mut self.envs;
        self.pool.install(|| {
            envs.par_iter_mut()
                .map(|env| {
                    let mut o = Vec::new();
                    env.observe(t, &mut o);
                    o
                })
                .collect()
        })
    }
}
