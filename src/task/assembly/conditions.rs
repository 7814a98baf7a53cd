//! The paper's three reward conditions (inside, spaced, mean-shift), the sole intruder of the crowding
//! difference, and the shaping potential's parts.

use super::{Assembly, Scratch};
use crate::spatial::{Observer, View};

impl Assembly {
    /// The shaping potential of observer `o` ([`super::reward`]'s `potential` term): `-shaping` times
    /// its distance outside the shape (0 inside), minus `spacing` times its [`Self::intrusion`].
    pub fn potential_with(
        &self,
        shaping: f64,
        spacing: f64,
        view: &View,
        o: &Observer,
        scratch: &mut Scratch,
    ) -> f64 {
        let mut phi = 0.0;
        if shaping != 0.0 {
            phi -= shaping * self.distance_outside(o.pos);
        }
        if spacing != 0.0 {
            phi -= spacing * self.intrusion(view, o, scratch);
        }
        phi
    }

    /// The neighbours of reward condition (2), into `scratch.neighbours`: the `n_neighbours` nearest
    /// robots of `o`'s team within `r_sense`.
    fn reward_neighbours(&self, view: &View, o: &Observer, scratch: &mut Scratch) {
        view.nearest(
            o.pos,
            Some(o.team),
            o.exclude,
            self.spec.n_neighbours,
            self.spec.r_sense,
            &mut scratch.neighbours,
        );
    }

    /// Reward condition (3) at `p`: the mean-shift vector no longer than `delta` (or none at all).
    fn mean_shift_holds(&self, p: [f64; 2], occupied: &[bool], scratch: &mut Scratch) -> bool {
        !matches!(self.mean_shift(p, occupied, &mut scratch.cells),
            Some(m) if (m[0].powi(2) + m[1].powi(2)).sqrt() > self.spec.delta)
    }

    /// How far the `n_neighbours` nearest robots of `o`'s team within `r_sense` reach inside `r_avoid`:
    /// `sum_j max(0, r_avoid - d_j)` in m (0 when reward condition (2) holds).
    pub fn intrusion(&self, view: &View, o: &Observer, scratch: &mut Scratch) -> f64 {
        self.reward_neighbours(view, o, scratch);
        scratch
            .neighbours
            .iter()
            .map(|n| (self.r_avoid - n.dist).max(0.0))
            .sum()
    }

    /// How far `p` lies outside the shape: its distance to the nearest cell centre beyond the inside
    /// radius (0 inside).
    pub fn distance_outside(&self, p: [f64; 2]) -> f64 {
        let (_, d) = self.shape.nearest_cell(p);
        (d - self.shape.inside_radius()).max(0.0)
    }

    /// The reward of observer `o` (0 or 1).
    pub fn reward(
        &self,
        view: &View,
        o: &Observer,
        occupied: &[bool],
        scratch: &mut Scratch,
    ) -> f64 {
        self.judge(view, o, occupied, scratch, false).0
    }

    /// The one robot that alone keeps observer `o` from the reward, if there is one: `o` is inside and
    /// meets the mean-shift condition (3), and exactly one of its `n_neighbours` nearest robots within
    /// `r_sense` is closer than `r_avoid`. Without that robot `o` would earn 1: the next nearest robot
    /// is no closer than the others, all at least `r_avoid` away. See
    /// [`AssemblySpec::crowding_difference`].
    pub fn sole_intruder(
        &self,
        view: &View,
        o: &Observer,
        occupied: &[bool],
        scratch: &mut Scratch,
    ) -> Option<usize> {
        self.judge(view, o, occupied, scratch, true).1
    }

    /// [`Self::reward`] and [`Self::sole_intruder`] of `o` from one neighbour query.
    pub fn reward_and_sole_intruder(
        &self,
        view: &View,
        o: &Observer,
        occupied: &[bool],
        scratch: &mut Scratch,
    ) -> (f64, Option<usize>) {
        self.judge(view, o, occupied, scratch, true)
    }

    /// The three reward conditions of `o`: its 0/1 reward and, where `sole` asks for it, its sole
    /// intruder. The mean-shift condition is evaluated only where it decides something.
    fn judge(
        &self,
        view: &View,
        o: &Observer,
        occupied: &[bool],
        scratch: &mut Scratch,
        sole: bool,
    ) -> (f64, Option<usize>) {
        if !self.shape.is_inside(o.pos) {
            return (0.0, None);
        }
        self.reward_neighbours(view, o, scratch);
        let mut close = scratch.neighbours.iter().filter(|n| n.dist < self.r_avoid);
        match (close.next().map(|n| n.index), close.next()) {
            (None, _) => {
                let r = if self.mean_shift_holds(o.pos, occupied, scratch) {
                    1.0
                } else {
                    0.0
                };
                (r, None)
            }
            (Some(i), None) if sole => (
                0.0,
                self.mean_shift_holds(o.pos, occupied, scratch).then_some(i),
            ),
            _ => (0.0, None),
        }
    }
}
