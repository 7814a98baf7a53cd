//! [`Env`]: one environment, a world with its simulation, task, action filters and reward terms.
//!
//! One type whose `impl` is spread by phase (as rapier's `physics_pipeline/`): set-up, reset and
//! accessors here, observing in `observe.rs`, stepping (filters, physics, the paper's reward, the terms)
//! in `step.rs`.

mod observe;
mod step;

use super::layout::{ActionLayout, ObsLayout};
use super::reward::{self, FilterTrace, RewardTerm, TermContext};
use super::{assembly, pursuit, ObsSettings, Scene, Scratch, Snapshot, Task, TaskSpec};
use crate::dynamics::{ActionFilter, Actuator, DynamicsSpec, Sensor};
use crate::error::{Error, Result};
use crate::robot::{ActionMap, Drive};
use crate::sim::{Sim, SimState};
use crate::spatial::View;
use crate::world::World;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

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
    /// The third action channel of each agent (`holonomic_velocity`'s `omega`; 0 for the others).
    spin: Vec<f64>,
    /// Whether the actions go to the simulation as they are (no action map, no actuator, no third
    /// channel): the paper's path, untouched.
    direct: bool,
    /// The drives' commands of the last step when not `direct`.
    commands: Vec<[f64; 3]>,
    /// The same before the actuators (what a robot was told; a log's command columns).
    requested: Vec<[f64; 3]>,
    /// The `[[dynamics.actuator]]` list, applied in order to the commands before every step.
    actuators: Vec<Box<dyn Actuator>>,
    /// The `[[dynamics.sensor]]` list, applied in order to every observation a controller gets.
    sensors: Vec<Box<dyn Sensor>>,
    /// Per team: its layout's robot neighbour lists ([`ObsLayout::neighbour_lists`]), for the sensors.
    neighbour_lists: Vec<Vec<Vec<std::ops::Range<usize>>>>,
    /// The `[[task.reward]]` list, folded in order after the paper's reward.
    terms: Vec<Box<dyn RewardTerm>>,
    scratch: Scratch,
    /// Robot-steps since the reset whose action (or command) was not finite and was replaced by rest.
    nonfinite: u64,
}

