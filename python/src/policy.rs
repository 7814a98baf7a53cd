//! `NativePolicy`: a model directory's actors and critics.

use super::*;

/// A trained model: its teams' actors and critics.
#[pyclass(module = "swarmlens._native")]
pub struct NativePolicy {
    pub(crate) model: Model,
}

impl NativePolicy {
    /// The policy of team `team` (the model's only team when `None`).
    pub(crate) fn team(&self, team: Option<&str>) -> PyResult<&Arc<TeamPolicy>> {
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
        check_finite(&v, &format!("team {}", p.team), d, "observation")?;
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
