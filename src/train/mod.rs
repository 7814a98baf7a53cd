//! Training: MADDPG runs from a config file, with checkpoints that resume bit for bit.
//!
//! `swarmlens train --config models/NAME/train.toml --out DIR [--resume]` steps `n_envs` environments
//! together, feeds every agent of a team through its team's actor in one batch, explores with Gaussian noise
//! plus random actions (a probability decaying linearly over the episodes), stores per-agent transitions,
//! and after each episode runs `updates_per_episode` updates per learning team. A CSV log gets one row per
//! episode; a checkpoint (weights, target networks, Adam moments, replay buffers, random-stream positions,
//! counters) is written atomically every `checkpoint_every` episodes, and the model directory
//! (`DIR/model/`) at the end. With `[imitate]`, one team acts with a rule-based controller instead and its
//! actor is fitted to those actions (behaviour cloning) or, with `actor = "q"`, trained on them by TD3+BC
//! ([`ImitateConfig`]).

pub mod adam;
pub mod maddpg;
pub mod replay;

use crate::error::{Error, Result};
use crate::io::{create_dir, read_text, write_atomic};
use crate::policy::{save_tensors, Activation, Mlp, MlpSpec};
use crate::task::{EnvBatch, Task};
use crate::world::World;
use candle_core::{Device, Tensor};
use maddpg::{LearnConfig, Learner};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use replay::{Batch, NStep, Replay};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Network shapes of a team.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetConfig {
    /// Hidden layer widths (actor and critic).
    pub hidden: Vec<usize>,
    /// Hidden activation.
    pub activation: Activation,
}

/// Exploration schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExploreConfig {
    /// Standard deviation of the Gaussian action noise.
    pub noise: f64,
    /// Probability of a uniformly random action at the first episode.
    pub random_start: f64,
    /// ... at and after episode `decay_episodes`.
    pub random_end: f64,
    /// Episodes of the linear decay.
    pub decay_episodes: u64,
}

/// A training config (`models/NAME/train.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// World file, relative to the config.
    pub world: PathBuf,
    /// Master seed.
    pub seed: u64,
    /// Episodes.
    pub episodes: u64,
    /// Steps per episode (default: the task's).
    #[serde(default)]
    pub episode_steps: Option<u64>,
    /// Environments stepped together.
    pub n_envs: usize,
    /// Threads (environments and tensor kernels).
    pub threads: usize,
    /// Batch size of an update.
    pub batch_size: usize,
    /// Replay capacity in per-agent transitions (per team).
    pub buffer_size: usize,
    /// Transitions in a team's buffer before updates start.
    pub warmup: usize,
    /// Updates per team after each episode.
    pub updates_per_episode: usize,
    /// Checkpoint every this many episodes.
    pub checkpoint_every: u64,
    /// Networks.
    pub net: NetConfig,
    /// Learning hyper-parameters.
    pub learn: LearnConfig,
    /// Exploration.
    pub explore: ExploreConfig,
    /// Teams that learn (default: all).
    #[serde(default)]
    pub teams: Vec<String>,
    /// Observation slots masked (zeroed in training and evaluation) per team, by layout pattern.
    #[serde(default)]
    pub mask: BTreeMap<String, Vec<String>>,
    /// Teams that do not learn but act with a trained model's policy (team name -> model directory,
    /// relative to the config), deterministically (no exploration). A team neither learning nor frozen acts
    /// with a zero action.
    #[serde(default)]
    pub frozen: BTreeMap<String, PathBuf>,
    /// Learning teams whose networks start from a trained model's instead of at random (team name ->
    /// model directory, relative to the config), for fine-tuning: actor, critic and both targets are
    /// copied; the optimiser moments, the replay buffer and the counters start fresh. The model must fit
    /// the world's layouts and the config's network shapes.
    #[serde(default)]
    pub init: BTreeMap<String, PathBuf>,
    /// Also write the model directory every this many episodes into `DIR/snapshots/epNNNNN/` (for choosing
    /// a snapshot on validation seeds afterwards); 0 or absent: none.
    #[serde(default)]
    pub snapshot_every: u64,
    /// One learning team acting with a rule-based controller and learning from its transitions (absent:
    /// none); see [`ImitateConfig`].
    #[serde(default)]
    pub imitate: Option<ImitateConfig>,
}

