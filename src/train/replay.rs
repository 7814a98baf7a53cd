//! The replay buffer: a ring of per-agent transitions `(o, a, r, o')` of one team.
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
}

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
        }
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

    /// Add `rows` transitions (row-major slices).
    pub fn push(&mut self, obs: &[f32], act: &[f32], rew: &[f32], next: &[f32]) {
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
                self.len += 1;
            } else {
                let p = self.pos;
                self.obs[p * d..(p + 1) * d].copy_from_slice(o);
                self.next[p * d..(p + 1) * d].copy_from_slice(n);
                self.act[p * a..(p + 1) * a].copy_from_slice(ac);
                self.rew[p] = rew[r];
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
        for _ in 0..n {
            let i = rng.random_range(0..self.len);
            b.obs.extend_from_slice(&self.obs[i * d..(i + 1) * d]);
            b.next.extend_from_slice(&self.next[i * d..(i + 1) * d]);
            b.act.extend_from_slice(&self.act[i * a..(i + 1) * a]);
            b.rew.push(self.rew[i]);
        }
    }

    /// Write the buffer (raw little-endian) to `w`.
    pub fn write(&self, w: &mut dyn Write) -> std::io::Result<()> {
        for v in [
            self.obs_dim,
            self.act_dim,
            self.capacity,
            self.len,
            self.pos,
        ] {
            w.write_all(&(v as u64).to_le_bytes())?;
        }
        for arr in [&self.obs, &self.next, &self.act, &self.rew] {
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
        for h in head.iter_mut() {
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
        })
    }
}
