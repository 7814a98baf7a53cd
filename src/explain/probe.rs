//! Ghost probes: a virtual agent, invisible to the real ones, observing a frozen snapshot from any point.
//!
//! A [`GhostWorld`] is a clone of a snapshot (its Rapier world rebuilt from the frozen state, never the live
//! world) with one ghost inserted: a sensor collider in a collision group that interacts with nothing
//! ([`Sim::insert_ghost`]). The ghost is not an agent, so no real robot's observation can contain it. Its
//! own observation is built by the environment's one observation function ([`Env::observe_with`]) from the
//! query point, the probe's own state and the snapshot, through the same neighbour queries as a real robot
//! of the chosen team. For its own observation the probe occupies cells as a real robot there would (the
//! assembly observation treats cells within the occupancy radius of the observer as occupied); for everyone
//! else it occupies nothing (the snapshot's occupancy comes from the real robots only).
//!
//! Over a grid the probe is never moved through the broad phase: its observation needs no collider at all,
//! and the cells where its body would overlap a real robot are found by shape queries at each cell's pose
//! ([`Sim::overlapping`]).

use crate::error::{Error, Result};
use crate::sim::Sim;
use crate::spatial::{Observer, View};
use crate::task::{Env, Scene, Scratch, Snapshot, Task};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Where the probe's own heading and velocity come from.
///
/// The default is [`ProbeState::Fixed`] at heading 0 and rest (`fixed` on the command line): one virtual
/// agent whose state is the same in every cell, so that a map is the policy's response to the probe's
/// position alone, as the paper's ARM is (a single virtual agent queried "at different spatial
/// locations"), and maps of different steps and snapshots compare. [`ProbeState::Nearest`] makes the
/// probe's state a function of position too: it jumps wherever the nearest robot of the team changes, and
/// those seams add gradients of their own to a map and its SGM.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProbeState {
    /// A fixed heading (rad) and velocity.
    Fixed {
        /// Heading in rad.
        heading: f64,
        /// Velocity in m/s.
        velocity: [f64; 2],
    },
    /// Copied from the nearest real robot of the probe's team.
    Nearest,
    /// The team's mean velocity and mean heading.
    Mean,
}

impl Default for ProbeState {
    fn default() -> Self {
        ProbeState::Fixed {
            heading: 0.0,
            velocity: [0.0, 0.0],
        }
    }
}

impl ProbeState {
    /// `fixed`, `nearest` or `mean` (the name it is parsed from).
    pub fn name(&self) -> &'static str {
        match self {
            ProbeState::Fixed { .. } => "fixed",
            ProbeState::Nearest => "nearest",
            ProbeState::Mean => "mean",
        }
    }
}

impl std::str::FromStr for ProbeState {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "nearest" => Ok(ProbeState::Nearest),
            "mean" => Ok(ProbeState::Mean),
            "fixed" => Ok(ProbeState::default()),
            o => Err(Error::Invalid(format!(
                "unknown probe state {o:?} (nearest, mean, fixed)"
            ))),
        }
    }
}

/// A snapshot's clone with a ghost in it.
pub struct GhostWorld {
    /// The rebuilt simulation (real robots only, plus the ghost collider).
    pub sim: Sim,
    /// The frozen scene the probe observes.
    pub snapshot: Snapshot,
    /// The ghost's collider.
    pub ghost: rapier2d::prelude::ColliderHandle,
    /// The ghost's radius (that of the team's robots).
    pub radius: f64,
}

impl GhostWorld {
    /// Clone `snapshot` of `env` into a fresh Rapier world and insert a ghost of team `team`'s body size.
    pub fn new(env: &Env, snapshot: &Snapshot, team: usize) -> Result<GhostWorld> {
        let members = env.members(team);
        let first = *members.first().ok_or_else(|| {
            Error::Invalid(format!(
                "team {} has no robots to take a body size from",
                env.team_names()[team]
            ))
        })?;
        let radius = env.sim().agents()[first].robot.radius;
        let mut sim = Sim::from_state(env.world(), snapshot.state.clone())?;
        let ghost = sim.insert_ghost([0.0, 0.0], radius);
        Ok(GhostWorld {
            sim,
            snapshot: snapshot.clone(),
            ghost,
            radius,
        })
    }

    /// The scene the probe observes.
    pub fn scene(&self) -> Scene<'_> {
        self.snapshot.scene(self.sim.arena())
    }

    /// The probe's own state at `p` for team `team`.
    pub fn observer(&self, p: [f64; 2], team: usize, state: ProbeState) -> Observer {
        let view = self.snapshot.view(self.sim.arena());
        let (vel, heading) = match state {
            ProbeState::Fixed { heading, velocity } => (velocity, heading),
            ProbeState::Nearest => state_source(&view, p, team, state)
                .map(|i| (view.velocities[i], view.headings[i]))
                .unwrap_or(([0.0; 2], 0.0)),
            ProbeState::Mean => {
                let idx: Vec<usize> = (0..view.len()).filter(|&i| view.teams[i] == team).collect();
                let k = idx.len().max(1) as f64;
                let v = idx.iter().fold([0.0; 2], |a, &i| {
                    [
                        a[0] + view.velocities[i][0] / k,
                        a[1] + view.velocities[i][1] / k,
                    ]
                });
                let (s, c) = idx.iter().fold((0.0, 0.0), |a, &i| {
                    (a.0 + view.headings[i].sin(), a.1 + view.headings[i].cos())
                });
                (v, s.atan2(c))
            }
        };
        Observer {
            pos: p,
            vel,
            heading,
            team,
            exclude: None,
        }
    }

    /// The probe's observation at `o` (the one observation function, with `env`'s overrides and noise).
    pub fn observe(
        &self,
        env: &Env,
        o: &Observer,
        rng: &mut ChaCha8Rng,
        scratch: &mut Scratch,
        out: &mut [f32],
    ) {
        env.observe_with(&self.scene(), o, rng, scratch, out);
    }
}

/// The real robot of `view` whose heading and velocity a probe at `p` of team `team` copies: with
/// [`ProbeState::Nearest`] the nearest robot of the team (`None` when it has none); `None` for the other
/// settings, whose state is the same at every point.
pub fn state_source(view: &View, p: [f64; 2], team: usize, state: ProbeState) -> Option<usize> {
    match state {
        ProbeState::Nearest => {
            let mut nb = Vec::new();
            view.nearest(p, Some(team), None, 1, f64::INFINITY, &mut nb);
            nb.first().map(|n| n.index)
        }
        ProbeState::Fixed { .. } | ProbeState::Mean => None,
    }
}

impl Snapshot {
    /// The same snapshot with agent `i` removed (its occupancy too), e.g. to place a probe where it was.
    pub fn without(&self, i: usize) -> Snapshot {
        let mut s = self.clone();
        s.state.positions.remove(i);
        s.state.velocities.remove(i);
        s.state.headings.remove(i);
        s.teams.remove(i);
        if let Task::Assembly(a) = &mut s.task {
            a.update_occupancy(&s.state.positions);
            s.occupied = a.occupied().to_vec();
        }
        s
    }
}
