//! The one neighbour-query interface every observation reads the world through.
//!
//! A [`View`] is a frozen picture of the agents (positions, velocities, headings, teams) in an arena.
//! Real robots and the explanation module's ghost probes are observed through the same
//! [`View::nearest`] query, with minimum images on the torus, so nothing needs a second copy of the logic.

use crate::world::Arena;

/// A frozen picture of the agents.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    /// The arena (for minimum images).
    pub arena: Arena,
    /// Positions.
    pub positions: &'a [[f64; 2]],
    /// Velocities.
    pub velocities: &'a [[f64; 2]],
    /// Headings in rad.
    pub headings: &'a [f64],
    /// Team index of every agent.
    pub teams: &'a [usize],
}

/// One neighbour found by a query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// Its agent index.
    pub index: usize,
    /// Its position relative to the query point (minimum image), world frame.
    pub delta: [f64; 2],
    /// Its distance.
    pub dist: f64,
}

/// Who is looking: a query point with the observer's own state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observer {
    /// Where.
    pub pos: [f64; 2],
    /// Own velocity.
    pub vel: [f64; 2],
    /// Own heading in rad.
    pub heading: f64,
    /// Own team.
    pub team: usize,
    /// The real agent this observer is (excluded from its own neighbours), if any.
    pub exclude: Option<usize>,
}

impl<'a> View<'a> {
    /// Number of agents.
    pub fn len(&self) -> usize {
        self.positions.len()
    }
    /// Whether there are no agents.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// The observer that real agent `i` is.
    pub fn observer(&self, i: usize) -> Observer {
        Observer {
            pos: self.positions[i],
            vel: self.velocities[i],
            heading: self.headings[i],
            team: self.teams[i],
            exclude: Some(i),
        }
    }

    /// The `k` agents nearest to `p` within `max_dist` (of team `team` where given, never `exclude`), by
    /// increasing distance (ties by index), into `out` (cleared first).
    pub fn nearest(
        &self,
        p: [f64; 2],
        team: Option<usize>,
        exclude: Option<usize>,
        k: usize,
        max_dist: f64,
        out: &mut Vec<Neighbour>,
    ) {
        out.clear();
        if k == 0 {
            return;
        }
        let max2 = max_dist * max_dist;
        for (j, q) in self.positions.iter().enumerate() {
            if Some(j) == exclude || team.is_some_and(|t| self.teams[j] != t) {
                continue;
            }
            let d = self.arena.delta(p, *q);
            let d2 = d[0] * d[0] + d[1] * d[1];
            if d2 > max2 {
                continue;
            }
            if out.len() == k && d2 >= out[k - 1].dist {
                continue;
            }
            // insertion into the sorted buffer (k is small); `dist` holds d^2 until the end
            let at = out.partition_point(|n| n.dist <= d2);
            if out.len() == k {
                out.pop();
            }
            out.insert(
                at,
                Neighbour {
                    index: j,
                    delta: d,
                    dist: d2,
                },
            );
        }
        for n in out.iter_mut() {
            n.dist = n.dist.sqrt();
        }
    }
}
