//! The replay buffer: a ring of per-agent transitions `(o, a, r, o')` of one team, and the window that
//! turns steps into n-step transitions `(o_t, a_t, r_t + … + gamma^(m-1) r_{t+m-1}, o_{t+m}, gamma^m)`.
//!
//! Episodes end by their time limit, not by a terminal state, so every transition bootstraps from `o'`.

use crate::error::{Error, Result};
use rand::Rng;
use std::io::{Read, Write};
use std::path::Path;

/// A ring buffer of transitions.
#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    obs_dim: usize,
    act_dim: usize,
    capacity: usize,
    len: usize,
    pos: usize,
    obs: Vec<f32>,
    next: Vec<f32>,
    act: Vec<f32>,
    rew: Vec<f32>,
    /// The bootstrap discount of each transition (`gamma^m`), for a buffer of n-step transitions; `None`
    /// for one-step transitions, whose discount is the learner's `gamma`.
    disc: Option<Vec<f32>>,
}

/// The first word of a buffer file holding per-transition discounts (older files start with `obs_dim`).
const DISCOUNTED: u64 = u64::from_le_bytes(*b"SLRPdisc");

/// A sampled batch, row-major.
#[derive(Debug, Clone, Default)]
pub struct Batch {
    /// Observations `[n, obs_dim]`.
    pub obs: Vec<f32>,
    /// Actions `[n, act_dim]`.
    pub act: Vec<f32>,
    /// Rewards `[n]`.
    pub rew: Vec<f32>,
    /// Next observations `[n, obs_dim]`.
    pub next: Vec<f32>,
    /// Bootstrap discounts `[n]` of n-step transitions; empty: one-step, the learner's `gamma` for all.
    pub disc: Vec<f32>,
}

impl Replay {
    /// An empty buffer of `capacity` transitions.
    pub fn new(obs_dim: usize, act_dim: usize, capacity: usize) -> Self {
        Replay {
            obs_dim,
            act_dim,
            capacity: capacity.max(1),
            len: 0,
            pos: 0,
            obs: Vec::new(),
            next: Vec::new(),
            act: Vec::new(),
            rew: Vec::new(),
            disc: None,
        }
    }
    /// An empty buffer of `capacity` n-step transitions, each with its own bootstrap discount
    /// ([`Self::push_discounted`], [`NStep`]).
    pub fn discounted(obs_dim: usize, act_dim: usize, capacity: usize) -> Self {
        Replay {
            disc: Some(Vec::new()),
            ..Self::new(obs_dim, act_dim, capacity)
        }
    }
    /// Whether it holds n-step transitions with their own discounts.
    pub fn is_discounted(&self) -> bool {
        self.disc.is_some()
    }
    /// Transitions held.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Whether it is full.
    pub fn is_full(&self) -> bool {
        self.len == self.capacity
    }

    /// Add `rows` one-step transitions (row-major slices).
    ///
    /// # Panics
    /// On a buffer made by [`Self::discounted`], which takes [`Self::push_discounted`].
    pub fn push(&mut self, obs: &[f32], act: &[f32], rew: &[f32], next: &[f32]) {
        assert!(
            self.disc.is_none(),
            "a discounted buffer takes push_discounted"
        );
        self.push_rows(obs, act, rew, next, None);
    }

    /// Add `rows` n-step transitions, all with the bootstrap discount `disc` (`gamma^m`).
    ///
    /// # Panics
    /// On a buffer made by [`Self::new`], which takes [`Self::push`].
    pub fn push_discounted(
        &mut self,
        obs: &[f32],
        act: &[f32],
        rew: &[f32],
        next: &[f32],
        disc: f32,
    ) {
        assert!(self.disc.is_some(), "a one-step buffer takes push");
        self.push_rows(obs, act, rew, next, Some(disc));
    }

    fn push_rows(
        &mut self,
        obs: &[f32],
        act: &[f32],
        rew: &[f32],
        next: &[f32],
        disc: Option<f32>,
    ) {
        let (d, a) = (self.obs_dim, self.act_dim);
        for r in 0..rew.len() {
            let o = &obs[r * d..(r + 1) * d];
            let n = &next[r * d..(r + 1) * d];
            let ac = &act[r * a..(r + 1) * a];
            if self.len < self.capacity {
                self.obs.extend_from_slice(o);
                self.next.extend_from_slice(n);
                self.act.extend_from_slice(ac);
                self.rew.push(rew[r]);
                if let (Some(v), Some(g)) = (self.disc.as_mut(), disc) {
                    v.push(g);
                }
                self.len += 1;
            } else {
                let p = self.pos;
                self.obs[p * d..(p + 1) * d].copy_from_slice(o);
                self.next[p * d..(p + 1) * d].copy_from_slice(n);
                self.act[p * a..(p + 1) * a].copy_from_slice(ac);
                self.rew[p] = rew[r];
                if let (Some(v), Some(g)) = (self.disc.as_mut(), disc) {
                    v[p] = g;
                }
            }
            self.pos = (self.pos + 1) % self.capacity;
        }
    }

