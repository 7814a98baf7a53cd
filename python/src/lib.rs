//! `swarmlens._native`: the Rust side of the Python package.
//!
//! The classes here hold swarmlens's own types (an [`Env`], a batch of them on a thread pool, a [`Model`])
//! and exchange numpy arrays; the Python modules of `swarmlens/` build the PettingZoo and gymnasium
//! interfaces on them. Every error of the library arrives in Python as a `swarmlens.SwarmlensError` (a
//! `ValueError`) carrying the one line the command line prints after `error: `.

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray2, PyReadonlyArray3,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard};
use swarmlens::control::Controller;
use swarmlens::error::Error;
use swarmlens::explain::arm::{ArmOutput, ArmSpec, Map};
use swarmlens::explain::probe::{GhostWorld, ProbeState};
use swarmlens::explain::shap::{Background, Explainer, Groups, KernelConfig, Method, Players};
use swarmlens::policy::model::{Model, TeamPolicy};
use swarmlens::registry::{self, ControllerSpec};
use swarmlens::task::{Env, Task};
use swarmlens::world::World;

pyo3::create_exception!(
    _native,
    SwarmlensError,
    PyValueError,
    "An error of swarmlens: a bad world, model or argument, named as the command line names it."
);

/// A library error as a Python exception, with the command line's message.
fn py_err(e: Error) -> PyErr {
    SwarmlensError::new_err(e.one_line())
}

/// A caller's inconsistent request as a Python exception.
fn invalid(msg: impl Into<String>) -> PyErr {
    SwarmlensError::new_err(msg.into())
}

/// `Result` of the library into `PyResult`.
trait IntoPy<T> {
    fn py(self) -> PyResult<T>;
}

impl<T> IntoPy<T> for swarmlens::error::Result<T> {
    fn py(self) -> PyResult<T> {
        self.map_err(py_err)
    }
}

/// A lock that a panic elsewhere cannot poison into a second panic.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The world a run uses: `world`, else `model`'s default world; `model`'s deploy filters unless
/// `no_deploy`, then the `--set` overrides `sets`.
fn load_world(
    world: Option<PathBuf>,
    model: Option<&Model>,
    sets: &[String],
    no_deploy: bool,
) -> PyResult<World> {
    let card = model
        .map(swarmlens::policy::deploy::DeployCard::of)
        .transpose()
        .py()?;
    let deployed = swarmlens::policy::deploy::load_world_scaled(
        card.as_ref(),
        world.as_deref(),
        sets,
        no_deploy,
        false,
    )
    .py()?;
    Ok(deployed.world)
}

/// The index of team `name` in `env`, or an error listing the teams.
fn team_index(env: &Env, name: &str) -> PyResult<usize> {
    env.team_names()
        .iter()
        .position(|t| t == name)
        .ok_or_else(|| {
            invalid(format!(
                "{}: no team {name:?} (teams: {})",
                env.world().file.display(),
                env.team_names().join(", ")
            ))
        })
}

/// Refuse non-finite actions from the caller (a NaN from Python is an input error).
fn check_finite(values: &[f32], what: &str, width: usize) -> PyResult<()> {
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(invalid(format!(
            "{what}: action {} of row {} is {} (actions must be finite)",
            k % width.max(1),
            k / width.max(1),
            values[k]
        )));
    }
    Ok(())
}

/// A row-major `rows x cols` array.
fn array2<'py, T: numpy::Element>(
    py: Python<'py>,
    v: Vec<T>,
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<T>>> {
    Array2::from_shape_vec((rows, cols), v)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| invalid(format!("array shape: {e}")))
}

/// A row-major `a x b x c` array.
fn array3<'py, T: numpy::Element>(
    py: Python<'py>,
    v: Vec<T>,
    shape: (usize, usize, usize),
) -> PyResult<Bound<'py, PyArray3<T>>> {
    Array3::from_shape_vec(shape, v)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| invalid(format!("array shape: {e}")))
}

/// The indices of `teams` in `env` (every team when `None`), in team order.
fn driven_teams(env: &Env, teams: Option<&[String]>) -> PyResult<Vec<usize>> {
    match teams {
        None => Ok((0..env.team_names().len()).collect()),
        Some(names) => {
            let mut d = names
                .iter()
                .map(|n| team_index(env, n))
                .collect::<PyResult<Vec<_>>>()?;
            d.sort_unstable();
            d.dedup();
            if d.is_empty() {
                return Err(invalid("teams: at least one team to drive"));
            }
            Ok(d)
        }
    }
}

/// The controllers of the teams a caller does not drive: `None` for the caller's teams.
fn side_controllers(
    env: &Env,
    driven: &[usize],
    controllers: &str,
    model: Option<&Model>,
    seed: u64,
) -> PyResult<Vec<Option<Box<dyn Controller>>>> {
    let teams = env.team_names().len();
    if driven.len() == teams {
        return Ok((0..teams).map(|_| None).collect());
    }
    let mut spec = ControllerSpec::parse(controllers).py()?;
    // the caller's teams need no controller: `zero` stands in, never asked
    for &t in driven {
        let name = &env.team_names()[t];
        spec.per_team.retain(|(team, _)| team != name);
        spec.per_team.push((name.clone(), "zero".to_string()));
    }
    let mut built = registry::build(&spec, env, seed, model, None).py()?;
    Ok((0..teams)
        .rev()
        .map(|t| {
            let c = built.pop();
            if driven.contains(&t) {
                None
            } else {
                c
            }
        })
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect())
}

