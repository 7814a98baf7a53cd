//! Tasks: the paper's environments on top of the simulation, behind one API.
//!
//! An [`Env`] owns a [`Sim`] and a task ([`assembly`] or [`pursuit`]): `reset(seed)`, per-team observation
//! matrices, `step(actions per team)` returning per-agent rewards, contacts and `done`. Observations are
//! built by one function per task, from a query point, the observer's own state and a [`View`](crate::spatial::View) of the
//! world, so real robots and the explanation module's probes see the same thing; observation overrides (by
//! layout name) and Gaussian noise are environment settings applied inside that one function.
//! [`EnvBatch`] steps independent environments together on threads, each deterministic on its own seed.

pub mod assembly;
pub mod layout;
pub mod migrate;
pub mod packing;
pub mod pursuit;
pub mod reward;
pub mod shape;

use crate::dynamics::{ActionFilter, DynamicsSpec, FilterContext};
use crate::error::{Error, Result};
use crate::robot::Drive;
use crate::sim::{Contacts, Sim, SimState};
use crate::world::World;
use layout::{ActionLayout, ObsLayout};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use crate::spatial::{Observer, View};
use reward::{FilterTrace, RewardTerm, TermContext};
use serde::{Deserialize, Serialize};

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

/// A world's modifiers as written: its reward terms, action filters and extra observations, for a model
/// card (empty lists: the paper's task).
pub fn modifiers_card(world: &World) -> Result<serde_json::Value> {
    let spec = TaskSpec::of(world)?;
    let dynamics = DynamicsSpec::of(world)?;
    let observe_extra = match &spec {
        Some(TaskSpec::Assembly(a)) => a.observe_extra.clone(),
        _ => Vec::new(),
    };
    Ok(serde_json::json!({
        "reward": spec.as_ref().map_or(&[][..], |s| s.reward()),
        "filters": dynamics.filter,
        "observe_extra": observe_extra,
    }))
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

/// One environment: a world, its simulation and its task.
pub struct Env {
    world: World,
    sim: Sim,
    task: Task,
    teams: Vec<usize>,
    members: Vec<Vec<usize>>,
    layouts: Vec<ObsLayout>,
    action_layouts: Vec<ActionLayout>,
    settings: ObsSettings,
    overrides: Vec<Vec<(usize, f32)>>,
    noise_rng: ChaCha8Rng,
    actions: Vec<[f64; 2]>,
    rewards: Vec<f64>,
    /// The `[[dynamics.filter]]` list, applied in order before every step.
    filters: Vec<Box<dyn ActionFilter>>,
    /// Per filter: whether a reward term reads its input and output (then kept in `traces`).
    traced: Vec<bool>,
    /// The traced filters' actions of the last step.
    traces: Vec<FilterTrace>,
    /// The `[[task.reward]]` list, folded in order after the paper's reward.
    terms: Vec<Box<dyn RewardTerm>>,
    scratch: Scratch,
}

/// A view of `sim`'s agents (a free function, so that it can borrow beside a mutable task).
fn live_view<'a>(sim: &'a Sim, teams: &'a [usize]) -> View<'a> {
    View {
        arena: sim.arena(),
        positions: sim.positions(),
        velocities: sim.velocities(),
        headings: sim.headings(),
        teams,
    }
}

impl Env {
    /// An environment of `world`, reset with `seed` (a world without a `[task]` section gets [`Task::Free`]).
    pub fn new(world: &World, seed: u64) -> Result<Env> {
        let n: usize = world.agent_count();
        let spec = TaskSpec::of(world)?;
        let dynamics = DynamicsSpec::of(world)?;
        let terms_spec = spec.as_ref().map(|s| s.reward().to_vec()).unwrap_or_default();
        let task = match spec {
            None => Task::Free,
            Some(TaskSpec::Assembly(s)) => {
                if world.arena().is_torus() {
                    return Err(Error::input(
                        &world.file,
                        "arena",
                        "kind",
                        "shape assembly needs a walled arena",
                    ));
                }
                Task::Assembly(Box::new(assembly::Assembly::new(
                    s,
                    &world.file,
                    n,
                    world.arena().half_width(),
                )?))
            }
            Some(TaskSpec::Pursuit(s)) => {
                Task::Pursuit(pursuit::Pursuit::new(s, &world.teams, &world.file)?)
            }
        };
        let mut teams = Vec::with_capacity(n);
        for p in &world.populations {
            teams.extend(std::iter::repeat_n(p.team, p.spec.count));
        }
        let members: Vec<Vec<usize>> = (0..world.teams.len())
            .map(|t| (0..n).filter(|&i| teams[i] == t).collect())
            .collect();
        let mut action_layouts = Vec::new();
        for (t, name) in world.teams.iter().enumerate() {
            let drives: Vec<Drive> = world
                .populations
                .iter()
                .filter(|p| p.team == t)
                .map(|p| p.robot.drive)
                .collect();
            if drives.windows(2).any(|w| w[0] != w[1]) {
                return Err(Error::input(
                    &world.file,
                    format!("team {name}"),
                    "drive",
                    "every robot of a team must have the same drive (they share a policy)",
                ));
            }
            action_layouts.push(match drives.first() {
                Some(Drive::Unicycle) => ActionLayout::unicycle(),
                _ => ActionLayout::holonomic(),
            });
            match (&task, drives.first()) {
                (Task::Pursuit(_), Some(Drive::Holonomic))
                | (Task::Assembly(_), Some(Drive::Unicycle)) => {
                    return Err(Error::input(
                        &world.file,
                        format!("team {name}"),
                        "drive",
                        format!(
                            "the {} task needs {} robots",
                            task.name(),
                            if matches!(task, Task::Pursuit(_)) {
                                "unicycle"
                            } else {
                                "holonomic"
                            }
                        ),
                    ));
                }
                _ => {}
            }
        }
        let layouts = world
            .teams
            .iter()
            .map(|t| match &task {
                Task::Assembly(a) => a.layout(t),
                Task::Pursuit(p) => p.layout(t),
                Task::Free => ObsLayout::new("free", t),
            })
            .collect();
        let filters = dynamics.build(matches!(task, Task::Assembly(_)), &world.file)?;
        reward::check_task(&terms_spec, task.name(), dynamics.has("shield"), &world.file)?;
        let terms: Vec<Box<dyn RewardTerm>> = terms_spec.iter().map(|t| t.build(n)).collect();
        let traced = filters
            .iter()
            .map(|f| terms.iter().any(|t| t.traces() == Some(f.kind())))
            .collect();
        let sim = Sim::new(world, seed)?;
        let mut env = Env {
            world: world.clone(),
            sim,
            task,
            teams,
            members,
            layouts,
            action_layouts,
            settings: ObsSettings::default(),
            overrides: vec![Vec::new(); world.teams.len()],
            noise_rng: ChaCha8Rng::seed_from_u64(seed),
            actions: vec![[0.0; 2]; n],
            rewards: vec![0.0; n],
            filters,
            traced,
            traces: Vec::new(),
            terms,
            scratch: Scratch::default(),
        };
        env.reset(seed)?;
        Ok(env)
    }

    /// Start a new episode: robots respawned, the shape redrawn when randomised, all from `seed`.
    pub fn reset(&mut self, seed: u64) -> Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(3);
        if let Task::Assembly(a) = &mut self.task {
            a.reset(&mut rng)?;
        }
        self.sim = Sim::new(&self.world, seed)?;
        // the last episode's actions are not this one's (`applied_actions` reads zeros until the first step)
        self.actions.fill([0.0; 2]);
        self.noise_rng = ChaCha8Rng::seed_from_u64(seed);
        self.noise_rng.set_stream(2);
        self.refresh();
        Ok(())
    }

    /// Replace the simulation state (e.g. to replay a snapshot); the task keeps its shape.
    pub fn set_state(&mut self, state: SimState) -> Result<()> {
        self.sim = Sim::from_state(&self.world, state)?;
        self.refresh();
        Ok(())
    }

    fn refresh(&mut self) {
        if let Task::Assembly(a) = &mut self.task {
            a.update_occupancy(self.sim.positions());
        }
        if !self.terms.is_empty() {
            let view = live_view(&self.sim, &self.teams);
            let mut ctx = TermContext {
                task: &self.task,
                view: &view,
                members: &self.members,
                traces: &self.traces,
                scratch: &mut self.scratch.asm,
            };
            for t in &mut self.terms {
                t.on_state(&mut ctx);
            }
        }
    }

    /// Add a velocity change of `dv` m/s in a random direction (from `rng`) to every member of team `t`
    /// (the impulse of the explanation's condition (f)); speeds stay within the robots' caps.
    pub fn kick(&mut self, t: usize, dv: f64, rng: &mut impl Rng) -> Result<()> {
        let mut state = self.sim.state().clone();
        for &i in &self.members[t] {
            let a: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let cap = self.sim.agents()[i].robot.max_speed;
            let v = &mut state.velocities[i];
            v[0] = (v[0] + dv * a.cos()).clamp(-cap, cap);
            v[1] = (v[1] + dv * a.sin()).clamp(-cap, cap);
        }
        self.set_state(state)
    }

    /// Set the observation settings (overrides by layout name, noise); errors name an unknown pattern.
    pub fn set_obs_settings(&mut self, s: ObsSettings) -> Result<()> {
        let mut ov = vec![Vec::new(); self.layouts.len()];
        for (t, l) in self.layouts.iter().enumerate() {
            if !s.teams.is_empty() && !s.teams.contains(&self.world.teams[t]) {
                continue;
            }
            for (pat, v) in &s.overrides {
                for i in l.select(pat)? {
                    ov[t].push((i, *v));
                }
            }
        }
        if !(s.noise_sigma.is_finite() && s.noise_sigma >= 0.0) {
            return Err(Error::input(
                "observation settings",
                "noise",
                "noise_sigma",
                format!("must be finite and >= 0, got {}", s.noise_sigma),
            ));
        }
        self.overrides = ov;
        self.settings = s;
        Ok(())
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }
    /// The simulation.
    pub fn sim(&self) -> &Sim {
        &self.sim
    }
    /// The task.
    pub fn task(&self) -> &Task {
        &self.task
    }
    /// Team names.
    pub fn team_names(&self) -> &[String] {
        &self.world.teams
    }
    /// Agent indices of team `t`.
    pub fn members(&self, t: usize) -> &[usize] {
        &self.members[t]
    }
    /// Team `t`'s actions as the last [`Self::step`] applied them, two per member in member order (as
    /// `step` takes them), appended to `out`: the actions given, changed where an assembly task's reflex
    /// or shield changed them (zeros before the first step).
    pub fn applied_actions(&self, t: usize, out: &mut Vec<f32>) {
        for &i in &self.members[t] {
            out.extend(self.actions[i].iter().map(|&a| a as f32));
        }
    }
    /// Team of every agent.
    pub fn agent_teams(&self) -> &[usize] {
        &self.teams
    }
    /// The observation layout of team `t`.
    pub fn obs_layout(&self, t: usize) -> &ObsLayout {
        &self.layouts[t]
    }
    /// The action layout of team `t`.
    pub fn action_layout(&self, t: usize) -> &ActionLayout {
        &self.action_layouts[t]
    }
    /// Observation length.
    pub fn obs_len(&self) -> usize {
        self.task.obs_len()
    }
    /// Whether the episode reached its length.
    pub fn done(&self) -> bool {
        self.sim.step_count() >= self.task.episode_steps()
    }

    /// A view of the live agents.
    pub fn view(&self) -> View<'_> {
        live_view(&self.sim, &self.teams)
    }

    /// The live scene (task, agents, occupancy).
    pub fn scene(&self) -> Scene<'_> {
        let occupied: &[bool] = match &self.task {
            Task::Assembly(a) => a.occupied(),
            Task::Pursuit(_) | Task::Free => &[],
        };
        Scene {
            task: &self.task,
            view: self.view(),
            occupied,
        }
    }

    /// A frozen copy of the current state.
    pub fn snapshot(&self) -> Snapshot {
        let occupied = match &self.task {
            Task::Assembly(a) => a.occupied().to_vec(),
            Task::Pursuit(_) | Task::Free => Vec::new(),
        };
        Snapshot {
            state: self.sim.state().clone(),
            teams: self.teams.clone(),
            occupied,
            task: self.task.clone(),
        }
    }

    /// The one observation function: what `o` sees of the scene, with this environment's overrides
    /// and noise (drawn from `rng`) applied. Real robots and probes both come through here.
    pub fn observe_with(
        &self,
        scene: &Scene,
        o: &Observer,
        rng: &mut impl Rng,
        scratch: &mut Scratch,
        out: &mut [f32],
    ) {
        match scene.task {
            Task::Assembly(a) => a.observe(&scene.view, o, scene.occupied, &mut scratch.asm, out),
            Task::Pursuit(p) => p.observe(&scene.view, o, &mut scratch.asm.neighbours, out),
            Task::Free => {}
        }
        for &(i, v) in &self.overrides[o.team] {
            out[i] = v;
        }
        let applies = self.settings.teams.is_empty()
            || self.settings.teams.contains(&self.world.teams[o.team]);
        if self.settings.noise_sigma > 0.0 && applies {
            let s = self.settings.noise_sigma;
            for x in out.iter_mut() {
                let g: f64 = rng.sample(rand_distr::StandardNormal);
                *x += (s * g) as f32;
            }
        }
    }

    /// Observations of team `t`, one row of [`Self::obs_len`] per member, into `out` (resized).
    pub fn observe(&mut self, t: usize, out: &mut Vec<f32>) {
        let d = self.obs_len();
        out.clear();
        out.resize(self.members[t].len() * d, 0.0);
        let mut rng = std::mem::replace(&mut self.noise_rng, ChaCha8Rng::seed_from_u64(0));
        let mut scratch = std::mem::take(&mut self.scratch);
        {
            let scene = self.scene();
            for (row, &i) in self.members[t].iter().enumerate() {
                let o = scene.view.observer(i);
                self.observe_with(
                    &scene,
                    &o,
                    &mut rng,
                    &mut scratch,
                    &mut out[row * d..(row + 1) * d],
                );
            }
        }
        self.scratch = scratch;
        self.noise_rng = rng;
    }

    /// Advance one step. `actions[t]` holds team `t`'s actions, two per member in member order
    /// (see [`Self::action_layout`]).
    pub fn step(&mut self, actions: &[&[f32]]) -> Result<StepInfo> {
        if actions.len() != self.members.len() {
            return Err(Error::Invalid(format!(
                "actions for {} teams, the world has {}",
                actions.len(),
                self.members.len()
            )));
        }
        for (t, a) in actions.iter().enumerate() {
            if a.len() != 2 * self.members[t].len() {
                return Err(Error::Invalid(format!(
                    "team {}: {} action values for {} members (2 each)",
                    self.world.teams[t],
                    a.len(),
                    self.members[t].len()
                )));
            }
            for (k, &i) in self.members[t].iter().enumerate() {
                self.actions[i] = [a[2 * k] as f64, a[2 * k + 1] as f64];
            }
        }
        self.traces.clear();
        // the length scale of this episode's shape (a randomised shape changes it at every reset)
        let spacing = match &self.task {
            Task::Assembly(a) => a.r_avoid(),
            Task::Pursuit(_) | Task::Free => 0.0,
        };
        let ctx = FilterContext {
            sim: &self.sim,
            teams: &self.teams,
            spacing,
        };
        for (f, &traced) in self.filters.iter_mut().zip(&self.traced) {
            let input = traced.then(|| self.actions.clone());
            f.apply(&ctx, &mut self.actions);
            if let Some(input) = input {
                self.traces.push(FilterTrace {
                    kind: f.kind(),
                    input,
                    output: self.actions.clone(),
                });
            }
        }
        let contacts = self.sim.step(&self.actions)?.clone();
        for t in &mut self.terms {
            t.before_step();
        }
        self.refresh();
        // the paper's reward, then the world's terms in list order
        self.rewards.fill(0.0);
        let view = live_view(&self.sim, &self.teams);
        match &self.task {
            Task::Pursuit(p) => p.rewards(&self.teams, &self.actions, &contacts, &mut self.rewards),
            Task::Assembly(a) => {
                for (i, r) in self.rewards.iter_mut().enumerate() {
                    *r = a.reward(&view, &view.observer(i), a.occupied(), &mut self.scratch.asm);
                }
            }
            Task::Free => {}
        }
        let mut ctx = TermContext {
            task: &self.task,
            view: &view,
            members: &self.members,
            traces: &self.traces,
            scratch: &mut self.scratch.asm,
        };
        for t in &mut self.terms {
            t.fold(&mut ctx, &mut self.rewards);
        }
        let rewards = self
            .members
            .iter()
            .map(|m| m.iter().map(|&i| self.rewards[i] as f32).collect())
            .collect();
        Ok(StepInfo {
            rewards,
            contacts,
            done: self.done(),
        })
    }

    /// The task's metrics for the current state, in [`Task::metric_names`] order.
    pub fn metrics(&mut self) -> Vec<f64> {
        let mut out = Vec::new();
        let contacts = self.sim.contacts().clone();
        let view = self.view();
        match &self.task {
            Task::Assembly(a) => a.metrics(&view, &contacts, &mut out),
            Task::Pursuit(p) => p.metrics(&view, &contacts, &mut Vec::new(), &mut out),
            Task::Free => {
                out.extend_from_slice(&[contacts.pairs.len() as f64, contacts.walls.len() as f64])
            }
        }
        out
    }
}

