//! `NativeEnv`: one environment, the teams the caller drives stepped by its actions, the others by
//! their controllers.

use super::*;

/// One environment of a world: its teams observe and act in team order, members in member order.
#[pyclass(module = "swarmlens._native")]
pub struct NativeEnv {
    pub(crate) inner: Mutex<Env>,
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
                check_finite(&v, &format!("team {name}"), w, "action")?;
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
