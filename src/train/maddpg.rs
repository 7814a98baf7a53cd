//! MADDPG as the reference code uses it: one actor and one critic shared by all agents of a team, the critic
//! local, `Q(o_i, a_i)`, so that it can be evaluated for a single probe later; target networks with soft
//! updates; Adam; global-norm gradient clipping. Every agent of the team is one row of one batched forward
//! pass.

use super::adam::{clip_grad_norm, Adam};
use super::config::LearnConfig;
use super::replay::Batch;
use crate::error::Result;
use crate::policy::{Mlp, MlpSpec};
use candle_core::{Device, Tensor, Var};

/// One team's networks and optimisers.
pub struct Learner {
    /// The actor.
    pub actor: Mlp,
    /// The local critic `Q(o, a)`.
    pub critic: Mlp,
    /// Target actor.
    pub actor_target: Mlp,
    /// Target critic.
    pub critic_target: Mlp,
    /// Adam of the actor.
    pub opt_actor: Adam,
    /// Adam of the critic.
    pub opt_critic: Adam,
    /// Hyper-parameters.
    pub cfg: LearnConfig,
}

/// What one update changes besides the critic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Step {
    /// The actor maximises the critic.
    Maximise,
    /// The actor fits the batch's actions.
    Imitate,
    /// The actor stays.
    CriticOnly,
    /// The actor fits the batch's actions; the critic stays.
    ImitateActor,
}

/// Losses of one update.
#[derive(Debug, Clone, Copy, Default)]
pub struct UpdateStats {
    /// Critic TD loss.
    pub critic_loss: f64,
    /// Actor loss (-Q plus regularisation; the squared action error when imitating).
    pub actor_loss: f64,
}

impl Learner {
    /// Fresh networks (targets equal to them).
    pub fn new(
        actor_spec: MlpSpec,
        critic_spec: MlpSpec,
        cfg: LearnConfig,
        rng: &mut impl rand::Rng,
    ) -> Result<Self> {
        let actor = Mlp::new(actor_spec, rng)?;
        let critic = Mlp::new(critic_spec, rng)?;
        let actor_target = actor.deep_clone()?;
        let critic_target = critic.deep_clone()?;
        let opt_actor = Adam::new(&actor.vars(), cfg.lr_actor, cfg.weight_decay)?;
        let opt_critic = Adam::new(&critic.vars(), cfg.lr_critic, cfg.weight_decay)?;
        Ok(Learner {
            actor,
            critic,
            actor_target,
            critic_target,
            opt_actor,
            opt_critic,
            cfg,
        })
    }

    /// One critic and one actor update on `b`, then the soft target updates.
    pub fn update(&mut self, b: &Batch) -> Result<UpdateStats> {
        self.update_t(b, Step::Maximise)
    }

    /// The same update with the actor fitted to the batch's actions instead of maximising Q: behaviour
    /// cloning of whoever acted (`imitate` in a training config), its loss the mean squared difference
    /// `mean (pi(o) - a)^2`. The critic learns by TD as in [`Learner::update`], so that it evaluates the
    /// cloned policy (its targets take the target actor's actions).
    pub fn update_imitation(&mut self, b: &Batch) -> Result<UpdateStats> {
        self.update_t(b, Step::Imitate)
    }

    /// The actor's step of [`Learner::update_imitation`] alone, the critic left as it is (DAgger, whose
    /// stored actions are labels rather than the actions taken); both target networks still follow their
    /// networks. The critic loss is NaN.
    pub fn update_imitation_actor(&mut self, b: &Batch) -> Result<UpdateStats> {
        self.update_t(b, Step::ImitateActor)
    }

    /// The critic's TD step of [`Learner::update`] alone, the actor left as it is (a critic warm-up,
    /// `actor_delay`); both target networks still follow their networks. The actor loss is NaN.
    pub fn update_critic(&mut self, b: &Batch) -> Result<UpdateStats> {
        self.update_t(b, Step::CriticOnly)
    }

