//! Evaluation: K episodes of a world with a model (or any controllers), every task metric recorded at
//! every step, and their summary with 95% t-intervals over the episodes (the paper's Fig. 2 numbers).
//!
//! [`run_episodes`] runs the episodes of an [`EvalOptions`]; [`summary`] turns them into the tables and
//! the `summary.json` content that `swarmlens eval` writes, and [`figure`] draws Fig. 2e-f.

pub mod figure;
pub mod robustness;
pub mod summary;
pub mod transfer;

use crate::baseline::BaselineConfig;
use crate::control::Controller;
use crate::error::{Error, Result};
use crate::policy::model::Model;
use crate::registry::ControllerSpec;
use crate::task::Env;
use crate::world::World;
use std::path::PathBuf;

/// What to evaluate: a world (with overrides), controllers, episodes and their seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalOptions {
    /// The world file.
    pub world: PathBuf,
    /// World overrides `KEY=VALUE` ([`World::load_with`]).
    pub set: Vec<String>,
    /// The model directory (needed by the `policy` controller).
    pub model: Option<PathBuf>,
    /// Episodes (at least 1; at least 10 for the intervals to mean much).
    pub episodes: u64,
    /// Seed of the first episode (episode `k` uses `seed + k`).
    pub seed: u64,
    /// Steps per episode (default: the task's episode length).
    pub steps: Option<u64>,
    /// Controllers: one for all teams or per team (`prey=policy,predator=zero`; [`ControllerSpec`]).
    pub controller: String,
    /// Parameters of the rule-based controllers (default: theirs).
    pub baselines: Option<BaselineConfig>,
    /// A team removed from the world first (e.g. `predator`, for flocking without predators).
    pub without_team: Option<String>,
}

impl EvalOptions {
    /// 10 episodes of `world` from seed 1000 with every team's policy, as `swarmlens eval` by default.
    pub fn new(world: impl Into<PathBuf>) -> Self {
        EvalOptions {
            world: world.into(),
            set: Vec::new(),
            model: None,
            episodes: 10,
            seed: 1000,
            steps: None,
            controller: "policy".into(),
            baselines: None,
            without_team: None,
        }
    }
}

/// Per-step metrics of every episode: `[episode][step][metric]`, step 0 being the start.
pub type Curves = Vec<Vec<Vec<f64>>>;

/// The episodes of an evaluation.
pub struct Rollouts {
    /// The task's metric names, in column order.
    pub metrics: Vec<String>,
    /// Every episode's metrics at every step.
    pub curves: Curves,
    /// The environment, as the last episode left it.
    pub env: Env,
}

impl Rollouts {
    /// Rows per episode: the steps run plus the start.
    pub fn rows(&self) -> usize {
        self.curves[0].len()
    }
}

/// Run the episodes of `o`.
pub fn run_episodes(o: &EvalOptions) -> Result<Rollouts> {
    run_episodes_with(o, |_, ctls| Ok(ctls))
}

/// [`run_episodes`] with a progress bar over the episodes on stderr (hidden when it is not a terminal),
/// for a command that runs one evaluation at a time.
pub fn run_episodes_with_progress(o: &EvalOptions) -> Result<Rollouts> {
    episodes(o, |_, ctls| Ok(ctls), true)
}

/// [`run_episodes`] with every episode's controllers passed through `adjust` (e.g. to fix an action
/// channel of a team, [`crate::study::ablation::FixedChannels`]).
pub fn run_episodes_with(
    o: &EvalOptions,
    adjust: impl Fn(&Env, Vec<Box<dyn Controller>>) -> Result<Vec<Box<dyn Controller>>>,
) -> Result<Rollouts> {
    episodes(o, adjust, false)
}

/// The episodes of `o`, each one's controllers passed through `adjust`, with a progress bar where
/// `progress`.
fn episodes(
    o: &EvalOptions,
    adjust: impl Fn(&Env, Vec<Box<dyn Controller>>) -> Result<Vec<Box<dyn Controller>>>,
    progress: bool,
) -> Result<Rollouts> {
    check_counts(o)?;
    let mut world = World::load_with(&o.world, &o.set)?;
    if let Some(t) = &o.without_team {
        if world.team_index(t).is_none() {
            return Err(Error::input(
                &o.world,
                "populations",
                "team",
                format!(
                    "unknown team {t:?} to remove (teams: {})",
                    world.teams.join(", ")
                ),
            ));
        }
        world = world.without_team(t);
    }
    let model = o.model.as_ref().map(Model::load).transpose()?;
    episodes_in(&world, model.as_ref(), o, adjust, progress)
}

/// Refuse an evaluation of no episode, of no step, or whose seeds run past the largest.
fn check_counts(o: &EvalOptions) -> Result<()> {
    if o.episodes == 0 {
        return Err(Error::Invalid(
            "an evaluation needs at least one episode".into(),
        ));
    }
    if o.steps == Some(0) {
        return Err(Error::Invalid(
            "an evaluation needs at least one step per episode".into(),
        ));
    }
    if o.seed.checked_add(o.episodes - 1).is_none() {
        return Err(Error::Invalid(format!(
            "seed {} + {} episodes runs past the largest seed",
            o.seed, o.episodes
        )));
    }
    Ok(())
}

/// [`run_episodes`] in `world` as given (a world built in memory, e.g. a perturbed one:
/// [`crate::dynamics::perturb`]) with `model` already loaded: `o`'s world file, overrides, model path
/// and team to remove are not read.
pub fn run_episodes_in(world: &World, model: Option<&Model>, o: &EvalOptions) -> Result<Rollouts> {
    episodes_in(world, model, o, |_, ctls| Ok(ctls), false)
}

/// The episodes of `o` in `world` with `model`.
fn episodes_in(
    world: &World,
    model: Option<&Model>,
    o: &EvalOptions,
    adjust: impl Fn(&Env, Vec<Box<dyn Controller>>) -> Result<Vec<Box<dyn Controller>>>,
    progress: bool,
) -> Result<Rollouts> {
    check_counts(o)?;
    let spec = ControllerSpec::parse(&o.controller)?;
    let mut env = Env::new(world, o.seed)?;
    let metrics: Vec<String> = env
        .task()
        .metric_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let steps = o.steps.unwrap_or_else(|| env.task().episode_steps());
    let mut curves = Vec::new();
    let bar = if progress {
        crate::io::progress(o.episodes, "episodes")
    } else {
        indicatif::ProgressBar::hidden()
    };
    for k in 0..o.episodes {
        env.reset(o.seed + k)?;
        let mut ctls = adjust(
            &env,
            crate::registry::build(&spec, &env, o.seed + k, model, o.baselines.as_ref())?,
        )?;
        let mut acts = vec![Vec::new(); env.team_names().len()];
        let mut ep = vec![env.metrics()];
        for _ in 0..steps {
            crate::control::act_all(&mut ctls, &mut env, &mut acts)?;
            let refs: Vec<&[f32]> = acts.iter().map(|v| v.as_slice()).collect();
            env.step(&refs)?;
            ep.push(env.metrics());
        }
        curves.push(ep);
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(Rollouts {
        metrics,
        curves,
        env,
    })
}