/// One environment of a world: its teams observe and act in team order, members in member order.
#[pyclass(module = "swarmlens._native")]
pub struct NativeEnv {
    inner: Mutex<Env>,
    /// Per team: its controller when the caller does not drive it.
    controllers: Mutex<Vec<Option<Box<dyn Controller>>>>,
    /// The teams the caller drives, in team order.
    driven: Vec<usize>,
}

#[pymethods]
impl NativeEnv {
    /// An environment of `world` (else `model`'s default world, under its deploy filters unless
    /// `no_deploy`), with the `--set` overrides `sets`, reset with `seed` (default: the world file's).
    /// The caller drives `teams` (default: all); the other teams act by `controllers` (a `--controller`
    /// value, `policy` taking `model`'s networks).
    #[new]
    #[pyo3(signature = (world=None, model=None, seed=None, sets=Vec::new(), no_deploy=false,
        teams=None, controllers="random".to_string()))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        world: Option<PathBuf>,
        model: Option<PathBuf>,
        seed: Option<u64>,
        sets: Vec<String>,
        no_deploy: bool,
        teams: Option<Vec<String>>,
        controllers: String,
    ) -> PyResult<Self> {
        let model = model.map(Model::load).transpose().py()?;
        if world.is_none() && model.is_none() {
            return Err(invalid("a world file or a model directory is needed"));
        }
        let world = load_world(world, model.as_ref(), &sets, no_deploy)?;
        let seed = seed.unwrap_or(world.spec.seed);
        let env = Env::new(&world, seed).py()?;
        let driven = driven_teams(&env, teams.as_deref())?;
        let controllers = side_controllers(&env, &driven, &controllers, model.as_ref(), seed)?;
        Ok(NativeEnv {
            inner: Mutex::new(env),
            controllers: Mutex::new(controllers),
            driven,
        })
    }

    /// The indices of the teams the caller drives.
    fn driven(&self) -> Vec<usize> {
        self.driven.clone()
    }

    /// Start an episode from `seed`.
    fn reset(&self, py: Python<'_>, seed: u64) -> PyResult<()> {
        py.detach(|| lock(&self.inner).reset(seed)).py()
    }

    /// The world file.
    fn world_file(&self) -> String {
        lock(&self.inner).world().file.display().to_string()
    }

    /// The world file's seed.
    fn world_seed(&self) -> u64 {
        lock(&self.inner).world().spec.seed
    }

    /// The task: `assembly`, `pursuit` or `free`.
    fn task(&self) -> &'static str {
        lock(&self.inner).task().name()
    }

    /// The team names, in team order.
    fn team_names(&self) -> Vec<String> {
        lock(&self.inner).team_names().to_vec()
    }

    /// The agent indices of team `t`'s members.
    fn members(&self, t: usize) -> PyResult<Vec<usize>> {
        let env = lock(&self.inner);
        check_team(&env, t)?;
        Ok(env.members(t).to_vec())
    }

    /// The observation length (the same for every team).
    fn obs_len(&self) -> usize {
        lock(&self.inner).obs_len()
    }

    /// Team `t`'s observation slot names, in order.
    fn obs_names(&self, t: usize) -> PyResult<Vec<String>> {
        let env = lock(&self.inner);
        check_team(&env, t)?;
        Ok(env.obs_layout(t).names())
    }

    /// Team `t`'s action channels: `(name, low, high, meaning)`.
    fn action_channels(&self, t: usize) -> PyResult<Vec<(String, f64, f64, String)>> {
        let env = lock(&self.inner);
        check_team(&env, t)?;
        Ok(env
            .action_layout(t)
            .channels
            .iter()
            .map(|c| (c.name.clone(), c.low, c.high, c.meaning.clone()))
            .collect())
    }

    /// The task's metric names, in [`Self::metrics`] order.
    fn metric_names(&self) -> Vec<&'static str> {
        lock(&self.inner).task().metric_names().to_vec()
    }

    /// Steps per episode.
    fn episode_steps(&self) -> u64 {
        lock(&self.inner).task().episode_steps()
    }

    /// Steps since the reset.
    fn step_count(&self) -> u64 {
        lock(&self.inner).sim().step_count()
    }

    /// The time step (s).
    fn dt(&self) -> f64 {
        lock(&self.inner).sim().physics().dt
    }

    /// Whether the episode reached its length.
    fn done(&self) -> bool {
        lock(&self.inner).done()
    }

    /// Team `t`'s observations, `[members, obs]` (through the world's sensor models).
    fn observe<'py>(&self, py: Python<'py>, t: usize) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (obs, rows, d) = py.detach(|| {
            let mut env = lock(&self.inner);
            check_team(&env, t)?;
            let mut obs = Vec::new();
            env.observe(t, &mut obs);
            Ok::<_, PyErr>((obs, env.members(t).len(), env.obs_len()))
        })?;
        array2(py, obs, rows, d)
    }

    /// One step: `actions[k]` is the `k`-th driven team's `[members, channels]` array (the other teams
    /// ask their controllers). Returns every team's rewards and whether the episode reached its length.
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: Vec<PyReadonlyArray2<'py, f32>>,
    ) -> PyResult<(Vec<Bound<'py, PyArray1<f32>>>, bool)> {
        let mut flat = Vec::with_capacity(actions.len());
        {
            let env = lock(&self.inner);
            if actions.len() != self.driven.len() {
                let names: Vec<&str> = self
                    .driven
                    .iter()
                    .map(|&t| env.team_names()[t].as_str())
                    .collect();
                return Err(invalid(format!(
                    "actions for {} teams, the caller drives {} ({})",
                    actions.len(),
                    names.len(),
                    names.join(", ")
                )));
            }
            for (&t, a) in self.driven.iter().zip(&actions) {
                let name = &env.team_names()[t];
                let w = env.action_layout(t).len();
                let m = env.members(t).len();
                let shape = a.shape();
                if shape != [m, w] {
                    return Err(invalid(format!(
                        "team {name}: actions of shape {shape:?}, expected [{m}, {w}] (members, channels)"
                    )));
                }
                let v = a.as_array().iter().copied().collect::<Vec<f32>>();
                check_finite(&v, &format!("team {name}"), w)?;
                flat.push(v);
            }
        }
        let info = py.detach(|| -> swarmlens::error::Result<_> {
            let mut env = lock(&self.inner);
            let mut ctls = lock(&self.controllers);
            let mut all: Vec<Vec<f32>> = Vec::with_capacity(ctls.len());
            let mut given = flat.into_iter();
            for (t, c) in ctls.iter_mut().enumerate() {
                match c {
                    Some(c) => {
                        let mut a = vec![0.0; env.action_layout(t).len() * env.members(t).len()];
                        c.act(&mut env, t, &mut a)?;
                        all.push(a);
                    }
                    None => all.push(given.next().unwrap_or_default()),
                }
            }
            let refs: Vec<&[f32]> = all.iter().map(|v| v.as_slice()).collect();
            env.step(&refs)
        });
        let info = info.py()?;
        let rewards = info
            .rewards
            .into_iter()
            .map(|r| Array1::from_vec(r).into_pyarray(py))
            .collect();
        Ok((rewards, info.done))
    }

    /// The task's metrics now, in [`Self::metric_names`] order.
    fn metrics(&self) -> Vec<f64> {
        lock(&self.inner).metrics()
    }

    /// Every agent's position `[n, 2]` (m).
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let env = lock(&self.inner);
        let p: Vec<f64> = env.sim().positions().iter().flatten().copied().collect();
        let n = env.sim().len();
        drop(env);
        array2(py, p, n, 2)
    }

    /// Every agent's velocity `[n, 2]` (m/s).
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let env = lock(&self.inner);
        let v: Vec<f64> = env.sim().velocities().iter().flatten().copied().collect();
        let n = env.sim().len();
        drop(env);
        array2(py, v, n, 2)
    }

    /// Every agent's heading (rad).
    fn headings<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let h = lock(&self.inner).sim().headings().to_vec();
        Array1::from_vec(h).into_pyarray(py)
    }

    /// The arena's half extents `[x, y]` (m): it spans `[-x, x] x [-y, y]`.
    fn half_extents(&self) -> [f64; 2] {
        lock(&self.inner).sim().arena().half_extents()
    }

    /// The current state drawn as an RGB image `[height, width, 3]`: the arena, the agents (predators as
    /// triangles) and the target shape's outline.
    #[pyo3(signature = (width=480, height=480, caption=String::new()))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        width: u32,
        height: u32,
        caption: String,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let rgb = py.detach(|| {
            let env = lock(&self.inner);
            let snap = env.snapshot();
            let outline = match &snap.task {
                Task::Assembly(a) => a.shape().outline(),
                _ => Vec::new(),
            };
            let frame = swarmlens::plot::Frame {
                caption,
                markers: swarmlens::explain::figure::draw::markers(&snap, &env),
                outline,
            };
            let [hx, hy] = env.sim().arena().half_extents();
            let extent = swarmlens::plot::Extent::new(-hx, hx, -hy, hy);
            swarmlens::plot::render_rgb(&frame, extent, (width, height))
        });
        array3(py, rgb.py()?, (height as usize, width as usize, 3))
    }
}

