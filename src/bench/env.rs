//! `--what env`: the task environment with every team's observations and rewards under random actions,
//! episodes reset when done; the worlds, thread counts and records are those of [`super::sim`].

use super::par_max;
use crate::control::Random;
use crate::error::Result;
use crate::task::Env;
use crate::world::World;
use std::time::Instant;

/// Agent-steps per second and the worst overlap: the task environment with every team's observations and
/// rewards (random actions), episodes reset when done; `envs` environments on `threads` threads.
pub fn bench_env(world: &World, steps: u64, threads: usize, envs: usize) -> Result<(f64, f64)> {
    let mut all = (0..envs)
        .map(|e| Env::new(world, world.spec.seed + e as u64))
        .collect::<Result<Vec<_>>>()?;
    let start = Instant::now();
    let worst = par_max(&mut all, threads, |e, env| {
        let mut ctl = Random::new(e as u64, 0);
        let teams = env.team_names().len();
        let mut obs = Vec::new();
        let mut acts: Vec<Vec<f32>> = (0..teams)
            .map(|t| vec![0.0; 2 * env.members(t).len()])
            .collect();
        let mut worst: f64 = 0.0;
        for _ in 0..steps {
            for (t, a) in acts.iter_mut().enumerate() {
                env.observe(t, &mut obs);
                ctl.fill(a);
            }
            let refs: Vec<&[f32]> = acts.iter().map(|v| v.as_slice()).collect();
            let info = env.step(&refs)?;
            worst = worst.max(info.contacts.worst_overlap);
            if info.done {
                env.reset(e as u64 + env.sim().step_count())?;
            }
        }
        Ok(worst)
    })?;
    let agent_steps = (envs * world.agent_count()) as f64 * steps as f64;
    Ok((agent_steps / start.elapsed().as_secs_f64(), worst))
}
