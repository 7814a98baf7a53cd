//! Adam with its state in the open, so that a checkpoint can hold it (candle's `AdamW` keeps its moments
//! private). The update is PyTorch's `torch.optim.Adam` (L2 weight decay added to the gradient, bias
//! corrections as in PyTorch), and global-norm gradient clipping is PyTorch's `clip_grad_norm_`.

use crate::error::Result;
use candle_core::{Tensor, Var};

/// Adam's hyper-parameters and state for one set of parameters.
#[derive(Debug, Clone)]
pub struct Adam {
    /// Learning rate.
    pub lr: f64,
    /// First-moment decay.
    pub beta1: f64,
    /// Second-moment decay.
    pub beta2: f64,
    /// Denominator epsilon.
    pub eps: f64,
    /// L2 weight decay (PyTorch `Adam`'s `weight_decay`, added to the gradient).
    pub weight_decay: f64,
    /// Steps taken.
    pub t: u64,
    /// First moments, one per parameter.
    pub m: Vec<Tensor>,
    /// Second moments, one per parameter.
    pub v: Vec<Tensor>,
}

impl Adam {
    /// Adam for `vars` with PyTorch's defaults (betas 0.9, 0.999; eps 1e-8).
    pub fn new(vars: &[&Var], lr: f64, weight_decay: f64) -> Result<Self> {
        let zeros = |v: &&Var| -> Result<Tensor> { Ok(v.as_tensor().zeros_like()?) };
        Ok(Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay,
            t: 0,
            m: vars.iter().map(zeros).collect::<Result<_>>()?,
            v: vars.iter().map(zeros).collect::<Result<_>>()?,
        })
    }

    /// One update of `vars` with `grads` (same order).
    pub fn step(&mut self, vars: &[&Var], grads: &[Tensor]) -> Result<()> {
        self.t += 1;
        let bc1 = 1.0 - self.beta1.powi(self.t as i32);
        let bc2 = 1.0 - self.beta2.powi(self.t as i32);
        for (k, (var, g)) in vars.iter().zip(grads).enumerate() {
            let p = var.as_tensor();
            let g = if self.weight_decay != 0.0 {
                (g + (p * self.weight_decay)?)?
            } else {
                g.clone()
            };
            let m = ((&self.m[k] * self.beta1)? + (&g * (1.0 - self.beta1))?)?;
            let v = ((&self.v[k] * self.beta2)? + (g.sqr()? * (1.0 - self.beta2))?)?;
            let denom = ((v.sqrt()? / bc2.sqrt())? + self.eps)?;
            let upd = ((&m / &denom)? * (self.lr / bc1))?;
            var.set(&(p - upd)?)?;
            self.m[k] = m;
            self.v[k] = v;
        }
        Ok(())
    }
}

/// Scale `grads` in place so that their global L2 norm is at most `max_norm` (PyTorch's
/// `clip_grad_norm_`: factor `max_norm / (norm + 1e-6)` when below 1). Returns the norm before clipping.
pub fn clip_grad_norm(grads: &mut [Tensor], max_norm: f64) -> Result<f64> {
    let mut total = 0.0f64;
    for g in grads.iter() {
        total += g.sqr()?.sum_all()?.to_scalar::<f32>()? as f64;
    }
    let norm = total.sqrt();
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for g in grads.iter_mut() {
            *g = (&*g * coef)?;
        }
    }
    Ok(norm)
}