/// Refuse a team index the world does not have.
fn check_team(env: &Env, t: usize) -> PyResult<()> {
    if t >= env.team_names().len() {
        return Err(invalid(format!(
            "team {t} of a world of {} teams ({})",
            env.team_names().len(),
            env.team_names().join(", ")
        )));
    }
    Ok(())
}

/// One environment of a [`NativeVecEnv`] with its episode count and the controllers of the teams the
/// caller does not drive.
struct Slot {
    env: Env,
    episode: u64,
    controllers: Vec<Option<Box<dyn Controller>>>,
    actions: Vec<Vec<f32>>,
    obs: Vec<f32>,
    /// The last observations and metrics of the episode that ended at the last step (empty otherwise).
    final_obs: Vec<f32>,
    final_metrics: Vec<f64>,
}

/// What a [`NativeVecEnv`] is made of.
struct Batch {
    slots: Vec<Slot>,
    pool: rayon::ThreadPool,
    seed: u64,
    /// The driven teams, in team order.
    driven: Vec<usize>,
    /// Driven agents per environment (members of the driven teams, team by team).
    agents: usize,
    obs_len: usize,
    /// The widest driven team's action channels.
    act_width: usize,
    metric_names: Vec<&'static str>,
}

impl Batch {
    /// Seed of environment `e`'s episode `j`: every episode of the batch has its own.
    fn episode_seed(&self, e: usize, j: u64) -> u64 {
        self.seed
            .wrapping_add(j.wrapping_mul(self.slots.len() as u64))
            .wrapping_add(e as u64)
    }
}

