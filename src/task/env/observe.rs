//! Observing: the one observation function real robots and probes both come through.

use super::Env;
use crate::dynamics::sensor::add_noise;
use crate::dynamics::SensorContext;
use crate::spatial::Observer;
use crate::task::{Scene, Scratch, Task};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

impl Env {
    /// The one observation function: what `o` sees of the scene, in the world file's units (lengths
    /// divided by its `length_scale`), with this environment's overrides and noise (drawn from `rng`)
    /// applied. Real robots and probes both come through here; [`Self::observe`] adds the world's
    /// sensor models for the real robots.
    pub fn observe_with(
        &self,
        scene: &Scene,
        o: &Observer,
        rng: &mut impl Rng,
        scratch: &mut Scratch,
        out: &mut [f32],
    ) {
        self.observe_scene(scene, o, scratch, out);
        self.intervene(o.team, rng, out);
    }

    /// The task's observation of `o` in the world file's units, before any sensor model or
    /// intervention.
    fn observe_scene(&self, scene: &Scene, o: &Observer, scratch: &mut Scratch, out: &mut [f32]) {
        match scene.task {
            Task::Assembly(a) => a.observe(&scene.view, o, scene.occupied, &mut scratch.asm, out),
            Task::Pursuit(p) => p.observe(&scene.view, o, &mut scratch.asm.neighbours, out),
            Task::Free => {}
        }
        // a world of another length scale is seen in the units of the world file: every length and
        // velocity divided by the scale, orientations (unit vectors) as they are
        let k = self.world.length_scale();
        if k != 1.0 {
            for (x, s) in out.iter_mut().zip(&self.layouts[o.team].slots) {
                if !s.group.contains("orientation") {
                    *x = (*x as f64 / k) as f32;
                }
            }
        }
    }

    /// The observation settings' overrides and noise (drawn from `rng`) on an observation of team `t`.
    fn intervene(&self, t: usize, rng: &mut impl Rng, out: &mut [f32]) {
        for &(i, v) in &self.overrides[t] {
            out[i] = v;
        }
        let applies =
            self.settings.teams.is_empty() || self.settings.teams.contains(&self.world.teams[t]);
        if self.settings.noise_sigma > 0.0 && applies {
            add_noise(out, self.settings.noise_sigma, rng);
        }
    }

    /// Observations of team `t`, one row of [`Self::obs_len`] per member, into `out` (resized): the
    /// observation function's, through the world's sensor models (`[[dynamics.sensor]]`) in list order,
    /// then the observation settings' overrides and noise.
    pub fn observe(&mut self, t: usize, out: &mut Vec<f32>) {
        let d = self.obs_len();
        out.clear();
        out.resize(self.members[t].len() * d, 0.0);
        let mut rng = std::mem::replace(&mut self.noise_rng, ChaCha8Rng::seed_from_u64(0));
        let mut scratch = std::mem::take(&mut self.scratch);
        {
            let scene = self.scene();
            for (row, &i) in self.members[t].iter().enumerate() {
                let o = scene.view.observer(i);
                self.observe_scene(&scene, &o, &mut scratch, &mut out[row * d..(row + 1) * d]);
            }
        }
        if !self.sensors.is_empty() {
            let ctx = SensorContext {
                team: t,
                neighbours: &self.neighbour_lists[t],
            };
            for (row, &i) in self.members[t].iter().enumerate() {
                for s in &mut self.sensors {
                    s.apply(&ctx, i, &mut out[row * d..(row + 1) * d]);
                }
            }
        }
        for row in 0..self.members[t].len() {
            self.intervene(t, &mut rng, &mut out[row * d..(row + 1) * d]);
        }
        self.scratch = scratch;
        self.noise_rng = rng;
    }
}