    fn update_t(&mut self, b: &Batch, step: Step) -> Result<UpdateStats> {
        let imitate = matches!(step, Step::Imitate | Step::ImitateActor);
        let n = b.rew.len();
        let d = self.actor.spec.input;
        let a_dim = self.actor.spec.output;
        let dev = Device::Cpu;
        let o = Tensor::from_slice(&b.obs, (n, d), &dev)?;
        let a = Tensor::from_slice(&b.act, (n, a_dim), &dev)?;
        let critic_loss = if step == Step::ImitateActor {
            f64::NAN
        } else {
            let o2 = Tensor::from_slice(&b.next, (n, d), &dev)?;
            let r = Tensor::from_slice(&b.rew, (n, 1), &dev)?;
            // critic: y = r + gamma Q'(o', pi'(o')), or its n-step form
            let a2 = self.actor_target.forward_t(&o2)?;
            let q2 = self
                .critic_target
                .forward_t(&Tensor::cat(&[&o2, &a2], 1)?)?;
            let y = (r + self.discounted(q2, b)?)?.detach();
            let q = self.critic.forward_t(&Tensor::cat(&[&o, &a], 1)?)?;
            let critic_loss = (q - y)?.sqr()?.mean_all()?;
            let clip = self.cfg.grad_clip;
            descend(&critic_loss, &self.critic, &mut self.opt_critic, clip)?;
            critic_loss.to_scalar::<f32>()? as f64
        };
        if step == Step::CriticOnly {
            self.follow_targets()?;
            return Ok(UpdateStats {
                critic_loss,
                actor_loss: f64::NAN,
            });
        }
        // actor: maximise Q(o, pi(o)), or fit the batch's actions
        let pi = self.actor.forward_t(&o)?;
        let mut actor_loss = if imitate {
            (&pi - &a)?.sqr()?.mean_all()?
        } else {
            let qpi = self.critic.forward_t(&Tensor::cat(&[&o, &pi], 1)?)?;
            qpi.mean_all()?.neg()?
        };
        if self.cfg.action_reg > 0.0 && !imitate {
            actor_loss = (actor_loss + (pi.sqr()?.mean_all()? * self.cfg.action_reg)?)?;
        }
        let bc_weight = self.cfg.bc_weight();
        if bc_weight > 0.0 && !imitate {
            actor_loss = (actor_loss + ((&pi - &a)?.sqr()?.mean_all()? * bc_weight)?)?;
        }
        descend(
            &actor_loss,
            &self.actor,
            &mut self.opt_actor,
            self.cfg.grad_clip,
        )?;
        self.follow_targets()?;
        Ok(UpdateStats {
            critic_loss,
            actor_loss: actor_loss.to_scalar::<f32>()? as f64,
        })
    }

    /// The bootstrapped term's discount: `gamma` for a one-step batch (no `disc`), else each row's own
    /// `gamma^m` (an n-step batch).
    fn discounted(&self, q2: Tensor, b: &Batch) -> candle_core::Result<Tensor> {
        if b.disc.is_empty() {
            q2 * self.cfg.gamma
        } else {
            let disc = Tensor::from_slice(&b.disc, (b.disc.len(), 1), q2.device())?;
            q2 * disc
        }
    }

    /// The critic's mean squared TD error on `b` (no update), for diagnostics and tests.
    pub fn td_error(&self, b: &Batch) -> Result<f64> {
        let n = b.rew.len();
        let d = self.actor.spec.input;
        let dev = Device::Cpu;
        let o = Tensor::from_slice(&b.obs, (n, d), &dev)?;
        let o2 = Tensor::from_slice(&b.next, (n, d), &dev)?;
        let a = Tensor::from_slice(&b.act, (n, self.actor.spec.output), &dev)?;
        let r = Tensor::from_slice(&b.rew, (n, 1), &dev)?;
        let a2 = self.actor_target.forward_t(&o2)?;
        let q2 = self
            .critic_target
            .forward_t(&Tensor::cat(&[&o2, &a2], 1)?)?;
        let y = (r + self.discounted(q2, b)?)?;
        let q = self.critic.forward_t(&Tensor::cat(&[&o, &a], 1)?)?;
        Ok((q - y)?.sqr()?.mean_all()?.to_scalar::<f32>()? as f64)
    }
}

impl Learner {
    /// Both target networks one soft step toward their networks.
    fn follow_targets(&self) -> candle_core::Result<()> {
        soft_update(&self.actor_target, &self.actor, self.cfg.tau)?;
        soft_update(&self.critic_target, &self.critic, self.cfg.tau)
    }
}

/// One optimiser step of `net` down `loss`: its gradients, clipped to `clip` in global norm, then Adam.
fn descend(loss: &Tensor, net: &Mlp, opt: &mut Adam, clip: f64) -> Result<()> {
    let vars = net.vars();
    let grads = loss.backward()?;
    let mut g = grads_of(&grads, &vars)?;
    clip_grad_norm(&mut g, clip)?;
    opt.step(&vars, &g)
}

fn grads_of(
    store: &candle_core::backprop::GradStore,
    vars: &[&Var],
) -> candle_core::Result<Vec<Tensor>> {
    vars.iter()
        .map(|v| {
            store
                .get(v.as_tensor())
                .cloned()
                .map_or_else(|| v.as_tensor().zeros_like(), Ok)
        })
        .collect()
}

/// `target = tau * source + (1 - tau) * target`, parameter by parameter.
pub fn soft_update(target: &Mlp, source: &Mlp, tau: f64) -> candle_core::Result<()> {
    for (t, s) in target.vars().into_iter().zip(source.vars()) {
        let new = ((s.as_tensor() * tau)? + (t.as_tensor() * (1.0 - tau))?)?;
        t.set(&new)?;
    }
    Ok(())
}
