//! Controllers: whatever decides each agent's action, drop-in wherever a policy acts.
//!
//! This module holds the task-independent ones (`zero`, `random`); the tasks, the trained policies and the
//! rule-based baselines add theirs behind the same trait.

use crate::error::{Error, Result};
use crate::sim::{random_actions, Sim};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Decides one action (`[a0, a1]` in [-1, 1]) per agent from the simulation's state.
pub trait Controller: Send {
    /// Fill `out` (one entry per agent) for the agents this controller drives (`mask[i]` true).
    fn act(&mut self, sim: &Sim, mask: &[bool], out: &mut [[f64; 2]]) -> Result<()>;
}

/// Every action zero: holonomic robots push nothing; unicycles keep their heading at half thrust.
#[derive(Debug, Default, Clone)]
pub struct Zero;

impl Controller for Zero {
    fn act(&mut self, _sim: &Sim, mask: &[bool], out: &mut [[f64; 2]]) -> Result<()> {
        for (a, &m) in out.iter_mut().zip(mask) {
            if m {
                *a = [0.0, 0.0];
            }
        }
        Ok(())
    }
}

/// Uniform random actions in [-1, 1], from its own seeded stream.
#[derive(Debug, Clone)]
pub struct Random {
    rng: ChaCha8Rng,
    buf: Vec<[f64; 2]>,
}

impl Random {
    /// A random controller whose stream is fixed by `seed` (independent of the spawn stream).
    pub fn new(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(1);
        Random {
            rng,
            buf: Vec::new(),
        }
    }
}

impl Controller for Random {
    fn act(&mut self, _sim: &Sim, mask: &[bool], out: &mut [[f64; 2]]) -> Result<()> {
        self.buf.resize(out.len(), [0.0; 2]);
        random_actions(&mut self.rng, &mut self.buf);
        for ((a, &m), r) in out.iter_mut().zip(mask).zip(&self.buf) {
            if m {
                *a = *r;
            }
        }
        Ok(())
    }
}

/// The controllers this module knows, by name.
pub fn by_name(name: &str, seed: u64) -> Result<Box<dyn Controller>> {
    match name {
        "zero" => Ok(Box::new(Zero)),
        "random" => Ok(Box::new(Random::new(seed))),
        other => Err(Error::input(
            "--controller",
            "command line",
            "controller",
            format!("unknown controller {other:?} (known: zero, random)"),
        )),
    }
}