/// Whether `world`'s actions go to the simulation as they are given (see [`Env`]'s `direct`).
fn is_direct(world: &World, actuators: &[Box<dyn Actuator>]) -> bool {
    actuators.is_empty()
        && world
            .populations
            .iter()
            .all(|p| p.robot.action_map == ActionMap::None && p.robot.drive.channels() == 2)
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
        world.check_fits_arena()?;
        let spec = TaskSpec::of(world)?;
        let dynamics = DynamicsSpec::of(world)?;
        let terms_spec = spec
            .as_ref()
            .map(|s| s.reward().to_vec())
            .unwrap_or_default();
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
                let k = world.length_scale();
                let scaled = if k == 1.0 { s.clone() } else { s.scaled(k) };
                let max_radius = world
                    .populations
                    .iter()
                    .map(|p| p.robot.radius)
                    .fold(0.0, f64::max);
                Task::Assembly(Box::new(
                    assembly::Assembly::new(scaled, &world.file, n, world.arena().half_width())?
                        .with_robots(s, max_radius, k, world.disc_area(), &world.file)?,
                ))
            }
            Some(TaskSpec::Pursuit(s)) => {
                let mut p = pursuit::Pursuit::new(s, &world.teams, &world.file)?;
                p.length_scale = world.length_scale();
                Task::Pursuit(p)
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
            let drives: Vec<(Drive, ActionMap)> = world
                .populations
                .iter()
                .filter(|p| p.team == t)
                .map(|p| (p.robot.drive, p.robot.action_map))
                .collect();
            if drives.windows(2).any(|w| w[0] != w[1]) {
                return Err(Error::input(
                    &world.file,
                    format!("team {name}"),
                    "drive",
                    "every robot of a team must have the same drive and action map (they share a \
                     policy)",
                ));
            }
            // the layout the team's controller sees: its drive's, or the force drive its action map takes
            let seen = world
                .populations
                .iter()
                .find(|p| p.team == t)
                .map(|p| p.robot.policy_drive());
            action_layouts.push(ActionLayout::of(seen.unwrap_or(Drive::Holonomic)));
            let needs = match &task {
                Task::Pursuit(_) => Some(Drive::Unicycle),
                Task::Assembly(_) => Some(Drive::Holonomic),
                Task::Free => None,
            };
            if let (Some(need), Some(seen)) = (needs, seen) {
                if seen != need {
                    return Err(Error::input(
                        &world.file,
                        format!("team {name}"),
                        "drive",
                        format!(
                            "the {} task needs {} robots, or velocity robots whose \
                             overrides.action_map takes {} actions (this team's actions are {})",
                            task.name(),
                            need.name(),
                            need.name(),
                            seen.name()
                        ),
                    ));
                }
            }
        }
        let layouts: Vec<ObsLayout> = world
            .teams
            .iter()
            .map(|t| match &task {
                Task::Assembly(a) => a.layout(t),
                Task::Pursuit(p) => p.layout(t),
                Task::Free => ObsLayout::new("free", t),
            })
            .collect();
        let filters = dynamics.build(matches!(task, Task::Assembly(_)), &world.file)?;
        reward::check_task(
            &terms_spec,
            task.name(),
            dynamics.has("shield"),
            &world.file,
        )?;
        let terms: Vec<Box<dyn RewardTerm>> = terms_spec.iter().map(|t| t.build(n)).collect();
        let traced = filters
            .iter()
            .map(|f| terms.iter().any(|t| t.traces() == Some(f.kind())))
            .collect();
        let actuators = dynamics.build_actuators(world)?;
        let direct = is_direct(world, &actuators);
        let sensors = dynamics.build_sensors(world)?;
        let neighbour_lists = layouts.iter().map(|l| l.neighbour_lists()).collect();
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
            spin: vec![0.0; n],
            direct,
            commands: vec![[0.0; 3]; n],
            requested: vec![[0.0; 3]; n],
            actuators,
            sensors,
            neighbour_lists,
            traced,
            traces: Vec::new(),
            terms,
            scratch: Scratch::default(),
            nonfinite: 0,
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
        self.spin.fill(0.0);
        self.commands.fill([0.0; 3]);
        self.requested.fill([0.0; 3]);
        for (k, a) in self.actuators.iter_mut().enumerate() {
            a.reset(self.sim.agents(), seed, k);
        }
        for (k, s) in self.sensors.iter_mut().enumerate() {
            s.reset(self.sim.agents(), seed, k);
        }
        self.noise_rng = ChaCha8Rng::seed_from_u64(seed);
        self.noise_rng.set_stream(2);
        self.nonfinite = 0;
        self.refresh();
        Ok(())
    }

    /// Robot-steps since the reset whose action from a controller (or whose command after the filters,
    /// action maps and actuators) was NaN or infinite: each such robot rested for that step (no force,
    /// no turn, zero velocity command) instead, so the simulation never holds a non-finite value.
    pub fn nonfinite_actions(&self) -> u64 {
        self.nonfinite
    }

    /// Run the next episodes in `world`, a variant of this environment's world with the same teams and
    /// robot counts (other masses, drags, step, actuators or sensors: [`crate::dynamics::perturb`]):
    /// its `[dynamics]` lists are built afresh, the task and its reward terms kept. Takes effect at the
    /// next [`Self::reset`]. Errors name the world's file when the teams differ or a list is refused.
    pub fn set_world(&mut self, world: World) -> Result<()> {
        if world.teams != self.world.teams || world.agent_count() != self.world.agent_count() {
            return Err(Error::input(
                &world.file,
                "populations",
                "count",
                "a world for an existing environment needs its teams and robot counts",
            ));
        }
        let dynamics = DynamicsSpec::of(&world)?;
        let filters = dynamics.build(matches!(self.task, Task::Assembly(_)), &world.file)?;
        if filters.len() != self.filters.len()
            || filters
                .iter()
                .zip(&self.filters)
                .any(|(a, b)| a.kind() != b.kind())
        {
            return Err(Error::input(
                &world.file,
                "dynamics",
                "filter",
                "a world for an existing environment needs the same action filters",
            ));
        }
        self.filters = filters;
        self.actuators = dynamics.build_actuators(&world)?;
        self.direct = is_direct(&world, &self.actuators);
        self.sensors = dynamics.build_sensors(&world)?;
        self.world = world;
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
            self.each_term(|t, ctx, _| t.on_state(ctx));
        }
    }

    /// Call `f` on every reward term in list order, with the context of the current state and the
    /// rewards of the step.
    fn each_term(&mut self, mut f: impl FnMut(&mut dyn RewardTerm, &mut TermContext, &mut [f64])) {
        let view = live_view(&self.sim, &self.teams);
        let mut ctx = TermContext {
            task: &self.task,
            view: &view,
            members: &self.members,
            traces: &self.traces,
            scratch: &mut self.scratch.asm,
        };
        for t in &mut self.terms {
            f(t.as_mut(), &mut ctx, &mut self.rewards);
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
    /// Team `t`'s actions as the last [`Self::step`] applied them, one row of its layout's channels per
    /// member in member order (as `step` takes them), appended to `out`: the actions given, changed
    /// where an assembly task's reflex or shield changed them (zeros before the first step). Actuators
    /// act after this, on the drives' commands ([`Self::commands`]).
    pub fn applied_actions(&self, t: usize, out: &mut Vec<f32>) {
        let w = self.action_layouts[t].len();
        for &i in &self.members[t] {
            out.extend(self.actions[i].iter().map(|&a| a as f32));
            if w == 3 {
                out.push(self.spin[i] as f32);
            }
        }
    }
    /// Every agent's drive command of the last step, after its action map and the actuators, in the
    /// drive's action units (zeros before the first step; `None` when the actions went to the drives as
    /// they were: no action map, no actuator and no three-channel drive).
    pub fn commands(&self) -> Option<&[[f64; 3]]> {
        (!self.direct).then_some(&self.commands[..])
    }
    /// Agent `i`'s drive command of the last step before the actuators, in the drive's action units:
    /// what the robot was told, after its action map (zeros before the first step).
    pub fn requested_command(&self, i: usize) -> [f64; 3] {
        if self.direct {
            let a = self.actions[i];
            [a[0], a[1], 0.0]
        } else {
            self.requested[i]
        }
    }
    /// The command columns a log of this world has: velocity commands when every robot has the same
    /// velocity drive, none otherwise (a force drive's commands are forces).
    pub fn log_commands(&self) -> crate::log::Commands {
        use crate::log::Commands;
        use crate::robot::Drive;
        let drives: Vec<Drive> = self.sim.agents().iter().map(|a| a.robot.drive).collect();
        if drives.iter().all(|&d| d == Drive::UnicycleVelocity) {
            Commands::Unicycle
        } else if drives.iter().all(|&d| d == Drive::HolonomicVelocity) {
            Commands::Holonomic
        } else {
            Commands::None
        }
    }
    /// Agent `i`'s [`Self::requested_command`] in physical units (m/s, rad/s) for a velocity drive; zeros
    /// for a force drive.
    pub fn requested_velocity(&self, i: usize) -> [f64; 3] {
        let c = self.requested_command(i);
        match self.sim.agents()[i].robot.command_scale() {
            Some(s) => [c[0] * s[0], c[1] * s[1], c[2] * s[2]],
            None => [0.0; 3],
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
}
