//! `--what arm` and `--what critic-arm`: the time of a 200 x 200 Agent Response Map, and of its two parts
//! (the probes' observations and the batched forward pass), at step 80 of a policy run.

use super::{record, root};
use crate::control::act_all;
use crate::error::{Error, Result};
use crate::explain::arm::{arm, probe_observations, ArmOutput, ArmSpec, Map};
use crate::explain::probe::{GhostWorld, ProbeState};
use crate::policy::model::Model;
use crate::registry::{build, ControllerSpec, POLICY};
use crate::task::Env;
use crate::world::World;
use serde::Serialize;
use std::time::Instant;

/// Which map is timed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmCase {
    /// `arm`: the prey's a_R in the 53-robot pursuit world with `models/pursuit_open`.
    Actor,
    /// `critic-arm`: the critic in the 30-robot star world with `models/assembly`.
    Critic,
}

/// One record of `arm` or `critic-arm`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmRecord {
    /// `arm` or `critic-arm`.
    pub what: &'static str,
    /// The world file, relative to the source tree.
    pub world: &'static str,
    /// Its SHA-256.
    pub world_hash: String,
    /// The model directory, relative to the source tree.
    pub model: &'static str,
    /// The map's cells (x, y).
    pub grid: [usize; 2],
    /// rayon threads.
    pub threads: usize,
    /// Milliseconds per map, the mean of five.
    pub ms_per_map: f64,
    /// Of which: the probes' observations.
    pub observations_ms: f64,
    /// Of which: the batched forward pass.
    pub forward_ms: f64,
}

/// Time the map of `case` (world settings overridden by `sets`): one map to warm up, then five.
pub fn run(case: ArmCase, sets: &[String], emit: &mut dyn FnMut(serde_json::Value)) -> Result<()> {
    let root = root("models");
    let (what, world, model, team, output) = match case {
        ArmCase::Actor => (
            "arm",
            "worlds/pursuit_open.toml",
            "models/pursuit_open",
            "prey",
            ArmOutput::Channel(0),
        ),
        ArmCase::Critic => (
            "critic-arm",
            "worlds/star_assembly.toml",
            "models/assembly",
            "robot",
            ArmOutput::Critic,
        ),
    };
    let w = World::load_with(root.join(world), sets)?;
    let m = Model::load(root.join(model))?;
    let mut env = Env::new(&w, 1)?;
    let mut ctls = build(&ControllerSpec::parse(POLICY)?, &env, 1, Some(&m), None)?;
    let mut acts = vec![Vec::new(); w.teams.len()];
    for _ in 0..80 {
        act_all(&mut ctls, &mut env, &mut acts)?;
        let refs: Vec<&[f32]> = acts.iter().map(|v| v.as_slice()).collect();
        env.step(&refs)?;
    }
    let t = w
        .team_index(team)
        .ok_or_else(|| Error::Invalid(format!("no team {team}")))?;
    let policy = m.for_team(&env, t)?;
    let snap = env.snapshot();
    let spec = ArmSpec {
        grid: (200, 200),
        extent: None,
        team: t,
        output,
        state: ProbeState::default(),
        seed: 1,
    };
    arm(&env, &snap, &policy, &spec)?;
    let reps = 5;
    let start = Instant::now();
    for _ in 0..reps {
        arm(&env, &snap, &policy, &spec)?;
    }
    let ms = start.elapsed().as_secs_f64() * 1000.0 / reps as f64;
    // the two parts on their own: the probes' observations and the batched forward pass
    let ghost = GhostWorld::new(&env, &snap, t)?;
    let hw = env.sim().arena().half_width();
    let grid = Map {
        values: Vec::new(),
        nx: 200,
        ny: 200,
        extent: [-hw, hw, -hw, hw],
    };
    let start = Instant::now();
    let mut obs = Vec::new();
    for _ in 0..reps {
        obs = probe_observations(&env, &ghost, &grid, &spec);
    }
    let obs_ms = start.elapsed().as_secs_f64() * 1000.0 / reps as f64;
    let start = Instant::now();
    for _ in 0..reps {
        match output {
            ArmOutput::Channel(_) => policy.act(&obs, 200 * 200)?,
            ArmOutput::Critic => policy.value(&obs, 200 * 200)?,
        };
    }
    let forward_ms = start.elapsed().as_secs_f64() * 1000.0 / reps as f64;
    emit(record(&ArmRecord {
        what,
        world,
        world_hash: w.hash.clone(),
        model,
        grid: [200, 200],
        threads: rayon::current_num_threads(),
        ms_per_map: ms,
        observations_ms: obs_ms,
        forward_ms,
    })?);
    Ok(())
}
