//! The task-independent controllers: every action zero, or uniform random actions.

use super::Controller;
use crate::error::Result;
use crate::task::Env;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Every action zero: holonomic robots push nothing; unicycles keep their heading at half thrust.
#[derive(Debug, Default, Clone)]
pub struct Zero;

impl Controller for Zero {
    fn act(&mut self, _env: &mut Env, _team: usize, out: &mut [f32]) -> Result<()> {
        out.fill(0.0);
        Ok(())
    }
}

/// Uniform random actions in [-1, 1], from its own seeded stream.
#[derive(Debug, Clone)]
pub struct Random {
    rng: ChaCha8Rng,
}

impl Random {
    /// A random controller whose stream is fixed by `seed` and `stream` (independent of the spawn stream).
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(16 + stream);
        Random { rng }
    }
    /// Fill `out` with uniform values in [-1, 1].
    pub fn fill(&mut self, out: &mut [f32]) {
        for a in out {
            *a = self.rng.random_range(-1.0..=1.0);
        }
    }
}

impl Controller for Random {
    fn act(&mut self, _env: &mut Env, _team: usize, out: &mut [f32]) -> Result<()> {
        self.fill(out);
        Ok(())
    }
}
