//! The [`Trainer`]'s rollouts: one episode in every environment, the team's exploring actions (Gaussian
//! noise plus random actions with a decaying probability), an imitating team's rule-based actions and its
//! DAgger mix, and the transitions stored (one-step or n-step, chosen or applied actions). Under a
//! `[[randomise]]` list every environment gets a world drawn from its episode's seed before its reset
//! (domain randomisation).

use super::{EpisodeLog, Trainer};
use crate::dynamics::perturb::{self, PerturbRange, Values};
use crate::error::{Error, Result};
use crate::train::replay::NStep;
use crate::world::World;
use rand::Rng;

/// `world` with `ranges` drawn from `seed`, and the values drawn; `None` without ranges.
fn randomised(
    world: &World,
    ranges: &[PerturbRange],
    seed: u64,
) -> Result<Option<(World, Values)>> {
    if ranges.is_empty() {
        return Ok(None);
    }
    let values = perturb::draw_seeded(ranges, seed);
    Ok(Some((perturb::apply(world, &values)?, values)))
}

/// An exploring action: `x` plus Gaussian noise of standard deviation `noise`, clipped to the force box.
fn jitter(rng: &mut impl Rng, x: f32, noise: f64) -> f32 {
    let g: f64 = rng.sample(rand_distr::StandardNormal);
    (x as f64 + noise * g).clamp(-1.0, 1.0) as f32
}

impl Trainer {
    /// The exploration probability at episode `k`.
    pub fn epsilon(&self, k: u64) -> f64 {
        let e = &self.cfg.explore;
        let f = if e.decay_episodes == 0 {
            1.0
        } else {
            (k as f64 / e.decay_episodes as f64).min(1.0)
        };
        e.random_start + (e.random_end - e.random_start) * f
    }

    /// The seed of every environment's reset at episode `k`.
    pub fn episode_seeds(&self, k: u64) -> Vec<u64> {
        let n_envs = self.cfg.n_envs as u64;
        (0..n_envs)
            .map(|e| {
                self.cfg
                    .seed
                    .wrapping_mul(1_000_003)
                    .wrapping_add(k * n_envs + e)
            })
            .collect()
    }

    /// The world environment `e` runs episode `k` in under the config's `[[randomise]]` list: the
    /// training world with values drawn from the episode's seed ([`perturb::draw_seeded`]), with the
    /// values; `None` without the list (the training world as it is).
    pub fn episode_world(&self, k: u64, e: usize) -> Result<Option<(World, Values)>> {
        let seed = self.episode_seeds(k).get(e).copied().ok_or_else(|| {
            Error::Invalid(format!(
                "environment {e} of a run with {} environments",
                self.cfg.n_envs
            ))
        })?;
        randomised(&self.world, &self.cfg.randomise, seed)
    }

    /// Run one episode: rollouts in every environment, then the updates. Returns its log row.
    pub fn episode(&mut self) -> Result<EpisodeLog> {
        let k = self.counters.episode;
        let eps = self.epsilon(k);
        let n_envs = self.cfg.n_envs;
        let seeds = self.episode_seeds(k);
        for (env, &s) in self.batch.envs.iter_mut().zip(&seeds) {
            if let Some((w, _)) = randomised(&self.world, &self.cfg.randomise, s)? {
                env.set_world(w)?;
            }
            env.reset(s)?;
        }
        if let Some(im) = &mut self.imitator {
            im.start_episode(&seeds)?;
        }
        let teams = self.world.teams.len();
        let steps = self.batch.envs[0].task().episode_steps();
        let d = self.batch.envs[0].obs_len();
        let mut obs: Vec<Vec<f32>> = (0..teams).map(|t| self.observe_team(t)).collect();
        let mut returns = vec![0.0f64; teams];
        let n_step = self.cfg.learn.n_step();
        let store_applied = self.cfg.learn.store_applied();
        let mut windows = vec![NStep::new(n_step, self.cfg.learn.gamma); teams];
        for _ in 0..steps {
            let mut acts = Vec::with_capacity(teams);
            // the rule's actions where a DAgger student acted instead (`imitate` entry, `student`)
            let mut labels: Vec<Option<Vec<f32>>> = vec![None; teams];
            for (t, o) in obs.iter().enumerate() {
                let rows = o.len() / d.max(1);
                acts.push(match self.imitated(t)? {
                    Some(rule) => match self.student_mix(t, o, rows, &rule)? {
                        Some(taken) => {
                            labels[t] = Some(rule);
                            taken
                        }
                        None => rule,
                    },
                    None => self.act(t, o, rows, eps)?,
                });
            }
            let per_env: Vec<Vec<Vec<f32>>> = (0..n_envs)
                .map(|e| {
                    (0..teams)
                        .map(|t| {
                            let m = 2 * self.batch.envs[e].members(t).len();
                            acts[t][e * m..(e + 1) * m].to_vec()
                        })
                        .collect()
                })
                .collect();
            let infos = self.batch.step(&per_env)?;
            if store_applied {
                for (t, a) in acts.iter_mut().enumerate() {
                    a.clear();
                    for env in &self.batch.envs {
                        env.applied_actions(t, a);
                    }
                }
            }
            for t in 0..teams {
                let next = self.observe_team(t);
                let rew: Vec<f32> = infos
                    .iter()
                    .flat_map(|i| i.rewards[t].iter().copied())
                    .collect();
                returns[t] += rew.iter().map(|&r| r as f64).sum::<f64>() / rew.len().max(1) as f64;
                if self.learners[t].is_some() {
                    let stored = labels[t].as_ref().unwrap_or(&acts[t]);
                    if n_step > 1 {
                        windows[t].push(&obs[t], stored, &rew, &next, &mut self.buffers[t]);
                    } else {
                        self.buffers[t].push(&obs[t], stored, &rew, &next);
                    }
                }
                obs[t] = next;
            }
            self.counters.env_steps += 1;
        }
        for (t, w) in windows.iter_mut().enumerate() {
            if self.learners[t].is_some() {
                w.flush(&obs[t], &mut self.buffers[t]);
            }
        }
        let mut metrics = vec![0.0; self.batch.envs[0].task().metric_names().len()];
        for env in self.batch.envs.iter_mut() {
            for (m, v) in metrics.iter_mut().zip(env.metrics()) {
                *m += v / n_envs as f64;
            }
        }
        let (critic_loss, did_update) = self.learn(self.cfg.updates_per_episode)?;
        if did_update {
            self.counters.updates += self.cfg.updates_per_episode as u64;
        }
        self.counters.episode += 1;
        self.counters.rng_word_pos = self.rng.get_word_pos();
        Ok(EpisodeLog {
            episode: k,
            epsilon: eps,
            returns,
            metrics,
            critic_loss,
        })
    }