/// Observe the driven teams of `slot` into `out` (`agents * obs_len` values).
fn observe_driven(slot: &mut Slot, driven: &[usize], out: &mut [f32]) {
    let mut at = 0;
    for &t in driven {
        slot.env.observe(t, &mut slot.obs);
        out[at..at + slot.obs.len()].copy_from_slice(&slot.obs);
        at += slot.obs.len();
    }
}

/// Environments of one world stepped together on a thread pool, exchanging whole arrays: observations
/// `[envs, agents, obs]`, actions `[envs, agents, channels]`, with automatic resets.
#[pyclass(module = "swarmlens._native")]
pub struct NativeVecEnv {
    inner: Mutex<Batch>,
}

#[pymethods]
impl NativeVecEnv {
    /// `num_envs` environments of the world on `threads` threads, driving `teams` (default: all); the
    /// other teams act by `controllers` (a `--controller` value, `policy` taking `model`'s networks).
    #[new]
    #[pyo3(signature = (world=None, num_envs=8, threads=1, seed=None, sets=Vec::new(), model=None,
        teams=None, controllers="random".to_string(), no_deploy=false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        world: Option<PathBuf>,
        num_envs: usize,
        threads: usize,
        seed: Option<u64>,
        sets: Vec<String>,
        model: Option<PathBuf>,
        teams: Option<Vec<String>>,
        controllers: String,
        no_deploy: bool,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(invalid("num_envs must be at least 1"));
        }
        let model = model.map(Model::load).transpose().py()?.map(Arc::new);
        if world.is_none() && model.is_none() {
            return Err(invalid("a world file or a model directory is needed"));
        }
        let world = load_world(world, model.as_deref(), &sets, no_deploy)?;
        let seed = seed.unwrap_or(world.spec.seed);
        let probe = Env::new(&world, seed).py()?;
        let driven = driven_teams(&probe, teams.as_deref())?;
        let agents = driven.iter().map(|&t| probe.members(t).len()).sum();
        let act_width = driven
            .iter()
            .map(|&t| probe.action_layout(t).len())
            .max()
            .unwrap_or(0);
        let obs_len = probe.obs_len();
        let metric_names = probe.task().metric_names().to_vec();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .build()
            .map_err(|e| invalid(format!("thread pool: {e}")))?;
        let mut slots = Vec::with_capacity(num_envs);
        for e in 0..num_envs {
            let s = seed.wrapping_add(e as u64);
            let env = Env::new(&world, s).py()?;
            let controllers = side_controllers(&env, &driven, &controllers, model.as_deref(), s)?;
            slots.push(Slot {
                env,
                episode: 0,
                controllers,
                actions: vec![Vec::new(); probe.team_names().len()],
                obs: Vec::new(),
                final_obs: Vec::new(),
                final_metrics: Vec::new(),
            });
        }
        Ok(NativeVecEnv {
            inner: Mutex::new(Batch {
                slots,
                pool,
                seed,
                driven,
                agents,
                obs_len,
                act_width,
                metric_names,
            }),
        })
    }

    /// `(envs, agents, obs_len, act_width)`.
    fn dims(&self) -> (usize, usize, usize, usize) {
        let b = lock(&self.inner);
        (b.slots.len(), b.agents, b.obs_len, b.act_width)
    }

    /// The driven teams' names, in order.
    fn driven_teams(&self) -> Vec<String> {
        let b = lock(&self.inner);
        let names = b.slots[0].env.team_names();
        b.driven.iter().map(|&t| names[t].clone()).collect()
    }

    /// Per driven agent: its team's index among the driven teams.
    fn agent_teams(&self) -> Vec<usize> {
        let b = lock(&self.inner);
        b.driven
            .iter()
            .enumerate()
            .flat_map(|(k, &t)| std::iter::repeat_n(k, b.slots[0].env.members(t).len()))
            .collect()
    }

    /// Per driven agent: its team's action channel count (the first that many columns of an action row
    /// are read).
    fn agent_action_widths(&self) -> Vec<usize> {
        let b = lock(&self.inner);
        let env = &b.slots[0].env;
        b.driven
            .iter()
            .flat_map(|&t| std::iter::repeat_n(env.action_layout(t).len(), env.members(t).len()))
            .collect()
    }

    /// The task's metric names.
    fn metric_names(&self) -> Vec<&'static str> {
        lock(&self.inner).metric_names.clone()
    }

    /// Steps per episode.
    fn episode_steps(&self) -> u64 {
        lock(&self.inner).slots[0].env.task().episode_steps()
    }

    /// Seed of environment `e`'s episode `j` (`seed + j * envs + e`).
    fn episode_seed(&self, e: usize, j: u64) -> u64 {
        lock(&self.inner).episode_seed(e, j)
    }

    /// Reset every environment to its first episode (with `seed`, else the batch's seed) and return the
    /// observations `[envs, agents, obs]`.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let obs = py.detach(|| -> swarmlens::error::Result<_> {
            use rayon::prelude::*;
            let mut b = lock(&self.inner);
            if let Some(s) = seed {
                b.seed = s;
            }
            let seeds: Vec<u64> = (0..b.slots.len()).map(|e| b.episode_seed(e, 0)).collect();
            let (agents, d) = (b.agents, b.obs_len);
            let mut obs = vec![0.0f32; b.slots.len() * agents * d];
            let Batch {
                slots,
                pool,
                driven,
                ..
            } = &mut *b;
            pool.install(|| {
                slots
                    .par_iter_mut()
                    .zip(obs.par_chunks_mut(agents * d))
                    .zip(seeds)
                    .try_for_each(|((slot, out), s)| {
                        slot.episode = 0;
                        slot.env.reset(s)?;
                        observe_driven(slot, driven, out);
                        Ok::<_, Error>(())
                    })
            })?;
            Ok((obs, (slots.len(), agents, d)))
        });
        let (obs, shape) = obs.py()?;
        array3(py, obs, shape)
    }

    /// One step of every environment with `actions` `[envs, agents, channels]` (a team with fewer
    /// channels than the widest reads the first ones). An environment whose episode ends is reset to its
    /// next episode. Returns `(obs, rewards [envs, agents], dones [envs], final_obs, final_metrics)`; the
    /// last two, the ended episodes' last observations and metrics, are `None` when no episode ended
    /// (their rows of environments still running are zeros).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray3<'py, f32>,
    ) -> PyResult<(
        Bound<'py, PyArray3<f32>>,
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<bool>>,
        Option<Bound<'py, PyArray3<f32>>>,
        Option<Bound<'py, PyArray2<f64>>>,
    )> {
        let (envs, agents, d, w) = self.dims();
        let shape = actions.shape();
        if shape != [envs, agents, w] {
            return Err(invalid(format!(
                "actions of shape {shape:?}, expected [{envs}, {agents}, {w}] (envs, agents, channels)"
            )));
        }
        let acts = actions.as_slice().map_err(|_| {
            invalid("actions must be a C-contiguous float32 array (numpy.ascontiguousarray)")
        })?;
        check_finite(acts, "actions", w)?;
        let result = py.detach(|| -> swarmlens::error::Result<_> {
            use rayon::prelude::*;
            let mut b = lock(&self.inner);
            let m = b.metric_names.len();
            let next_seeds: Vec<u64> = (0..envs)
                .map(|e| b.episode_seed(e, b.slots[e].episode + 1))
                .collect();
            let mut obs = vec![0.0f32; envs * agents * d];
            let mut rewards = vec![0.0f32; envs * agents];
            let mut dones = vec![false; envs];
            let Batch {
                slots,
                pool,
                driven,
                ..
            } = &mut *b;
            let driven = &*driven;
            pool.install(|| {
                slots
                    .par_iter_mut()
                    .zip(acts.par_chunks(agents * w))
                    .zip(obs.par_chunks_mut(agents * d))
                    .zip(rewards.par_chunks_mut(agents))
                    .zip(dones.par_iter_mut())
                    .zip(next_seeds)
                    .try_for_each(|(((((slot, a), o), r), done), next)| {
                        step_slot(slot, driven, a, w, r)?;
                        slot.final_obs.clear();
                        slot.final_metrics.clear();
                        if slot.env.done() {
                            *done = true;
                            let mut fo = std::mem::take(&mut slot.final_obs);
                            fo.resize(agents * d, 0.0);
                            observe_driven(slot, driven, &mut fo);
                            slot.final_obs = fo;
                            slot.final_metrics = slot.env.metrics();
                            slot.episode += 1;
                            slot.env.reset(next)?;
                        }
                        observe_driven(slot, driven, o);
                        Ok::<_, Error>(())
                    })
            })?;
            // the ended episodes' last observations and metrics, zeros for the others (only when one ended)
            let (mut final_obs, mut final_metrics) = (Vec::new(), Vec::new());
            if dones.iter().any(|&x| x) {
                final_obs = vec![0.0f32; envs * agents * d];
                final_metrics = vec![0.0f64; envs * m];
                for (e, slot) in slots.iter().enumerate() {
                    if dones[e] {
                        final_obs[e * agents * d..(e + 1) * agents * d]
                            .copy_from_slice(&slot.final_obs);
                        final_metrics[e * m..e * m + slot.final_metrics.len()]
                            .copy_from_slice(&slot.final_metrics);
                    }
                }
            }
            Ok((obs, rewards, dones, final_obs, final_metrics, m))
        });
        let (obs, rewards, dones, final_obs, final_metrics, m) = result.py()?;
        let any = dones.iter().any(|&x| x);
        let obs = array3(py, obs, (envs, agents, d))?;
        let rewards = array2(py, rewards, envs, agents)?;
        let dones = Array1::from_vec(dones).into_pyarray(py);
        let (fo, fm) = if any {
            (
                Some(array3(py, final_obs, (envs, agents, d))?),
                Some(array2(py, final_metrics, envs, m)?),
            )
        } else {
            (None, None)
        };
        Ok((obs, rewards, dones, fo, fm))
    }

    /// Every environment's metrics now, `[envs, metrics]`.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut b = lock(&self.inner);
        let m = b.metric_names.len();
        let n = b.slots.len();
        let v: Vec<f64> = b.slots.iter_mut().flat_map(|s| s.env.metrics()).collect();
        drop(b);
        array2(py, v, n, m)
    }
}

