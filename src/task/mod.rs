//! Tasks: the paper's environments on top of the simulation, behind one API.
//!
//! An [`Env`] owns a [`Sim`] and a task ([`assembly`] or [`pursuit`]): `reset(seed)`, per-team observation
//! matrices, `step(actions per team)` returning per-agent rewards, contacts and `done`. Observations are
//! built by one function per task, from a query point, the observer's own state and a [`View`](crate::spatial::View) of the
//! world, so real robots and the explanation module's probes see the same thing; observation overrides (by
//! layout name) and Gaussian noise are environment settings applied inside that one function.
//! [`EnvBatch`] steps independent environments together on threads, each deterministic on its own seed.

pub mod assembly;
mod batch;
mod env;
pub mod layout;
pub mod migrate;
pub mod packing;
pub mod pursuit;
pub mod reward;
pub mod shape;

use crate::dynamics::DynamicsSpec;
use crate::error::{Error, Result};
use crate::sim::{Contacts, SimState};
use crate::spatial::View;
use crate::world::World;
use serde::{Deserialize, Serialize};

pub use batch::EnvBatch;
pub use env::Env;

/// The `[task]` section of a world file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum TaskSpec {
    /// Cooperative shape assembly.
    Assembly(assembly::AssemblySpec),
    /// Predator-prey pursuit-evasion.
    Pursuit(pursuit::PursuitSpec),
}

impl TaskSpec {
    /// The `[task]` table of `world`, parsed (`None`: a world without a task). An old flat key is refused
    /// with its new form named ([`migrate`]); other errors name the world file, the key and, where the
    /// table is as the file has it, the line.
    pub fn of(world: &World) -> Result<Option<TaskSpec>> {
        let Some(t) = &world.spec.task else {
            return Ok(None);
        };
        migrate::refuse_moved_keys(t, &world.file, &world.text)?;
        toml::Value::Table(t.clone())
            .try_into()
            .map(Some)
            .map_err(|e: toml::de::Error| {
                /// The file's `[task]` table read from its text, whose errors have lines.
                #[derive(Deserialize)]
                struct Section {
                    #[serde(default)]
                    #[allow(dead_code)]
                    task: Option<TaskSpec>,
                }
                match toml::from_str::<Section>(&world.text) {
                    Err(located) => crate::io::toml_error(&world.file, &world.text, &located),
                    Ok(_) => {
                        let msg = e.message().trim().to_string();
                        let key = msg
                            .split('`')
                            .nth(1)
                            .map_or("task".to_string(), str::to_string);
                        Error::input(&world.file, "task", key, msg)
                    }
                }
            })
    }

    /// The reward terms it lists.
    pub fn reward(&self) -> &[reward::TermSpec] {
        match self {
            TaskSpec::Assembly(a) => &a.reward,
            TaskSpec::Pursuit(p) => &p.reward,
        }
    }

    /// Set the episode length.
    pub fn set_episode_steps(&mut self, steps: u64) {
        match self {
            TaskSpec::Assembly(a) => a.episode_steps = steps,
            TaskSpec::Pursuit(p) => p.episode_steps = steps,
        }
    }
}

/// A world's modifiers as written: its reward terms, action filters and extra observations, and its
/// sensor models where it has any (`sensors`), for a model card (empty lists: the paper's task).
pub fn modifiers_card(world: &World) -> Result<serde_json::Value> {
    let spec = TaskSpec::of(world)?;
    let dynamics = DynamicsSpec::of(world)?;
    let observe_extra = match &spec {
        Some(TaskSpec::Assembly(a)) => a.observe_extra.clone(),
        _ => Vec::new(),
    };
    let mut card = serde_json::json!({
        "reward": spec.as_ref().map_or(&[][..], |s| s.reward()),
        "filters": dynamics.filter,
        "observe_extra": observe_extra,
    });
    if !dynamics.sensor.is_empty() {
        card["sensors"] = serde_json::to_value(&dynamics.sensor)
            .map_err(|e| crate::error::Error::Invalid(e.to_string()))?;
    }
    Ok(card)
}

/// A task bound to one environment.
#[derive(Debug, Clone)]
pub enum Task {
    /// Shape assembly.
    Assembly(Box<assembly::Assembly>),
    /// Pursuit-evasion.
    Pursuit(pursuit::Pursuit),
    /// No task (a world without a `[task]` section): no observation, no reward, contact metrics only.
    Free,
}