    /// Observations of team `t` stacked over environments, masked slots zeroed.
    fn observe_team(&mut self, t: usize) -> Vec<f32> {
        let d = self.batch.envs[0].obs_len();
        let mut all: Vec<f32> = self.batch.observe(t).concat();
        if !self.masks[t].is_empty() {
            for row in all.chunks_mut(d.max(1)) {
                for &i in &self.masks[t] {
                    row[i] = 0.0;
                }
            }
        }
        all
    }

    /// The imitated controller's actions for team `t` in every environment, plus the exploration's
    /// Gaussian noise; `None` unless `t` imitates.
    fn imitated(&mut self, t: usize) -> Result<Option<Vec<f32>>> {
        let Some(im) = &mut self.imitator else {
            return Ok(None);
        };
        if im.team != t {
            return Ok(None);
        }
        let mut all = Vec::new();
        for (env, c) in self.batch.envs.iter_mut().zip(im.controllers.iter_mut()) {
            let mut a = vec![0.0f32; 2 * env.members(t).len()];
            c.act(env, t, &mut a)?;
            all.extend(a);
        }
        let noise = self.cfg.explore.noise;
        for x in all.iter_mut() {
            *x = jitter(&mut self.rng, *x, noise);
        }
        Ok(Some(all))
    }

    /// DAgger's mix (an `imitate` entry's `student`): the actions taken by team `t`, each robot's row its
    /// own actor's (plus the exploration's Gaussian noise) with chance `student`, else the rule's (`rule`,
    /// noise included). `None` when the team does not imitate or the chance is 0, which draws no random
    /// numbers.
    fn student_mix(
        &mut self,
        t: usize,
        obs: &[f32],
        rows: usize,
        rule: &[f32],
    ) -> Result<Option<Vec<f32>>> {
        let student = match &self.imitator {
            Some(im) if im.team == t && im.student > 0.0 => im.student,
            _ => return Ok(None),
        };
        let l = self.learners[t]
            .as_ref()
            .ok_or_else(|| Error::Invalid("an imitating team without a learner".into()))?;
        let own = l.actor.forward_rows(obs, rows)?;
        let noise = self.cfg.explore.noise;
        let mut taken = rule.to_vec();
        for (row, pi) in taken.chunks_mut(2).zip(own.chunks(2)) {
            if self.rng.random::<f64>() < student {
                for (x, &p) in row.iter_mut().zip(pi) {
                    *x = jitter(&mut self.rng, p, noise);
                }
            }
        }
        Ok(Some(taken))
    }

    /// Exploring actions of team `t` for `rows` observations.
    fn act(&mut self, t: usize, obs: &[f32], rows: usize, eps: f64) -> Result<Vec<f32>> {
        let Some(l) = &self.learners[t] else {
            return match &self.frozen[t] {
                Some(p) => p.act(obs, rows),
                None => Ok(vec![0.0; 2 * rows]),
            };
        };
        let mut a = l.actor.forward_rows(obs, rows)?;
        let noise = self.cfg.explore.noise;
        for row in a.chunks_mut(2) {
            if self.rng.random::<f64>() < eps {
                for x in row.iter_mut() {
                    *x = self.rng.random_range(-1.0..=1.0);
                }
            } else {
                for x in row.iter_mut() {
                    *x = jitter(&mut self.rng, *x, noise);
                }
            }
        }
        Ok(a)
    }
}
