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

mod env;
mod explain;
mod policy;
mod sweep;
mod vector;

pub use env::NativeEnv;
pub use policy::NativePolicy;
pub use vector::NativeVecEnv;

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

/// Refuse non-finite values from the caller, `width` to a row (a NaN from Python is an input error):
/// the error names `what`, the `noun` (action, observation, value), its column and its row.
fn check_finite(values: &[f32], what: &str, width: usize, noun: &str) -> PyResult<()> {
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(invalid(format!(
            "{what}: {noun} {} of row {} is {} ({noun}s must be finite)",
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
    m.add_function(wrap_pyfunction!(explain::arm_policy, m)?)?;
    m.add_function(wrap_pyfunction!(explain::arm_probes, m)?)?;
    m.add_function(wrap_pyfunction!(explain::shap, m)?)?;
    m.add_function(wrap_pyfunction!(controller_help, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_jobs, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_run_job, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_gather, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_run_local, m)?)?;
    m.add("SwarmlensError", m.py().get_type::<SwarmlensError>())?;
    Ok(())
}