/// One step of `slot`: the driven teams' actions from `a` (`agents` rows of `w`), the others' from their
/// controllers; the driven agents' rewards into `r`.
fn step_slot(
    slot: &mut Slot,
    driven: &[usize],
    a: &[f32],
    w: usize,
    r: &mut [f32],
) -> swarmlens::error::Result<()> {
    let teams = slot.env.team_names().len();
    let mut row = 0;
    for t in 0..teams {
        let width = slot.env.action_layout(t).len();
        let members = slot.env.members(t).len();
        let buf = &mut slot.actions[t];
        buf.resize(width * members, 0.0);
        if driven.contains(&t) {
            for k in 0..members {
                buf[k * width..(k + 1) * width]
                    .copy_from_slice(&a[(row + k) * w..(row + k) * w + width]);
            }
            row += members;
        } else if let Some(c) = slot.controllers[t].as_mut() {
            c.act(&mut slot.env, t, buf)?;
        }
    }
    let refs: Vec<&[f32]> = slot.actions.iter().map(|v| v.as_slice()).collect();
    let info = slot.env.step(&refs)?;
    let mut at = 0;
    for &t in driven {
        let rt = &info.rewards[t];
        r[at..at + rt.len()].copy_from_slice(rt);
        at += rt.len();
    }
    Ok(())
}