/// `[imitate]`: one learning team acts with a rule-based controller instead of its actor (plus the
/// exploration's Gaussian noise, no random actions) and its critic learns by TD. Its actor is fitted to the
/// actions it took ([`Learner::update_imitation`], `actor = "clone"`), so that the run's model is the
/// controller distilled into the team's networks with a critic that evaluates it (a starting point for
/// `init`), or trained on them by TD3+BC (`actor = "q"`, see [`ImitateActor`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImitateConfig {
    /// The learning team that imitates.
    pub team: String,
    /// The controller, by its `--controller` name (`meanshift`, `vicsek`, `reynolds`, `couzin`, ...).
    pub controller: String,
    /// Its parameters: a `--controller-config` file, relative to the training config; absent: defaults.
    #[serde(default)]
    pub controller_config: Option<PathBuf>,
    /// What the team's actor learns from the rule's transitions (default `clone`).
    #[serde(default)]
    pub actor: ImitateActor,
    /// DAgger (Ross, Gordon and Bagnell 2011): the chance, per robot and step, that a robot of the team
    /// takes its own actor's action (plus the exploration's Gaussian noise) instead of the rule's. The
    /// action stored is the rule's in every case, so the actor learns what the rule would do in the states
    /// its own actions lead to. The stored actions are then not the ones taken, so the critic does not learn
    /// (train it afterwards on the actor's own transitions with `actor_delay`). 0 (the default): the rule
    /// always acts, as without this key. In `[0, 1]`; above 0 it needs `actor = "clone"` and no
    /// `store_applied`.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub student: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// An exploring action: `x` plus Gaussian noise of standard deviation `noise`, clipped to the force box.
fn jitter(rng: &mut impl Rng, x: f32, noise: f64) -> f32 {
    let g: f64 = rng.sample(rand_distr::StandardNormal);
    (x as f64 + noise * g).clamp(-1.0, 1.0) as f32
}

/// The actor's objective in an `[imitate]` run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImitateActor {
    /// Behaviour cloning: fit the rule's actions ([`Learner::update_imitation`]).
    #[default]
    Clone,
    /// Maximise the critic's `Q(o, pi(o))`, plus `bc_weight` times the squared distance to the rule's
    /// actions ([`Learner::update`]): TD3+BC on the rule's transitions. The data keep coming from the rule,
    /// so the actor can improve on it where the critic says so without its own drift feeding back into
    /// what it learns from.
    Q,
}

impl TrainConfig {
    /// Load a config file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = read_text(path)?;
        let cfg: Self =
            toml::from_str(&text).map_err(|e| crate::io::toml_error(path, &text, &e))?;
        cfg.check(path)?;
        Ok(cfg)
    }

    /// Refuse values no run can use (NaN, negative rates, a discount above 1, an empty layer); an error
    /// names `path`, the table and the key.
    fn check(&self, path: &Path) -> Result<()> {
        let bad = |table: &str, field: &str, msg: String| Error::input(path, table, field, msg);
        if self.episodes == 0 {
            return Err(bad("train", "episodes", "must be > 0".into()));
        }
        if self.episode_steps == Some(0) {
            return Err(bad("train", "episode_steps", "must be > 0".into()));
        }
        if self.buffer_size == 0 {
            return Err(bad("train", "buffer_size", "must be > 0".into()));
        }
        if self.net.hidden.contains(&0) {
            return Err(bad(
                "[net]",
                "hidden",
                format!("layer widths must be > 0, got {:?}", self.net.hidden),
            ));
        }
        let (l, x) = (&self.learn, &self.explore);
        // (table, key, value, lowest allowed, highest allowed, lowest excluded)
        let mut ranges = vec![
            ("[learn]", "lr_actor", l.lr_actor, 0.0, f64::MAX, false),
            ("[learn]", "lr_critic", l.lr_critic, 0.0, f64::MAX, false),
            ("[learn]", "gamma", l.gamma, 0.0, 1.0, false),
            ("[learn]", "tau", l.tau, 0.0, 1.0, false),
            ("[learn]", "grad_clip", l.grad_clip, 0.0, f64::MAX, true),
            (
                "[learn]",
                "weight_decay",
                l.weight_decay,
                0.0,
                f64::MAX,
                false,
            ),
            ("[learn]", "action_reg", l.action_reg, 0.0, f64::MAX, false),
            ("[learn]", "bc_weight", l.bc_weight, 0.0, f64::MAX, false),
            ("[learn]", "n_step", l.n_step as f64, 1.0, 10_000.0, false),
            ("[explore]", "noise", x.noise, 0.0, f64::MAX, false),
            ("[explore]", "random_start", x.random_start, 0.0, 1.0, false),
            ("[explore]", "random_end", x.random_end, 0.0, 1.0, false),
        ];
        if let Some(im) = &self.imitate {
            ranges.push(("[imitate]", "student", im.student, 0.0, 1.0, false));
        }
        for (table, key, v, lo, hi, open) in ranges {
            let ok = v.is_finite() && v <= hi && (v > lo || (v == lo && !open));
            if !ok {
                let range = match (open, hi == f64::MAX) {
                    (true, true) => format!("> {lo}"),
                    (false, true) => format!(">= {lo}"),
                    (true, false) => format!("in ({lo}, {hi}]"),
                    (false, false) => format!("in [{lo}, {hi}]"),
                };
                return Err(bad(
                    table,
                    key,
                    format!("must be finite and {range}, got {v}"),
                ));
            }
        }
        if let Some(im) = self.imitate.as_ref().filter(|im| im.student > 0.0) {
            if im.actor != ImitateActor::Clone {
                return Err(bad(
                    "[imitate]",
                    "student",
                    format!(
                        "is {} but actor = \"q\": the stored actions are the rule's, not the ones \
                         taken, which only behaviour cloning (actor = \"clone\") can learn from",
                        im.student
                    ),
                ));
            }
            if self.learn.store_applied {
                return Err(bad(
                    "[imitate]",
                    "student",
                    format!(
                        "is {} with [learn] store_applied: the stored actions are the rule's labels, \
                         not the applied actions",
                        im.student
                    ),
                ));
            }
        }
        Ok(())
    }
}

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
    frozen: Vec<Option<std::sync::Arc<crate::policy::model::TeamPolicy>>>,
    rng: ChaCha8Rng,
    /// The imitating team, its controller's parameters and its controller per environment (`imitate` in
    /// the config; the controllers are made afresh every episode from the episode's seeds, so that a run
    /// resumed at an episode boundary draws the same noise as an uninterrupted one).
    imitator: Option<Imitator>,
    /// Counters.
    pub counters: Counters,
}

