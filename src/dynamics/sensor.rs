//! Sensor models: what stands between the scene and the observation a controller gets, as a real
//! robot's sensing does (measurement noise, calibration offsets, neighbours that go unseen).
//!
//! The entries of `[[dynamics.sensor]]`, applied in list order to every agent's observation row when
//! the environment observes for its controllers (after the task's observation function and the world's
//! length-scale conversion, so in the world file's units; before an ablation's overrides and noise):
//! - `noise` (`std`): `o_j <- o_j + std N(0, 1)` on every slot `j`, drawn afresh at every observation;
//! - `bias` (`std`): `o_j <- o_j + b_ij`, one offset `b_ij ~ std N(0, 1)` per robot `i` and slot `j`,
//!   drawn at every episode reset from the episode's seed and constant through the episode (a
//!   miscalibrated sensor);
//! - `dropout` (`p`): each neighbour robot the observation lists (assembly `nb{k}`, pursuit `pred{k}`
//!   and `prey{k}`: [`crate::task::layout::ObsLayout`]'s robot neighbour blocks) is dropped with
//!   probability `p` at every observation. A dropped neighbour is made to look like an absent one: the
//!   observation lists neighbours nearest first and pads missing ones with zeros, so the neighbours
//!   after a dropped one move up a place and the list ends in zeros. What the layout cannot show is the
//!   robot beyond the listed ones that would have moved in: the row holds only the nearest `k`, so the
//!   last places stay zero. Slots that are not a neighbour's (own state, target, cells, the Voronoi
//!   centroid) are kept.
//!
//! Every entry takes `team = "..."` to act on that team's robots only (default: every robot). The
//! generators are seeded by the episode's seed (the world's seed unless a run gives another), so runs
//! repeat bit for bit; the ablations' observation noise ([`crate::task::ObsSettings`]) adds its
//! Gaussian through [`add_noise`] too. Probes (the explanations' ghosts) see the scene without these
//! models: they ask what the policy does in a scene, not what a sensor would report. With no entries
//! the observations are the task's, bit for bit.

use super::SensorSpec;
use crate::sim::AgentInfo;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::ops::Range;

/// What a sensor sees when it changes an observation row.
#[derive(Clone, Copy)]
pub struct SensorContext<'a> {
    /// The observed agent's team.
    pub team: usize,
    /// The team layout's robot neighbour lists: per list (assembly's neighbours; pursuit's predators,
    /// then prey), its blocks in place order (nearest first), each the slots of one neighbour.
    pub neighbours: &'a [Vec<Range<usize>>],
}

/// A model between the scene and a controller's observation (after rapier's `PhysicsHooks`: every
/// method a no-op by default).
pub trait Sensor: Send + Sync + std::fmt::Debug {
    /// The entry's `kind` in the world file.
    fn kind(&self) -> &'static str;

    /// Start an episode: `agents` as the simulation has them, `seed` the episode's seed, `index` the
    /// entry's place in the list (for a generator of its own). The default keeps nothing.
    fn reset(&mut self, agents: &[AgentInfo], seed: u64, index: usize) {
        let _ = (agents, seed, index);
    }

    /// Change agent `agent`'s observation `row`. The default changes nothing.
    fn apply(&mut self, ctx: &SensorContext, agent: usize, row: &mut [f32]) {
        let _ = (ctx, agent, row);
    }
}

/// Add `std N(0, 1)` from `rng` to every value of `row`.
pub fn add_noise(row: &mut [f32], std: f64, rng: &mut impl Rng) {
    for x in row.iter_mut() {
        let g: f64 = rng.sample(rand_distr::StandardNormal);
        *x += (std * g) as f32;
    }
}

/// The generator of entry `index` in an episode of `seed` (streams 2 and 3 are the environment's
/// observation noise and shapes, 16 on the actuators').
fn generator(seed: u64, index: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(64 + index as u64);
    rng
}