/// A trained model: its teams' actors and critics.
#[pyclass(module = "swarmlens._native")]
pub struct NativePolicy {
    model: Model,
}

impl NativePolicy {
    /// The policy of team `team` (the model's only team when `None`).
    fn team(&self, team: Option<&str>) -> PyResult<&Arc<TeamPolicy>> {
        let names = || {
            self.model
                .teams
                .iter()
                .map(|t| t.team.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        };
        match team {
            Some(name) => self.model.team(name).ok_or_else(|| {
                invalid(format!(
                    "{}: the model has no policy for team {name:?} (it has {})",
                    self.model.dir.join("model.json").display(),
                    names()
                ))
            }),
            None if self.model.teams.len() == 1 => Ok(&self.model.teams[0]),
            None => Err(invalid(format!(
                "{}: the model has several teams ({}): say which with team=",
                self.model.dir.join("model.json").display(),
                names()
            ))),
        }
    }

    /// A checked `[n, obs]` batch of team `p`'s observations as one slice.
    fn rows(p: &TeamPolicy, obs: &PyReadonlyArray2<'_, f32>) -> PyResult<(Vec<f32>, usize)> {
        let shape = obs.shape();
        let d = p.actor.spec.input;
        if shape.len() != 2 || shape[1] != d {
            return Err(invalid(format!(
                "team {}: observations of shape {shape:?}, expected [n, {d}]",
                p.team
            )));
        }
        let v: Vec<f32> = obs.as_array().iter().copied().collect();
        if let Some(k) = v.iter().position(|x| !x.is_finite()) {
            return Err(invalid(format!(
                "team {}: observation {} of row {} is {} (observations must be finite)",
                p.team,
                k % d,
                k / d,
                v[k]
            )));
        }
        Ok((v, shape[0]))
    }
}

#[pymethods]
impl NativePolicy {
    /// Load a model directory (`model.json` and its networks).
    #[new]
    fn new(dir: PathBuf) -> PyResult<Self> {
        Ok(NativePolicy {
            model: Model::load(dir).py()?,
        })
    }

    /// The model's teams.
    fn teams(&self) -> Vec<String> {
        self.model.teams.iter().map(|t| t.team.clone()).collect()
    }

    /// The model's directory.
    fn dir(&self) -> String {
        self.model.dir.display().to_string()
    }

    /// Team `team`'s observation slot names.
    #[pyo3(signature = (team=None))]
    fn obs_names(&self, team: Option<&str>) -> PyResult<Vec<String>> {
        Ok(self.team(team)?.obs_layout.names())
    }

    /// Team `team`'s action channel names.
    #[pyo3(signature = (team=None))]
    fn action_names(&self, team: Option<&str>) -> PyResult<Vec<String>> {
        Ok(self
            .team(team)?
            .action_layout
            .channels
            .iter()
            .map(|c| c.name.clone())
            .collect())
    }

    /// The actor's actions for `[n, obs]` observations: `[n, channels]` (masked slots zeroed first, as
    /// in the simulation).
    #[pyo3(signature = (obs, team=None))]
    fn act<'py>(
        &self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f32>,
        team: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let p = self.team(team)?;
        let (v, rows) = Self::rows(p, &obs)?;
        let a = py.detach(|| p.act(&v, rows)).py()?;
        array2(py, a, rows, p.actor.spec.output)
    }