/// Independent environments stepped together on a thread pool, each deterministic on its own seed.
pub struct EnvBatch {
    /// The environments.
    pub envs: Vec<Env>,
    pool: rayon::ThreadPool,
}

impl EnvBatch {
    /// `count` environments of `world` with seeds `seed, seed + 1, …`, on `threads` threads.
    pub fn new(world: &World, count: usize, seed: u64, threads: usize) -> Result<EnvBatch> {
        let envs = (0..count)
            .map(|k| Env::new(world, seed + k as u64))
            .collect::<Result<Vec<_>>>()?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .build()
            .map_err(|e| Error::Invalid(format!("thread pool: {e}")))?;
        Ok(EnvBatch { envs, pool })
    }

    /// Step every environment: `actions[e][t]` are environment `e`'s team-`t` actions.
    pub fn step(&mut self, actions: &[Vec<Vec<f32>>]) -> Result<Vec<StepInfo>> {
        use rayon::prelude::*;
        if actions.len() != self.envs.len() {
            return Err(Error::Invalid(format!(
                "actions for {} environments, the batch has {}",
                actions.len(),
                self.envs.len()
            )));
        }
        let envs = &mut self.envs;
        self.pool.install(|| {
            envs.par_iter_mut()
                .zip(actions.par_iter())
                .map(|(env, a)| {
                    let refs: Vec<&[f32]> = a.iter().map(|v| v.as_slice()).collect();
                    env.step(&refs)
                })
                .collect()
        })
    }

    /// Observations of team `t` in every environment.
    pub fn observe(&mut self, t: usize) -> Vec<Vec<f32>> {
        use rayon::prelude::*;
        let envs = &mut self.envs;
        self.pool.install(|| {
            envs.par_iter_mut()
                .map(|env| {
                    let mut o = Vec::new();
                    env.observe(t, &mut o);
                    o
                })
                .collect()
        })
    }
}
