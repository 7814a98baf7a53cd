//! The [`Trainer`]'s updates after each episode: per learning team, batches sampled from its replay buffer
//! and the update its extensions ask for (MADDPG, a critic warm-up, behaviour cloning, DAgger).

use super::Trainer;
use crate::error::{Error, Result};
use crate::train::extension::ImitateActor;
use crate::train::replay::Batch;

impl Trainer {
    /// `n` updates of every learning team whose buffer holds enough transitions; the mean critic loss per
    /// team (NaN where none) and whether any team updated.
    pub fn learn(&mut self, n: usize) -> Result<(Vec<f64>, bool)> {
        let mut critic_loss = vec![f64::NAN; self.learners.len()];
        let mut b = Batch::default();
        let mut did_update = false;
        let actor_delay = self.cfg.learn.actor_delay();
        for (t, cl) in critic_loss.iter_mut().enumerate() {
            if self.learners[t].is_none()
                || self.buffers[t].len() < self.cfg.warmup.max(self.cfg.batch_size)
            {
                continue;
            }
            // the imitating team's actor clones the rule, unless it maximises Q on the rule's data
            let imitate = self
                .imitator
                .as_ref()
                .is_some_and(|im| im.team == t && im.actor == ImitateActor::Clone);
            // a DAgger student's stored actions are labels, not the actions taken: no TD for its critic
            let dagger = self
                .imitator
                .as_ref()
                .is_some_and(|im| im.team == t && im.student > 0.0);
            let mut sum = 0.0;
            for k in 0..n {
                self.buffers[t].sample(self.cfg.batch_size, &mut self.rng, &mut b);
                let l = self.learners[t]
                    .as_mut()
                    .ok_or_else(|| Error::Invalid("no learner".into()))?;
                let warming = self.counters.updates + (k as u64) < actor_delay;
                sum += if dagger {
                    l.update_imitation_actor(&b)?
                } else if warming {
                    l.update_critic(&b)?
                } else if imitate {
                    l.update_imitation(&b)?
                } else {
                    l.update(&b)?
                }
                .critic_loss;
            }
            *cl = sum / n.max(1) as f64;
            did_update = true;
        }
        Ok((critic_loss, did_update))
    }
}