    /// The critic's value of the actor's action, `Q(o, pi(o))`, for `[n, obs]` observations: `[n]`.
    #[pyo3(signature = (obs, team=None))]
    fn value<'py>(
        &self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f32>,
        team: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let p = self.team(team)?;
        let (v, rows) = Self::rows(p, &obs)?;
        let q = py.detach(|| p.value(&v, rows)).py()?;
        Ok(Array1::from_vec(q).into_pyarray(py))
    }
}

/// The grid and the probes of an ARM of `env` now, for team `team`.
fn arm_spec(
    env: &Env,
    team: &str,
    output: ArmOutput,
    grid: (usize, usize),
    extent: Option<[f64; 4]>,
    state: &str,
    seed: u64,
) -> PyResult<(ArmSpec, Map)> {
    if grid.0 == 0 || grid.1 == 0 {
        return Err(invalid(format!("grid: {grid:?} has no cells")));
    }
    if let Some(e) = extent {
        if e.iter().any(|v| !v.is_finite()) || e[0] >= e[1] || e[2] >= e[3] {
            return Err(invalid(format!(
                "extent: {e:?} is not [xmin, xmax, ymin, ymax] with xmin < xmax, ymin < ymax"
            )));
        }
    }
    let state: ProbeState = state.parse().py()?;
    let team = team_index(env, team)?;
    let [hx, hy] = env.sim().arena().half_extents();
    let extent = extent.unwrap_or([-hx, hx, -hy, hy]);
    let spec = ArmSpec {
        grid,
        extent: Some(extent),
        team,
        output,
        state,
        seed,
    };
    let map = Map {
        values: Vec::new(),
        nx: grid.0,
        ny: grid.1,
        extent,
    };
    Ok((spec, map))
}

/// The ARM of a model's team at `env`'s current state: `output` is an action channel's name or
/// `critic`. Returns `[ny, nx]` values, row 0 at the extent's `ymin`.
#[pyfunction]
#[pyo3(signature = (env, policy, team, output, grid=(200, 200), extent=None, state="fixed", seed=0))]
#[allow(clippy::too_many_arguments)]
fn arm_policy<'py>(
    py: Python<'py>,
    env: &NativeEnv,
    policy: &NativePolicy,
    team: &str,
    output: &str,
    grid: (usize, usize),
    extent: Option<[f64; 4]>,
    state: &str,
    seed: u64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let map = py.detach(|| -> PyResult<Map> {
        let env = lock(&env.inner);
        let t = team_index(&env, team)?;
        let p = policy.model.for_team(&env, t).py()?;
        let out = if output == "critic" {
            ArmOutput::Critic
        } else {
            ArmOutput::Channel(env.action_layout(t).index(output).py()?)
        };
        let (spec, _) = arm_spec(&env, team, out, grid, extent, state, seed)?;
        let snap = env.snapshot();
        swarmlens::explain::arm::arm(&env, &snap, &p, &spec).py()
    })?;
    array2(py, map.values, map.ny, map.nx)
}

/// The ghost probes' observations of an ARM at `env`'s current state: `[ny * nx, obs]`, row-major over
/// the grid (row 0 at `ymin`), the rows a policy is given in one batch.
#[pyfunction]
#[pyo3(signature = (env, team, grid=(200, 200), extent=None, state="fixed", seed=0))]
fn arm_probes<'py>(
    py: Python<'py>,
    env: &NativeEnv,
    team: &str,
    grid: (usize, usize),
    extent: Option<[f64; 4]>,
    state: &str,
    seed: u64,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let (obs, rows, d) = py.detach(|| -> PyResult<_> {
        let env = lock(&env.inner);
        let (spec, map) = arm_spec(&env, team, ArmOutput::Channel(0), grid, extent, state, seed)?;
        let snap = env.snapshot();
        let ghost = GhostWorld::new(&env, &snap, spec.team).py()?;
        let obs = swarmlens::explain::arm::probe_observations(&env, &ghost, &map, &spec);
        Ok((obs, grid.0 * grid.1, env.obs_len()))
    })?;
    array2(py, obs, rows, d)
}

/// A Python callable from `[n, inputs]` float32 to `[n, outputs]` as a SHAP model; the first error it
/// raises is kept to be raised again as it was.
struct PyModel {
    f: Py<PyAny>,
    inputs: usize,
    error: Mutex<Option<PyErr>>,
}

impl swarmlens::explain::shap::Model for PyModel {
    fn forward_batch(&self, x: &[f32], rows: usize) -> swarmlens::error::Result<Vec<f32>> {
        Python::attach(|py| -> swarmlens::error::Result<Vec<f32>> {
            let call = || -> PyResult<Vec<f32>> {
                let arr = array2(py, x.to_vec(), rows, self.inputs)?;
                let out = self.f.call1(py, (arr,))?;
                let np = py.import("numpy")?;
                let flat = np
                    .call_method1("asarray", (out, "float32"))?
                    .call_method0("ravel")?;
                flat.extract::<Vec<f32>>()
            };
            call().map_err(|e| {
                let msg = e.to_string();
                let mut slot = lock(&self.error);
                if slot.is_none() {
                    *slot = Some(e);
                }
                Error::Invalid(format!("the policy raised: {msg}"))
            })
        })
    }
}

