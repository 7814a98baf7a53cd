//! Training: MADDPG runs from a config file, with checkpoints that resume bit for bit.
//!
//! `swarmlens train --config models/NAME/train.toml --out DIR [--resume]` steps `n_envs` environments
//! together, feeds every agent of a team through its team's actor in one batch, explores with Gaussian noise
//! plus random actions (a probability decaying linearly over the episodes), stores per-agent transitions,
//! and after each episode runs `updates_per_episode` updates per learning team. A CSV log gets one row per
//! episode; a checkpoint (weights, target networks, Adam moments, replay buffers, random-stream positions,
//! counters) is written atomically every `checkpoint_every` episodes, and the model directory
//! (`DIR/model/`) at the end. The config's `[[learn.extension]]` entries switch on the experimental
//! options ([`extension`]): n-step targets, a critic warm-up, stored applied actions, a behaviour-cloning
//! term, imitation of a rule-based controller, networks started from a trained model.
//!
//! The files: [`config`] (the config and its checks), [`extension`] (the extension entries), [`migrate`]
//! (configs of the old spelling), [`trainer`] (the [`Trainer`], its `impl` split by phase: set-up,
//! rollouts, updates, checkpoints, the model card), [`run`](mod@run) (the `swarmlens train` command), and the
//! algorithm's parts: [`maddpg`] (one team's learner), [`replay`] (the replay buffer), [`adam`] (the
//! optimiser).

pub mod adam;
pub mod config;
pub mod extension;
pub mod maddpg;
pub mod migrate;
pub mod replay;
pub mod run;
pub mod trainer;

pub use config::{ExploreConfig, LearnConfig, NetConfig, TrainConfig};
pub use extension::{Extension, ImitateActor};
pub use migrate::migrate_train_config;
pub use run::{
    config_changes, export, pairs, plot_log, run, run_files, run_quiet, RunOutcome, RunReport,
    CONFIG_FILE, RUN_FILES,
};
pub use trainer::card::code_commit;
pub use trainer::{Counters, EpisodeLog, Trainer};
