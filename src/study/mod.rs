//! Studies: experiment runners built on training, evaluation and the explanations, which answer a question
//! about models rather than explain one.
//!
//! - [`ablation`]: causal ablations (paper Fig. 3c-d): retrain with observation features masked and test
//!   every model on the same seeds;
//! - [`select`]: choose a training run's snapshot on validation seeds by the shipped model's targets;
//! - [`tune_baselines`]: tune the baselines' predator avoidance on one grid for all of them;
//! - [`tune_meanshift`]: grid search of the mean-shift assembly rule's gains;
//! - [`sweep`]: a grid of training seeds x settings x worlds, each trained and evaluated, in one table.
//!
//! [`table`] writes the rows of the selection and the grid search.

pub mod ablation;
pub mod select;
pub mod sweep;
pub mod table;
pub mod tune_baselines;
pub mod tune_meanshift;
