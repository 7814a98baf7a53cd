//! # swarmlens
//!
//! Simulate 2D robot swarms on the Rapier physics engine, train their policies with multi-agent
//! reinforcement learning (MADDPG) on candle, and explain what the trained policies learned.
//!
//! The crate reproduces and extends *Unveiling Collective Behaviors* (the EEC framework): the shape-assembly
//! and predator-prey tasks, SHAP attributions and the Agent Response Map (ARM).
//!
//! Modules follow the flow of data:
//! - [`robot`]: a robot's physical description (`RobotSpec`) derived from a URDF file;
//! - [`world`]: arenas, populations, physics parameters and task settings from a TOML world file;
//! - [`sim`]: the Rapier world: bodies, walls, the torus seam, drives and geometric contacts.
#![warn(missing_docs)]

pub mod baseline;
pub mod bench;
pub mod cli;
pub mod control;
pub mod dynamics;
pub mod error;
pub mod eval;
pub mod explain;
pub mod io;
pub mod log;
pub mod plot;
pub mod policy;
pub mod registry;
pub mod robot;
pub mod sim;
pub mod spatial;
pub mod stats;
pub mod study;
pub mod sysid;
pub mod task;
pub mod testbed;
pub mod train;
pub mod world;

pub use error::{Error, Result};
