//! `NativeVecEnv`: environments of one world on a thread pool, whole numpy arrays in and out,
//! automatic resets with one seed per episode.

use super::*;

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
        check_finite(acts, "actions", w, "action")?;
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