    /// `n` transitions drawn uniformly with replacement, into `b`.
    pub fn sample(&self, n: usize, rng: &mut impl Rng, b: &mut Batch) {
        let (d, a) = (self.obs_dim, self.act_dim);
        b.obs.clear();
        b.act.clear();
        b.rew.clear();
        b.next.clear();
        b.disc.clear();
        for _ in 0..n {
            let i = rng.random_range(0..self.len);
            b.obs.extend_from_slice(&self.obs[i * d..(i + 1) * d]);
            b.next.extend_from_slice(&self.next[i * d..(i + 1) * d]);
            b.act.extend_from_slice(&self.act[i * a..(i + 1) * a]);
            b.rew.push(self.rew[i]);
            if let Some(v) = &self.disc {
                b.disc.push(v[i]);
            }
        }
    }

    /// Write the buffer (raw little-endian) to `w`.
    pub fn write(&self, w: &mut dyn Write) -> std::io::Result<()> {
        if self.disc.is_some() {
            w.write_all(&DISCOUNTED.to_le_bytes())?;
        }
        for v in [
            self.obs_dim,
            self.act_dim,
            self.capacity,
            self.len,
            self.pos,
        ] {
            w.write_all(&(v as u64).to_le_bytes())?;
        }
        for arr in [&self.obs, &self.next, &self.act, &self.rew]
            .into_iter()
            .chain(self.disc.as_ref())
        {
            let mut bytes = Vec::with_capacity(arr.len() * 4);
            for x in arr.iter() {
                bytes.extend_from_slice(&x.to_le_bytes());
            }
            w.write_all(&bytes)?;
        }
        Ok(())
    }

    /// Read a buffer written by [`Self::write`]; `path` names it in errors.
    pub fn read(r: &mut dyn Read, path: &Path) -> Result<Self> {
        let bad = |m: String| Error::input(path, "replay buffer", "data", m);
        let mut u = [0u8; 8];
        let mut head = [0usize; 5];
        r.read_exact(&mut u).map_err(|e| bad(e.to_string()))?;
        let discounted = u64::from_le_bytes(u) == DISCOUNTED;
        if discounted {
            r.read_exact(&mut u).map_err(|e| bad(e.to_string()))?;
        }
        head[0] = u64::from_le_bytes(u) as usize;
        for h in head.iter_mut().skip(1) {
            r.read_exact(&mut u).map_err(|e| bad(e.to_string()))?;
            *h = u64::from_le_bytes(u) as usize;
        }
        let [obs_dim, act_dim, capacity, len, pos] = head;
        if len > capacity
            || pos >= capacity.max(1)
            || obs_dim > 1 << 20
            || act_dim > 1 << 10
            || capacity > 1 << 32
        {
            return Err(bad(format!("inconsistent header {head:?}")));
        }
        let mut read_f32 = |n: usize| -> Result<Vec<f32>> {
            let mut bytes = vec![0u8; n * 4];
            r.read_exact(&mut bytes).map_err(|e| bad(e.to_string()))?;
            Ok(bytes
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect())
        };
        let obs = read_f32(len * obs_dim)?;
        let next = read_f32(len * obs_dim)?;
        let act = read_f32(len * act_dim)?;
        let rew = read_f32(len)?;
        let disc = if discounted {
            Some(read_f32(len)?)
        } else {
            None
        };
        Ok(Replay {
            obs_dim,
            act_dim,
            capacity,
            len,
            pos,
            obs,
            next,
            act,
            rew,
            disc,
        })
    }
}

/// The last `n` steps of one team in one rollout, turned into n-step transitions as they complete: a step
/// leaves the window once `n` steps follow it, or at the episode's end ([`Self::flush`]) with fewer.
#[derive(Debug, Clone)]
pub struct NStep {
    n: usize,
    gamma: f64,
    steps: std::collections::VecDeque<(Vec<f32>, Vec<f32>, Vec<f32>)>,
    sum: Vec<f32>,
}

impl NStep {
    /// An empty window of `n` (>= 1) steps under discount `gamma`.
    pub fn new(n: usize, gamma: f64) -> Self {
        NStep {
            n: n.max(1),
            gamma,
            steps: Default::default(),
            sum: Vec::new(),
        }
    }

    /// Add one step (the team's observations, actions and rewards, row-major, and the observations after
    /// it) and move the transition of the step `n` back, if there is one, into `buf`.
    pub fn push(&mut self, obs: &[f32], act: &[f32], rew: &[f32], next: &[f32], buf: &mut Replay) {
        self.steps
            .push_back((obs.to_vec(), act.to_vec(), rew.to_vec()));
        if self.steps.len() == self.n {
            self.emit(next, buf);
        }
    }

    /// The episode ended with the observations `last`: move every step still held into `buf`, each
    /// bootstrapping from `last` over the steps that follow it.
    pub fn flush(&mut self, last: &[f32], buf: &mut Replay) {
        while !self.steps.is_empty() {
            self.emit(last, buf);
        }
    }

    fn emit(&mut self, next: &[f32], buf: &mut Replay) {
        let m = self.steps.len();
        let rows = self.steps[0].2.len();
        self.sum.clear();
        self.sum.resize(rows, 0.0);
        for row in 0..rows {
            let mut g = 0.0f64;
            let mut w = 1.0f64;
            for (_, _, r) in &self.steps {
                g += w * r[row] as f64;
                w *= self.gamma;
            }
            self.sum[row] = g as f32;
        }
        let disc = self.gamma.powi(m as i32) as f32;
        let (o, a, _) = self.steps.pop_front().expect("a step is held");
        buf.push_discounted(&o, &a, &self.sum, next, disc);
    }
}
