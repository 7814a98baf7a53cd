//! The ARM and SHAP values of a model's team or of any Python callable.

use super::*;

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
pub(crate) fn arm_policy<'py>(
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
pub(crate) fn arm_probes<'py>(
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
pub(crate) fn shap<'py>(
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
    check_finite(&x, "rows", d, "value")?;
    check_finite(&b, "background", d, "value")?;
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