/// `kind = "noise"`.
#[derive(Debug, Clone)]
pub struct Noise {
    std: f64,
    team: Option<usize>,
    rng: ChaCha8Rng,
}

/// `kind = "bias"`.
#[derive(Debug, Clone)]
pub struct Bias {
    std: f64,
    team: Option<usize>,
    seed: u64,
    index: usize,
    /// Every agent's offsets, drawn at its first observation of the episode.
    offsets: Vec<Vec<f32>>,
}

/// `kind = "dropout"`.
#[derive(Debug, Clone)]
pub struct Dropout {
    p: f64,
    team: Option<usize>,
    rng: ChaCha8Rng,
    /// Scratch: the kept blocks' values of one list.
    kept: Vec<f32>,
}

/// The sensor of an entry already checked against the world (`team` its team's index).
pub(super) fn build(spec: &SensorSpec, team: Option<usize>) -> Box<dyn Sensor> {
    match spec {
        SensorSpec::Noise(n) => Box::new(Noise {
            std: n.std,
            team,
            rng: generator(0, 0),
        }),
        SensorSpec::Bias(b) => Box::new(Bias {
            std: b.std,
            team,
            seed: 0,
            index: 0,
            offsets: Vec::new(),
        }),
        SensorSpec::Dropout(d) => Box::new(Dropout {
            p: d.p,
            team,
            rng: generator(0, 0),
            kept: Vec::new(),
        }),
    }
}

impl Sensor for Noise {
    fn kind(&self) -> &'static str {
        "noise"
    }
    fn reset(&mut self, _agents: &[AgentInfo], seed: u64, index: usize) {
        self.rng = generator(seed, index);
    }
    fn apply(&mut self, ctx: &SensorContext, _agent: usize, row: &mut [f32]) {
        if self.team.is_none_or(|t| t == ctx.team) {
            add_noise(row, self.std, &mut self.rng);
        }
    }
}

impl Sensor for Bias {
    fn kind(&self) -> &'static str {
        "bias"
    }
    fn reset(&mut self, agents: &[AgentInfo], seed: u64, index: usize) {
        self.seed = seed;
        self.index = index;
        self.offsets = vec![Vec::new(); agents.len()];
    }
    fn apply(&mut self, ctx: &SensorContext, agent: usize, row: &mut [f32]) {
        if self.team.is_some_and(|t| t != ctx.team) {
            return;
        }
        if agent >= self.offsets.len() {
            self.offsets.resize(agent + 1, Vec::new());
        }
        let b = &mut self.offsets[agent];
        if b.len() != row.len() {
            // one generator per agent, so that an agent's offsets do not depend on who looked first
            let mut rng = generator(self.seed, self.index);
            rng.set_word_pos((agent as u128) << 32);
            b.clear();
            b.resize(row.len(), 0.0);
            add_noise(b, self.std, &mut rng);
        }
        for (x, o) in row.iter_mut().zip(b.iter()) {
            *x += o;
        }
    }
}

impl Sensor for Dropout {
    fn kind(&self) -> &'static str {
        "dropout"
    }
    fn reset(&mut self, _agents: &[AgentInfo], seed: u64, index: usize) {
        self.rng = generator(seed, index);
    }
    fn apply(&mut self, ctx: &SensorContext, _agent: usize, row: &mut [f32]) {
        if self.team.is_some_and(|t| t != ctx.team) {
            return;
        }
        for list in ctx.neighbours {
            self.kept.clear();
            for block in list {
                if self.rng.random::<f64>() >= self.p {
                    self.kept.extend_from_slice(&row[block.clone()]);
                }
            }
            // the kept neighbours in their order from the first place on, zeros after them
            let mut from = self.kept.iter().copied();
            for block in list {
                for x in &mut row[block.clone()] {
                    *x = from.next().unwrap_or(0.0);
                }
            }
        }
    }
}
