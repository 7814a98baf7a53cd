//! The [`Trainer`]: one training run in memory. Its `impl` is split by phase over this folder: the set-up
//! from a config (here), the rollouts and their exploration ([`rollout`]), the updates ([`learn`]), the
//! checkpoints ([`checkpoint`]) and the model directory with its card ([`card`]).

pub mod card;
pub mod checkpoint;
pub mod learn;
pub mod rollout;

use super::config::TrainConfig;
use super::extension::{entry_name, ImitateActor};
use super::maddpg::Learner;
use super::replay::Replay;
use crate::error::{Error, Result};
use crate::policy::model::TeamPolicy;
use crate::policy::{Activation, MlpSpec};
use crate::task::{EnvBatch, Task};
use crate::world::World;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Where a run stands: everything beyond the networks that a resumed run needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Counters {
    /// Episodes completed.
    pub episode: u64,
    /// Updates done per team.
    pub updates: u64,
    /// Environment steps done (per environment).
    pub env_steps: u64,
    /// Position of the exploration / sampling stream.
    pub rng_word_pos: u128,
    /// Seconds of training so far.
    pub seconds: f64,
}

/// One episode's log row.
#[derive(Debug, Clone)]
pub struct EpisodeLog {
    /// Episode index (0-based).
    pub episode: u64,
    /// Exploration probability used.
    pub epsilon: f64,
    /// Mean return per agent, per team.
    pub returns: Vec<f64>,
    /// Task metrics at the end of the episode, averaged over environments.
    pub metrics: Vec<f64>,
    /// Mean critic loss of the team updates this episode, per team.
    pub critic_loss: Vec<f64>,
}

/// A training run in memory.
pub struct Trainer {
    /// The config.
    pub cfg: TrainConfig,
    /// Where the config lives.
    pub config_path: PathBuf,
    /// The world.
    pub world: World,
    batch: EnvBatch,
    /// One learner per team (`None`: the team does not learn and acts with a zero action).
    pub learners: Vec<Option<Learner>>,
    buffers: Vec<Replay>,
    masks: Vec<Vec<usize>>,
    frozen: Vec<Option<Arc<TeamPolicy>>>,
    rng: ChaCha8Rng,
    /// The imitating team, its controller's parameters and its controller per environment (an `imitate`
    /// entry in the config; the controllers are made afresh every episode from the episode's seeds, so
    /// that a run resumed at an episode boundary draws the same noise as an uninterrupted one).
    imitator: Option<Imitator>,
    /// Counters.
    pub counters: Counters,
}

/// See [`Trainer`]'s `imitator`.
struct Imitator {
    team: usize,
    actor: ImitateActor,
    student: f64,
    name: String,
    params: Option<crate::baseline::BaselineConfig>,
    controllers: Vec<Box<dyn crate::control::Controller>>,
}

impl Imitator {
    /// The controllers of one episode, one per environment, seeded like the environments' resets.
    fn start_episode(&mut self, env_seeds: &[u64]) -> Result<()> {
        self.controllers = env_seeds
            .iter()
            .map(|&s| crate::registry::builtin(&self.name, self.team, s, self.params.as_ref()))
            .collect::<Result<_>>()?;
        Ok(())
    }
}