/// Which way metric `name` is better, where the task says so: `"higher"` for the fractions of a shape
/// filled (`coverage`, `inside`, `area_coverage`), `"lower"` for collisions and contacts and for
/// `uniformity` (a variance); `None` for the descriptive ones, whose good direction depends on the team
/// (pursuit's `catches`, `polarisation`, `milling`, `dispersion`, the nearest prey's angle and distance).
pub fn metric_better(name: &str) -> Option<&'static str> {
    match name {
        "coverage" | "inside" | "area_coverage" => Some("higher"),
        "reward_collisions" | "contacts" | "wall_contacts" | "uniformity" => Some("lower"),
        _ => None,
    }
}

/// Names of the metrics of a world without a task.
pub const FREE_METRICS: [&str; 2] = ["contacts", "wall_contacts"];

impl Task {
    /// The task's name.
    pub fn name(&self) -> &'static str {
        match self {
            Task::Assembly(_) => "assembly",
            Task::Pursuit(_) => "pursuit",
            Task::Free => "free",
        }
    }
    /// Observation length (the same for every team of a task).
    pub fn obs_len(&self) -> usize {
        match self {
            Task::Assembly(a) => a.obs_len(),
            Task::Pursuit(p) => p.obs_len(),
            Task::Free => 0,
        }
    }
    /// Names of the metrics, in the order [`Env::metrics`] gives them.
    pub fn metric_names(&self) -> &'static [&'static str] {
        match self {
            Task::Assembly(_) => &assembly::METRICS,
            Task::Pursuit(_) => &pursuit::METRICS,
            Task::Free => &FREE_METRICS,
        }
    }
    /// Steps per episode.
    pub fn episode_steps(&self) -> u64 {
        match self {
            Task::Assembly(a) => a.spec.episode_steps,
            Task::Pursuit(p) => p.spec.episode_steps,
            Task::Free => u64::MAX,
        }
    }
}

/// Observation settings applied inside the one observation function: overrides, then noise.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ObsSettings {
    /// `(pattern, value)`: every slot the pattern selects (a slot or group name, `*` wildcards) is forced to
    /// the value, e.g. `("pred*.d*", 0.0)`.
    pub overrides: Vec<(String, f32)>,
    /// Standard deviation of Gaussian noise added to every slot (0: none).
    pub noise_sigma: f64,
    /// Teams the settings apply to (empty: all).
    pub teams: Vec<String>,
}

/// A frozen copy of a running environment: enough to observe it again from any point.
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// The simulation state.
    pub state: SimState,
    /// Team of every agent.
    pub teams: Vec<usize>,
    /// Cell occupancy by the real robots (assembly).
    pub occupied: Vec<bool>,
    /// The task as it was (shape placement included).
    pub task: Task,
}

impl Snapshot {
    /// The frozen scene, for observing it again.
    pub fn scene(&self, arena: crate::world::Arena) -> Scene<'_> {
        Scene {
            task: &self.task,
            view: self.view(arena),
            occupied: &self.occupied,
        }
    }

    /// A view of the frozen agents.
    pub fn view(&self, arena: crate::world::Arena) -> View<'_> {
        View {
            arena,
            positions: &self.state.positions,
            velocities: &self.state.velocities,
            headings: &self.state.headings,
            teams: &self.teams,
        }
    }
}

/// What an observation reads: the task (shape, settings), a view of the agents and the real robots'
/// cell occupancy (assembly; empty otherwise).
#[derive(Debug, Clone, Copy)]
pub struct Scene<'a> {
    /// The task as it is (or was, for a snapshot).
    pub task: &'a Task,
    /// The agents.
    pub view: View<'a>,
    /// Cells occupied by the real robots.
    pub occupied: &'a [bool],
}

/// What one step returned.
#[derive(Debug, Clone, Default)]
pub struct StepInfo {
    /// Rewards per team, one per member in member order.
    pub rewards: Vec<Vec<f32>>,
    /// Contacts after the step.
    pub contacts: Contacts,
    /// Whether the episode reached its length.
    pub done: bool,
}

/// Reusable per-call buffers of the observation functions.
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    asm: assembly::Scratch,
}