/// SHAP values of `rows` (`[n, inputs]`) against `background` (`[b, inputs]`) for a model's team
/// (`policy`, masked as it is run) or any callable from `[n, inputs]` to `[n, outputs]`. `groups`:
/// `(name, feature indices)` players instead of the features. Returns `(values [n, players, outputs],
/// expected [outputs], player names, standard errors or None)`.
#[pyfunction]
#[pyo3(signature = (policy, rows, background, method="permutation", team=None, groups=None,
    feature_names=None, seed=0, pairs=None, nsamples=None))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn shap<'py>(
    py: Python<'py>,
    policy: Bound<'py, PyAny>,
    rows: PyReadonlyArray2<'py, f32>,
    background: PyReadonlyArray2<'py, f32>,
    method: &str,
    team: Option<&str>,
    groups: Option<Vec<(String, Vec<usize>)>>,
    feature_names: Option<Vec<String>>,
    seed: u64,
    pairs: Option<f64>,
    nsamples: Option<usize>,
) -> PyResult<(
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray1<f64>>,
    Vec<String>,
    Option<Bound<'py, PyArray3<f64>>>,
)> {
    let (xs, bs) = (rows.shape(), background.shape());
    let d = bs[1];
    if xs[1] != d {
        return Err(invalid(format!(
            "rows have {} features, the background {d}",
            xs[1]
        )));
    }
    if bs[0] == 0 {
        return Err(invalid("background: no rows"));
    }
    let mut x: Vec<f32> = rows.as_array().iter().copied().collect();
    let mut b: Vec<f32> = background.as_array().iter().copied().collect();
    for (name, v) in [("rows", &x), ("background", &b)] {
        if let Some(k) = v.iter().position(|v| !v.is_finite()) {
            return Err(invalid(format!(
                "{name}: value {} of row {} is {} (values must be finite)",
                k % d,
                k / d,
                v[k]
            )));
        }
    }
    let mut method: Method = method.parse().py()?;
    method = method.with_seed(seed);
    match &mut method {
        Method::Permutation(c) => {
            if let Some(p) = pairs {
                c.pairs = p;
            }
        }
        Method::Kernel(c) => {
            *c = KernelConfig {
                nsamples,
                seed: c.seed,
            }
        }
        Method::Exact => {}
    }
    let native = policy.cast::<NativePolicy>().ok();
    let team_policy = match &native {
        Some(p) => {
            let tp = p.borrow().team(team)?.clone();
            if tp.actor.spec.input != d {
                return Err(invalid(format!(
                    "team {}: rows of {d} features, the actor takes {}",
                    tp.team, tp.actor.spec.input
                )));
            }
            tp.apply_mask(&mut x);
            tp.apply_mask(&mut b);
            Some(tp)
        }
        None => {
            if !policy.is_callable() {
                return Err(invalid(
                    "policy: a swarmlens.Policy or a callable from [n, obs] to [n, actions]",
                ));
            }
            None
        }
    };
    let default_names = team_policy.as_ref().map(|p| p.obs_layout.names());
    let py_model = PyModel {
        f: policy.clone().unbind(),
        inputs: d,
        error: Mutex::new(None),
    };
    let n = xs[0];
    let attribution = py.detach(|| -> swarmlens::error::Result<_> {
        let background = Background::new(b, d)?;
        let run = |ex: Explainer<'_, dyn swarmlens::explain::shap::Model>| {
            let mut ex = ex;
            if let Some(names) = feature_names.clone().or(default_names.clone()) {
                ex = ex.with_feature_names(names)?;
            }
            if let Some(g) = &groups {
                ex = ex.with_players(Players::Groups(Groups::new(g.clone())?))?;
            }
            ex.explain(&x, &method)
        };
        match &team_policy {
            Some(p) => run(Explainer::new(
                &p.actor as &dyn swarmlens::explain::shap::Model,
                &background,
            )?),
            None => run(Explainer::new(
                &py_model as &dyn swarmlens::explain::shap::Model,
                &background,
            )?),
        }
    });
    if let Some(e) = lock(&py_model.error).take() {
        return Err(e);
    }
    let a = attribution.py()?;
    let shape = (n, a.players, a.outputs);
    let values = array3(py, a.values, shape)?;
    let expected = Array1::from_vec(a.expected).into_pyarray(py);
    let std_err = a.std_err.map(|s| array3(py, s, shape)).transpose()?;
    Ok((values, expected, a.names, std_err))
}

/// The controller names a `controllers=` value may use, with what each does.
#[pyfunction]
fn controller_help() -> String {
    registry::help()
}

/// The Python module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeEnv>()?;
    m.add_class::<NativeVecEnv>()?;
    m.add_class::<NativePolicy>()?;
    m.add_function(wrap_pyfunction!(arm_policy, m)?)?;
    m.add_function(wrap_pyfunction!(arm_probes, m)?)?;
    m.add_function(wrap_pyfunction!(shap, m)?)?;
    m.add_function(wrap_pyfunction!(controller_help, m)?)?;
    m.add("SwarmlensError", m.py().get_type::<SwarmlensError>())?;
    Ok(())
}