/// `p` relative to the directory `base` unless absolute.
fn resolve(base: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

impl Trainer {
    /// Set up a fresh run from a config file.
    pub fn new(config_path: &Path) -> Result<Self> {
        let cfg = TrainConfig::load(config_path)?;
        let base = config_path.parent().unwrap_or(Path::new("."));
        let mut world = World::load_with(resolve(base, &cfg.world), &cfg.world_set)?;
        if let Some(steps) = cfg.episode_steps {
            if let Some(t) = world.spec.task.as_mut() {
                t.insert("episode_steps".into(), toml::Value::Integer(steps as i64));
            }
        }
        let bad = |field: &str, msg: String| Error::input(config_path, "train", field, msg);
        if cfg.n_envs == 0 || cfg.threads == 0 || cfg.batch_size == 0 || cfg.checkpoint_every == 0 {
            return Err(bad(
                "n_envs",
                "n_envs, threads, batch_size and checkpoint_every must be > 0".into(),
            ));
        }
        let batch = EnvBatch::new(&world, cfg.n_envs, 0, cfg.threads)?;
        if matches!(batch.envs[0].task(), Task::Free) {
            return Err(bad(
                "world",
                "the world has no [task] section: nothing to learn".into(),
            ));
        }
        for t in &cfg.teams {
            if world.team_index(t).is_none() {
                return Err(bad("teams", format!("unknown team {t:?}")));
            }
        }
        // every range's ends must make a world the environments can run
        for (i, r) in cfg.randomise.iter().enumerate() {
            for v in r.range {
                crate::dynamics::perturb::apply(&world, &[(r.key, v)]).map_err(|e| {
                    Error::input(
                        config_path,
                        format!("randomise[{i}] ({})", r.key.name()),
                        "range",
                        e.to_string(),
                    )
                })?;
            }
        }
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let env = &batch.envs[0];
        let d = env.obs_len();
        let mut learners = Vec::new();
        let mut buffers = Vec::new();
        let mut masks = Vec::new();
        for (t, name) in world.teams.iter().enumerate() {
            let a = env.action_layout(t).len();
            let mut mask = Vec::new();
            if let Some(pats) = cfg.mask.get(name) {
                for p in pats {
                    mask.extend(
                        env.obs_layout(t)
                            .select(p)
                            .map_err(|e| bad("mask", e.to_string()))?,
                    );
                }
            }
            masks.push(mask);
            let learns = cfg.teams.is_empty() || cfg.teams.contains(name);
            learners.push(if learns {
                let actor = MlpSpec {
                    input: d,
                    hidden: cfg.net.hidden.clone(),
                    output: a,
                    hidden_activation: cfg.net.activation,
                    output_activation: Activation::Tanh,
                };
                let critic = MlpSpec {
                    input: d + a,
                    hidden: cfg.net.hidden.clone(),
                    output: 1,
                    hidden_activation: cfg.net.activation,
                    output_activation: Activation::None,
                };
                Some(Learner::new(actor, critic, cfg.learn.clone(), &mut rng)?)
            } else {
                None
            });
            buffers.push(if cfg.learn.n_step() > 1 {
                Replay::discounted(d, a, cfg.buffer_size)
            } else {
                Replay::new(d, a, cfg.buffer_size)
            });
        }
        for k in cfg.mask.keys() {
            if world.team_index(k).is_none() {
                return Err(bad("mask", format!("unknown team {k:?}")));
            }
        }
        // a team's policy from a model directory the config names: (team, dir, policy)
        let team_model = |err: &dyn Fn(String) -> Error, name: &str, dir: &Path| -> Result<_> {
            let t = world
                .team_index(name)
                .ok_or_else(|| err(format!("unknown team {name:?}")))?;
            let dir = resolve(base, dir);
            let model = crate::policy::model::Model::load(&dir)?;
            let p = model.for_team(env, t)?;
            Ok((t, dir, p))
        };
        let mut frozen = vec![None; world.teams.len()];
        for (name, dir) in &cfg.frozen {
            let (t, _, p) = team_model(&|m| bad("frozen", m), name, dir)?;
            if learners[t].is_some() {
                return Err(bad(
                    "frozen",
                    format!("team {name:?} is frozen but also learns: list the learning teams in `teams`"),
                ));
            }
            frozen[t] = Some(p);
        }
        for (i, init) in cfg.learn.inits() {
            let at = |key: &'static str| {
                move |m: String| Error::input(config_path, entry_name(i, "init"), key, m)
            };
            let (t, dir, p) = team_model(&at("team"), &init.team, &init.model)?;
            let Some(l) = &mut learners[t] else {
                return Err(at("team")(format!(
                    "team {:?} does not learn: nothing to initialise",
                    init.team
                )));
            };
            for (what, ours, theirs) in [
                ("actor", &l.actor.spec, &p.actor.spec),
                ("critic", &l.critic.spec, &p.critic.spec),
            ] {
                if ours != theirs {
                    return Err(at("model")(format!(
                        "team {:?}: the {what} of {} is {:?} wide, the config's is {:?}",
                        init.team,
                        dir.display(),
                        theirs.sizes(),
                        ours.sizes()
                    )));
                }
            }
            l.actor.copy_from(&p.actor)?;
            l.actor_target.copy_from(&p.actor)?;
            l.critic.copy_from(&p.critic)?;
            l.critic_target.copy_from(&p.critic)?;
        }
        let imitator = match cfg.learn.imitate() {
            None => None,
            Some((i, im)) => {
                let at = |key: &str, m: String| {
                    Error::input(config_path, entry_name(i, "imitate"), key, m)
                };
                let t = world
                    .team_index(&im.team)
                    .ok_or_else(|| at("team", format!("unknown team {:?}", im.team)))?;
                if learners[t].is_none() {
                    return Err(at(
                        "team",
                        format!("team {:?} does not learn: nothing to imitate with", im.team),
                    ));
                }
                let params = match &im.controller_config {
                    Some(p) => Some(crate::baseline::BaselineConfig::load(resolve(base, p))?),
                    None => None,
                };
                let mut imitator = Imitator {
                    team: t,
                    actor: im.actor,
                    student: im.student,
                    name: im.controller.clone(),
                    params,
                    controllers: Vec::new(),
                };
                // the name is checked now, not at the first episode
                imitator
                    .start_episode(&[cfg.seed])
                    .map_err(|e| at("controller", e.to_string()))?;
                Some(imitator)
            }
        };
        rng.set_stream(1);
        let counters = Counters {
            episode: 0,
            updates: 0,
            env_steps: 0,
            rng_word_pos: rng.get_word_pos(),
            seconds: 0.0,
        };
        Ok(Trainer {
            cfg,
            config_path: config_path.to_path_buf(),
            world,
            batch,
            learners,
            buffers,
            masks,
            frozen,
            rng,
            imitator,
            counters,
        })
    }

    /// The names of the task's metrics, in the order of [`EpisodeLog::metrics`].
    pub fn metric_names(&self) -> &'static [&'static str] {
        self.batch.envs[0].task().metric_names()
    }
}