fn ce(e: candle_core::Error) -> Error {
    Error::Invalid(format!("tensor error: {e}"))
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

impl Trainer {
    /// Set up a fresh run from a config file.
    pub fn new(config_path: &Path) -> Result<Self> {
        let cfg = TrainConfig::load(config_path)?;
        let base = config_path.parent().unwrap_or(Path::new("."));
        let world_path = if cfg.world.is_absolute() {
            cfg.world.clone()
        } else {
            base.join(&cfg.world)
        };
        let mut world = World::load(&world_path)?;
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
            buffers.push(if cfg.learn.n_step > 1 {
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
        // a team's policy from a model directory named in the config (field `field`): (team, dir, policy)
        let team_model = |field: &str, name: &str, dir: &PathBuf| -> Result<_> {
            let t = world
                .team_index(name)
                .ok_or_else(|| bad(field, format!("unknown team {name:?}")))?;
            let dir = if dir.is_absolute() {
                dir.clone()
            } else {
                base.join(dir)
            };
            let model = crate::policy::model::Model::load(&dir)?;
            let p = model.for_team(env, t)?;
            Ok((t, dir, p))
        };
        let mut frozen = vec![None; world.teams.len()];
        for (name, dir) in &cfg.frozen {
            let (t, _, p) = team_model("frozen", name, dir)?;
            if learners[t].is_some() {
                return Err(bad(
                    "frozen",
                    format!("team {name:?} is frozen but also learns: list the learning teams in `teams`"),
                ));
            }
            frozen[t] = Some(p);
        }
        for (name, dir) in &cfg.init {
            let (t, dir, p) = team_model("init", name, dir)?;
            let Some(l) = &mut learners[t] else {
                return Err(bad(
                    "init",
                    format!("team {name:?} does not learn: nothing to initialise"),
                ));
            };
            for (what, ours, theirs) in [
                ("actor", &l.actor.spec, &p.actor.spec),
                ("critic", &l.critic.spec, &p.critic.spec),
            ] {
                if ours != theirs {
                    return Err(bad(
                        "init",
                        format!(
                            "team {name:?}: the {what} of {} is {:?} wide, the config's is {:?}",
                            dir.display(),
                            theirs.sizes(),
                            ours.sizes()
                        ),
                    ));
                }
            }
            l.actor.copy_from(&p.actor)?;
            l.actor_target.copy_from(&p.actor)?;
            l.critic.copy_from(&p.critic)?;
            l.critic_target.copy_from(&p.critic)?;
        }
        let imitator = match &cfg.imitate {
            None => None,
            Some(im) => {
                let t = world
                    .team_index(&im.team)
                    .ok_or_else(|| bad("imitate.team", format!("unknown team {:?}", im.team)))?;
                if learners[t].is_none() {
                    return Err(bad(
                        "imitate.team",
                        format!("team {:?} does not learn: nothing to imitate with", im.team),
                    ));
                }
                let params = match &im.controller_config {
                    Some(p) => Some(crate::baseline::BaselineConfig::load(if p.is_absolute() {
                        p.clone()
                    } else {
                        base.join(p)
                    })?),
                    None => None,
                };
                let mut im = Imitator {
                    team: t,
                    actor: im.actor,
                    student: im.student,
                    name: im.controller.clone(),
                    params,
                    controllers: Vec::new(),
                };
                // the name is checked now, not at the first episode
                im.start_episode(&[cfg.seed])
                    .map_err(|e| bad("imitate.controller", e.to_string()))?;
                Some(im)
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

    /// The exploration probability at episode `k`.
    pub fn epsilon(&self, k: u64) -> f64 {
        let e = &self.cfg.explore;
        let f = if e.decay_episodes == 0 {
            1.0
        } else {
            (k as f64 / e.decay_episodes as f64).min(1.0)
        };
        e.random_start + (e.random_end - e.random_start) * f
    }

    /// Run one episode: rollouts in every environment, then the updates. Returns its log row.
    pub fn episode(&mut self) -> Result<EpisodeLog> {
        let k = self.counters.episode;
        let eps = self.epsilon(k);
        let n_envs = self.cfg.n_envs;
        let seeds: Vec<u64> = (0..n_envs as u64)
            .map(|e| {
                self.cfg
                    .seed
                    .wrapping_mul(1_000_003)
                    .wrapping_add(k * n_envs as u64 + e)
            })
            .collect();
        for (env, &s) in self.batch.envs.iter_mut().zip(&seeds) {
            env.reset(s)?;
        }
        if let Some(im) = &mut self.imitator {
            im.start_episode(&seeds)?;
        }
        let teams = self.world.teams.len();
        let steps = self.batch.envs[0].task().episode_steps();
        let d = self.batch.envs[0].obs_len();
        let mut obs: Vec<Vec<f32>> = (0..teams).map(|t| self.observe_team(t)).collect();
        let mut returns = vec![0.0f64; teams];
        let n_step = self.cfg.learn.n_step;
        let mut windows = vec![NStep::new(n_step, self.cfg.learn.gamma); teams];
        for _ in 0..steps {
            let mut acts = Vec::with_capacity(teams);
            // the rule's actions where a DAgger student acted instead (`[imitate] student`)
            let mut labels: Vec<Option<Vec<f32>>> = vec![None; teams];
            for (t, o) in obs.iter().enumerate() {
                let rows = o.len() / d.max(1);
                acts.push(match self.imitated(t)? {
                    Some(rule) => match self.student_mix(t, o, rows, &rule)? {
                        Some(taken) => {
                            labels[t] = Some(rule);
                            taken
                        }
                        None => rule,
                    },
                    None => self.act(t, o, rows, eps)?,
                });
            }
            let per_env: Vec<Vec<Vec<f32>>> = (0..n_envs)
                .map(|e| {
                    (0..teams)
                        .map(|t| {
                            let m = 2 * self.batch.envs[e].members(t).len();
                            acts[t][e * m..(e + 1) * m].to_vec()
                        })
                        .collect()
                })
                .collect();
            let infos = self.batch.step(&per_env)?;
            if self.cfg.learn.store_applied {
                for (t, a) in acts.iter_mut().enumerate() {
                    a.clear();
                    for env in &self.batch.envs {
                        env.applied_actions(t, a);
                    }
                }
            }
            for t in 0..teams {
                let next = self.observe_team(t);
                let rew: Vec<f32> = infos
                    .iter()
                    .flat_map(|i| i.rewards[t].iter().copied())
                    .collect();
                returns[t] += rew.iter().map(|&r| r as f64).sum::<f64>() / rew.len().max(1) as f64;
                if self.learners[t].is_some() {
                    let stored = labels[t].as_ref().unwrap_or(&acts[t]);
                    if n_step > 1 {
                        windows[t].push(&obs[t], stored, &rew, &next, &mut self.buffers[t]);
                    } else {
                        self.buffers[t].push(&obs[t], stored, &rew, &next);
                    }
                }
                obs[t] = next;
            }
            self.counters.env_steps += 1;
        }
        for (t, w) in windows.iter_mut().enumerate() {
            if self.learners[t].is_some() {
                w.flush(&obs[t], &mut self.buffers[t]);
            }
        }
        let mut metrics = vec![0.0; self.batch.envs[0].task().metric_names().len()];
        for env in self.batch.envs.iter_mut() {
            for (m, v) in metrics.iter_mut().zip(env.metrics()) {
                *m += v / n_envs as f64;
            }
        }
        let (critic_loss, did_update) = self.learn(self.cfg.updates_per_episode)?;
        if did_update {
            self.counters.updates += self.cfg.updates_per_episode as u64;
        }
        self.counters.episode += 1;
        self.counters.rng_word_pos = self.rng.get_word_pos();
        Ok(EpisodeLog {
            episode: k,
            epsilon: eps,
            returns,
            metrics,
            critic_loss,
        })
    }

    /// `n` updates of every learning team whose buffer holds enough transitions; the mean critic loss per
    /// team (NaN where none) and whether any team updated.
    pub fn learn(&mut self, n: usize) -> Result<(Vec<f64>, bool)> {
        let mut critic_loss = vec![f64::NAN; self.learners.len()];
        let mut b = Batch::default();
        let mut did_update = false;
        for (t, cl) in critic_loss.iter_mut().enumerate() {
            if self.learners[t].is_none()
                || self.buffers[t].len() < self.cfg.warmup.max(self.cfg.batch_size)
            {
                continue;
            }
            // the imitating team's actor clones the rule, unless it maximises Q on the rule's data
            let imitate = self
                .imitator
                .as_ref()
                .is_some_and(|im| im.team == t && im.actor == ImitateActor::Clone);
            // a DAgger student's stored actions are labels, not the actions taken: no TD for its critic
            let dagger = self
                .imitator
                .as_ref()
                .is_some_and(|im| im.team == t && im.student > 0.0);
            let mut sum = 0.0;
            for k in 0..n {
                self.buffers[t].sample(self.cfg.batch_size, &mut self.rng, &mut b);
                let l = self.learners[t]
                    .as_mut()
                    .ok_or_else(|| Error::Invalid("no learner".into()))?;
                let warming = self.counters.updates + (k as u64) < self.cfg.learn.actor_delay;
                sum += if dagger {
                    l.update_imitation_actor(&b)?
                } else if warming {
                    l.update_critic(&b)?
                } else if imitate {
                    l.update_imitation(&b)?
                } else {
                    l.update(&b)?
                }
                .critic_loss;
            }
            *cl = sum / n.max(1) as f64;
            did_update = true;
        }
        Ok((critic_loss, did_update))
    }

    /// Observations of team `t` stacked over environments, masked slots zeroed.
    fn observe_team(&mut self, t: usize) -> Vec<f32> {
        let d = self.batch.envs[0].obs_len();
        let mut all: Vec<f32> = self.batch.observe(t).concat();
        if !self.masks[t].is_empty() {
            for row in all.chunks_mut(d.max(1)) {
                for &i in &self.masks[t] {
                    row[i] = 0.0;
                }
            }
        }
        all
    }

    /// The imitated controller's actions for team `t` in every environment, plus the exploration's
    /// Gaussian noise; `None` unless `t` imitates.
    fn imitated(&mut self, t: usize) -> Result<Option<Vec<f32>>> {
        let Some(im) = &mut self.imitator else {
            return Ok(None);
        };
        if im.team != t {
            return Ok(None);
        }
        let mut all = Vec::new();
        for (env, c) in self.batch.envs.iter_mut().zip(im.controllers.iter_mut()) {
            let mut a = vec![0.0f32; 2 * env.members(t).len()];
            c.act(env, t, &mut a)?;
            all.extend(a);
        }
        let noise = self.cfg.explore.noise;
        for x in all.iter_mut() {
            *x = jitter(&mut self.rng, *x, noise);
        }
        Ok(Some(all))
    }

    /// DAgger's mix (`[imitate] student`): the actions taken by team `t`, each robot's row its own actor's
    /// (plus the exploration's Gaussian noise) with chance `student`, else the rule's (`rule`, noise
    /// included). `None` when the team does not imitate or the chance is 0, which draws no random numbers.
    fn student_mix(
        &mut self,
        t: usize,
        obs: &[f32],
        rows: usize,
        rule: &[f32],
    ) -> Result<Option<Vec<f32>>> {
        let student = match &self.imitator {
            Some(im) if im.team == t && im.student > 0.0 => im.student,
            _ => return Ok(None),
        };
        let l = self.learners[t]
            .as_ref()
            .ok_or_else(|| Error::Invalid("an imitating team without a learner".into()))?;
        let own = l.actor.forward_rows(obs, rows)?;
        let noise = self.cfg.explore.noise;
        let mut taken = rule.to_vec();
        for (row, pi) in taken.chunks_mut(2).zip(own.chunks(2)) {
            if self.rng.random::<f64>() < student {
                for (x, &p) in row.iter_mut().zip(pi) {
                    *x = jitter(&mut self.rng, p, noise);
                }
            }
        }
        Ok(Some(taken))
    }

    /// Exploring actions of team `t` for `rows` observations.
    fn act(&mut self, t: usize, obs: &[f32], rows: usize, eps: f64) -> Result<Vec<f32>> {
        let Some(l) = &self.learners[t] else {
            return match &self.frozen[t] {
                Some(p) => p.act(obs, rows),
                None => Ok(vec![0.0; 2 * rows]),
            };
        };
        let mut a = l.actor.forward_rows(obs, rows)?;
        let noise = self.cfg.explore.noise;
        for row in a.chunks_mut(2) {
            if self.rng.random::<f64>() < eps {
                for x in row.iter_mut() {
                    *x = self.rng.random_range(-1.0..=1.0);
                }
            } else {
                for x in row.iter_mut() {
                    *x = jitter(&mut self.rng, *x, noise);
                }
            }
        }
        Ok(a)
    }

    /// Write a checkpoint into `dir` atomically (a temporary directory renamed over it).
    pub fn save_checkpoint(&self, dir: &Path) -> Result<()> {
        let parent = dir.parent().unwrap_or(Path::new("."));
        create_dir(parent)?;
        let tmp = parent.join(format!(
            ".{}.tmp",
            dir.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        ));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        }
        create_dir(&tmp)?;
        for (t, name) in self.world.teams.iter().enumerate() {
            if let Some(l) = &self.learners[t] {
                let mut ts = Vec::new();
                for (prefix, net) in [
                    ("actor", &l.actor),
                    ("critic", &l.critic),
                    ("actor_target", &l.actor_target),
                    ("critic_target", &l.critic_target),
                ] {
                    for (n, x) in net.named_tensors() {
                        ts.push((format!("{prefix}.{n}"), x));
                    }
                }
                for (prefix, opt) in [("adam_actor", &l.opt_actor), ("adam_critic", &l.opt_critic)]
                {
                    for (i, (m, v)) in opt.m.iter().zip(&opt.v).enumerate() {
                        ts.push((format!("{prefix}.m.{i}"), m.clone()));
                        ts.push((format!("{prefix}.v.{i}"), v.clone()));
                    }
                    ts.push((
                        format!("{prefix}.t"),
                        Tensor::new(&[opt.t as f64], &Device::Cpu).map_err(ce)?,
                    ));
                }
                save_tensors(tmp.join(format!("learner_{name}.safetensors")), &ts)?;
                crate::io::write_atomic_with(tmp.join(format!("replay_{name}.bin")), |w| {
                    self.buffers[t].write(w)
                })?;
            }
        }
        write_atomic(
            tmp.join("counters.json"),
            serde_json::to_string_pretty(&self.counters)
                .map_err(|e| Error::Invalid(e.to_string()))?
                .as_bytes(),
        )?;
        let old = parent.join(format!(
            ".{}.old",
            dir.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        ));
        if dir.exists() {
            if old.exists() {
                std::fs::remove_dir_all(&old).map_err(|e| Error::io(&old, e))?;
            }
            std::fs::rename(dir, &old).map_err(|e| Error::io(dir, e))?;
        }
        std::fs::rename(&tmp, dir).map_err(|e| Error::io(dir, e))?;
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(|e| Error::io(&old, e))?;
        }
        Ok(())
    }

    /// Restore a checkpoint written by [`Self::save_checkpoint`] into this (freshly made) trainer.
    pub fn load_checkpoint(&mut self, dir: &Path) -> Result<()> {
        let cpath = dir.join("counters.json");
        self.counters = serde_json::from_str(&read_text(&cpath)?)
            .map_err(|e| Error::input(&cpath, "json", "counters", e.to_string()))?;
        for (t, name) in self.world.teams.clone().iter().enumerate() {
            let Some(l) = &mut self.learners[t] else {
                continue;
            };
            let p = dir.join(format!("learner_{name}.safetensors"));
            let ts = candle_core::safetensors::load(&p, &Device::Cpu)
                .map_err(|e| Error::input(&p, "safetensors", "file", e.to_string()))?;
            let pick = |prefix: &str| -> std::collections::HashMap<String, Tensor> {
                ts.iter()
                    .filter_map(|(k, v)| {
                        k.strip_prefix(&format!("{prefix}."))
                            .map(|s| (s.to_string(), v.clone()))
                    })
                    .collect()
            };
            l.actor = Mlp::from_tensors(&pick("actor"), l.actor.spec.clone(), &p)?;
            l.critic = Mlp::from_tensors(&pick("critic"), l.critic.spec.clone(), &p)?;
            l.actor_target = Mlp::from_tensors(&pick("actor_target"), l.actor.spec.clone(), &p)?;
            l.critic_target = Mlp::from_tensors(&pick("critic_target"), l.critic.spec.clone(), &p)?;
            for (prefix, opt) in [
                ("adam_actor", &mut l.opt_actor),
                ("adam_critic", &mut l.opt_critic),
            ] {
                for i in 0..opt.m.len() {
                    let get = |k: String| {
                        ts.get(&k)
                            .cloned()
                            .ok_or_else(|| Error::input(&p, "safetensors", &k, "missing"))
                    };
                    opt.m[i] = get(format!("{prefix}.m.{i}"))?;
                    opt.v[i] = get(format!("{prefix}.v.{i}"))?;
                }
                let tt = ts.get(&format!("{prefix}.t")).ok_or_else(|| {
                    Error::input(&p, "safetensors", format!("{prefix}.t"), "missing")
                })?;
                opt.t = tt
                    .to_vec1::<f64>()
                    .map_err(ce)?
                    .first()
                    .copied()
                    .unwrap_or(0.0) as u64;
            }
            let rp = dir.join(format!("replay_{name}.bin"));
            let mut f =
                std::io::BufReader::new(std::fs::File::open(&rp).map_err(|e| Error::io(&rp, e))?);
            let buf = Replay::read(&mut f, &rp)?;
            if buf.is_discounted() != (self.cfg.learn.n_step > 1) {
                return Err(Error::input(
                    &rp,
                    "replay buffer",
                    "n_step",
                    format!(
                        "holds {} transitions, the config's [learn] n_step is {}",
                        if buf.is_discounted() {
                            "n-step"
                        } else {
                            "one-step"
                        },
                        self.cfg.learn.n_step
                    ),
                ));
            }
            self.buffers[t] = buf;
        }
        self.rng.set_word_pos(self.counters.rng_word_pos);
        Ok(())
    }

    /// Write the model directory: actor and critic per learning team and `model.json`.
    pub fn save_model(&self, dir: &Path, final_metrics: serde_json::Value) -> Result<()> {
        create_dir(dir)?;
        let env = &self.batch.envs[0];
        let single = self.world.teams.len() == 1;
        let mut teams = serde_json::Map::new();
        for (t, name) in self.world.teams.iter().enumerate() {
            let (actor, critic, mask, frozen_from) = match (&self.learners[t], &self.frozen[t]) {
                (Some(l), _) => (
                    &l.actor,
                    &l.critic,
                    self.masks[t]
                        .iter()
                        .map(|&i| env.obs_layout(t).slots[i].name.clone())
                        .collect::<Vec<String>>(),
                    None,
                ),
                (None, Some(p)) => (
                    &p.actor,
                    &p.critic,
                    p.mask.clone(),
                    self.cfg.frozen.get(name).map(|d| d.display().to_string()),
                ),
                (None, None) => continue,
            };
            let (af, cf) = if single {
                (
                    "actor.safetensors".to_string(),
                    "critic.safetensors".to_string(),
                )
            } else {
                (
                    format!("actor_{name}.safetensors"),
                    format!("critic_{name}.safetensors"),
                )
            };
            actor.save(dir.join(&af))?;
            critic.save(dir.join(&cf))?;
            let mut entry = serde_json::json!({
                "actor": af, "critic": cf,
                "actor_net": actor.spec, "critic_net": critic.spec,
                "obs_layout": env.obs_layout(t), "action_layout": env.action_layout(t),
                "mask": mask,
            });
            if let Some(from) = frozen_from {
                entry["frozen_from"] = from.into();
            }
            teams.insert(name.clone(), entry);
        }
        let model = serde_json::json!({
            "format": "swarmlens-model-2",
            "modifiers": crate::task::modifiers_card(&self.world)?,
            "task": env.task().name(),
            "world": crate::io::card_path(&self.world.file),
            "world_hash": self.world.hash,
            "seed": self.cfg.seed,
            "code_commit": code_commit(),
            "train_config": self.cfg,
            "counters": self.counters,
            "teams": teams,
            "final_metrics": final_metrics,
        });
        crate::io::write_json(dir.join("model.json"), &model)
    }
}

/// The git commit this binary was built from (or "unknown").
pub fn code_commit() -> String {
    env!("SWARMLENS_COMMIT").to_string()
}

/// Run `swarmlens train`: fresh or resumed, with a progress bar, the CSV log `DIR/log.csv`, checkpoints in
/// `DIR/checkpoint/` and the model in `DIR/model/`.
pub fn run(config: &Path, out: &Path, resume: bool) -> Result<()> {
    let mut tr = Trainer::new(config)?;
    let ck = out.join("checkpoint");
    if resume && !ck.join("counters.json").exists() {
        return Err(Error::input(
            &ck,
            "checkpoint",
            "counters.json",
            "no checkpoint to resume from",
        ));
    }
    create_dir(out)?;
    let log_path = out.join("log.csv");
    let names = tr.batch.envs[0].task().metric_names();
    let mut log = String::new();
    if resume {
        tr.load_checkpoint(&ck)?;
        // keep the log rows up to the checkpoint
        if let Ok(old) = read_text(&log_path) {
            for (i, line) in old.lines().enumerate() {
                if i as u64 <= tr.counters.episode {
                    log.push_str(line);
                    log.push('\n');
                }
            }
        }
    }
    if log.is_empty() {
        log.push_str("episode,epsilon,updates,seconds");
        for t in &tr.world.teams {
            let _ = write!(log, ",return_{t},critic_loss_{t}");
        }
        for m in names {
            let _ = write!(log, ",{m}");
        }
        log.push('\n');
    }
    let total = tr.cfg.episodes;
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} episodes {msg}",
        )
        .map_err(|e| Error::Invalid(e.to_string()))?,
    );
    bar.set_position(tr.counters.episode);
    let mut last = Vec::new();
    while tr.counters.episode < total {
        let start = std::time::Instant::now();
        let row = tr.episode()?;
        tr.counters.seconds += start.elapsed().as_secs_f64();
        let _ = write!(
            log,
            "{},{:.4},{},{:.1}",
            row.episode, row.epsilon, tr.counters.updates, tr.counters.seconds
        );
        for (r, c) in row.returns.iter().zip(&row.critic_loss) {
            let _ = write!(log, ",{r:.5},{c:.6}");
        }
        for m in &row.metrics {
            let _ = write!(log, ",{m:.5}");
        }
        log.push('\n');
        bar.set_message(format!(
            "returns {:?}",
            row.returns
                .iter()
                .map(|r| (r * 100.0).round() / 100.0)
                .collect::<Vec<_>>()
        ));
        bar.inc(1);
        last = row.metrics.clone();
        if tr.cfg.snapshot_every > 0 && tr.counters.episode % tr.cfg.snapshot_every == 0 {
            let snap = out
                .join("snapshots")
                .join(format!("ep{:05}", tr.counters.episode));
            tr.save_model(&snap, metrics_json(names, &row.metrics))?;
        }
        if tr.counters.episode % tr.cfg.checkpoint_every == 0 || tr.counters.episode == total {
            write_atomic(&log_path, log.as_bytes())?;
            tr.save_checkpoint(&ck)?;
        }
    }
    bar.finish();
    write_atomic(&log_path, log.as_bytes())?;
    tr.save_model(&out.join("model"), metrics_json(names, &last))?;
    plot_log(&log_path, &out.join("learning_curve.png"))
}

/// A JSON object of named metric values.
fn metrics_json(names: &[&str], values: &[f64]) -> serde_json::Value {
    serde_json::Value::Object(
        names
            .iter()
            .zip(values)
            .map(|(k, v)| (k.to_string(), (*v).into()))
            .collect(),
    )
}

/// Write the latest checkpoint of the run in `out` as a model directory `dir` (no training).
pub fn export(config: &Path, out: &Path, dir: &Path) -> Result<()> {
    let mut tr = Trainer::new(config)?;
    tr.load_checkpoint(&out.join("checkpoint"))?;
    // keep the final metrics of a finished run's model card where there is one
    let card = out.join("model").join("model.json");
    let metrics = read_text(&card)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .map(|v| v["final_metrics"].clone())
        .filter(|m| !m.is_null());
    tr.save_model(
        dir,
        metrics.unwrap_or_else(
            || serde_json::json!({"exported_from_checkpoint_at_episode": tr.counters.episode}),
        ),
    )
}

/// Draw the learning curve of a training log (`log.csv`): each team's mean return per agent and episode,
/// smoothed over a window of 25 episodes, into `png`.
pub fn plot_log(log_csv: &Path, png: &Path) -> Result<()> {
    use crate::plot::{line_plot, LinePlot, Series};
    let text = read_text(log_csv)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| Error::input(log_csv, "csv", "header", "empty log"))?
        .split(',')
        .collect();
    let cols: Vec<(usize, String)> = header
        .iter()
        .enumerate()
        .filter_map(|(i, h)| h.strip_prefix("return_").map(|t| (i, t.to_string())))
        .collect();
    // every row as long as the header and all numbers (a NaN the training wrote is a number here)
    let rows: Vec<Vec<f64>> = lines
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(k, l)| {
            let at = format!("line {}", k + 2);
            let values: Vec<&str> = l.split(',').collect();
            if values.len() != header.len() {
                return Err(Error::input(
                    log_csv,
                    at,
                    "columns",
                    format!("{} values, the header has {}", values.len(), header.len()),
                ));
            }
            values
                .iter()
                .zip(&header)
                .map(|(v, h)| {
                    v.trim().parse::<f64>().map_err(|_| {
                        Error::input(log_csv, &at, *h, format!("{v:?} is not a number"))
                    })
                })
                .collect()
        })
        .collect::<Result<_>>()?;
    if rows.is_empty() || cols.is_empty() {
        return Err(Error::input(
            log_csv,
            "csv",
            "return_*",
            "no episodes or no return columns",
        ));
    }
    let x: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let mut plot = LinePlot::new(
        "learning curve",
        "episode",
        "mean return per agent and episode (moving mean of 25)",
    );
    for (i, team) in cols {
        let y: Vec<f64> = rows
            .iter()
            .map(|r| r.get(i).copied().unwrap_or(f64::NAN))
            .collect();
        let smooth: Vec<f64> = (0..y.len())
            .map(|k| {
                let w = &y[k.saturating_sub(24)..=k];
                w.iter().sum::<f64>() / w.len() as f64
            })
            .collect();
        plot.series.push(Series::new(team, x.clone(), smooth));
    }
    line_plot(png, &plot)
}
