//! What a figure runs: a model in a world (with overrides, a team removed, team sizes replaced, the
//! predators sped up), the probed team, observation overrides and noise, and the controllers of the run.

use crate::control::{act_all, Controller};
use crate::error::{Error, Result};
use crate::policy::model::Model;
use crate::registry::ControllerSpec;
use crate::task::{Env, ObsSettings};
use crate::world::World;
use std::path::PathBuf;

/// An observation override: every slot whose layout name matches `pattern` (`*` wildcards) reads `value`.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The layout pattern (`pred*.d*`).
    pub pattern: String,
    /// The value the matching slots read.
    pub value: f32,
}

impl std::fmt::Display for Override {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}={}", self.pattern, self.value)
    }
}

/// The run behind a figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The world file.
    pub world: PathBuf,
    /// World overrides `KEY=VALUE` ([`World::load_with`]).
    pub set: Vec<String>,
    /// The model directory.
    pub model: PathBuf,
    /// A team removed from the world first.
    pub without_team: Option<String>,
    /// Team sizes replacing the world's: `(team, count)`, counts above 0.
    pub counts: Vec<(String, usize)>,
    /// Predator:prey speed ratio (the predators' thrust and speed cap scaled together; finite, > 0).
    pub ratio: f64,
    /// The team whose policy is probed (default: `prey`, else the first team).
    pub team: Option<String>,
    /// Observation overrides, in the run and in the probes.
    pub overrides: Vec<Override>,
    /// Gaussian observation noise (standard deviation), in the run and in the probes.
    pub noise: f64,
    /// Controllers of the run ([`ControllerSpec`]; `policy`: the model's).
    pub controller: String,
    /// Parameters of the rule-based controllers as TOML.
    pub controller_config: Option<PathBuf>,
}

impl Scene {
    /// `model` in `world` as it is, every team with its policy.
    pub fn new(world: impl Into<PathBuf>, model: impl Into<PathBuf>) -> Self {
        Scene {
            world: world.into(),
            set: Vec::new(),
            model: model.into(),
            without_team: None,
            counts: Vec::new(),
            ratio: 1.0,
            team: None,
            overrides: Vec::new(),
            noise: 0.0,
            controller: "policy".into(),
            controller_config: None,
        }
    }

    /// The world file with the overrides.
    pub fn load_world(&self) -> Result<World> {
        World::load_with(&self.world, &self.set)
    }

    /// `world` with the scene's team removed, team sizes replaced and predators sped up.
    pub fn adapt(&self, mut world: World) -> Result<World> {
        if let Some(t) = &self.without_team {
            world = remove_team(world, t)?;
        }
        for (t, n) in &self.counts {
            world.set_team_count(t, *n)?;
        }
        if self.ratio != 1.0 {
            world.scale_team_speed("predator", self.ratio);
        }
        Ok(world)
    }

    /// The environment of the run with `seed`, the model and the probed team.
    pub fn setup(&self, seed: u64) -> Result<Setup> {
        self.setup_with(self.load_world()?, seed)
    }

    /// [`Scene::setup`] for a `world` already loaded with [`Scene::load_world`].
    pub fn setup_with(&self, world: World, seed: u64) -> Result<Setup> {
        let world = self.adapt(world)?;
        let model = Model::load(&self.model)?;
        let mut env = Env::new(&world, seed)?;
        let team = match &self.team {
            Some(t) => team_index(&world, t)?,
            None => world.team_index("prey").unwrap_or(0),
        };
        env.set_obs_settings(ObsSettings {
            overrides: self
                .overrides
                .iter()
                .map(|o| (o.pattern.clone(), o.value))
                .collect(),
            noise_sigma: self.noise,
            teams: vec![],
        })?;
        Ok(Setup { env, model, team })
    }

    /// The controllers of the run with `seed` in `s`.
    pub fn controllers(&self, s: &Setup, seed: u64) -> Result<Vec<Box<dyn Controller>>> {
        let baselines = self
            .controller_config
            .as_deref()
            .map(crate::baseline::BaselineConfig::load)
            .transpose()?;
        crate::registry::build(
            &ControllerSpec::parse(&self.controller)?,
            &s.env,
            seed,
            Some(&s.model),
            baselines.as_ref(),
        )
    }
}

/// A scene set up for one seed.
pub struct Setup {
    /// The environment, at its start.
    pub env: Env,
    /// The model.
    pub model: Model,
    /// The probed team.
    pub team: usize,
}

/// `world` without `team`; `Err` if it has no such team.
pub fn remove_team(world: World, team: &str) -> Result<World> {
    team_index(&world, team)?;
    Ok(world.without_team(team))
}

/// The index of `team` in `world`; `Err` naming the teams if it has none of that name.
pub fn team_index(world: &World, team: &str) -> Result<usize> {
    world.team_index(team).ok_or_else(|| {
        Error::Invalid(format!(
            "unknown team {team:?} (teams: {})",
            world.teams.join(", ")
        ))
    })
}

/// One step of `env` under `ctls`, the team `still` (if any) held still: every member's action
/// `(0, -1)`, no turn and no thrust.
pub fn step_env(
    env: &mut Env,
    ctls: &mut [Box<dyn Controller>],
    still: Option<usize>,
) -> Result<()> {
    let mut acts = vec![Vec::new(); env.team_names().len()];
    act_all(ctls, env, &mut acts)?;
    if let Some(t) = still {
        for pair in acts[t].chunks_mut(2) {
            pair.copy_from_slice(&[0.0, -1.0]);
        }
    }
    let refs: Vec<&[f32]> = acts.iter().map(|v| v.as_slice()).collect();
    env.step(&refs)?;
    Ok(())
}
