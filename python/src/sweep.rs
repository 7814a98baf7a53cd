//! Sweeps from another engine: the jobs of a sweep file, one job run, the table gathered
//! ([`swarmlens::study::sweep`]). The Rust side expands the grid and runs each job; `swarmlens.sweep`
//! only schedules them (on Ray).

use super::*;
use swarmlens::study::sweep::{self as sw, Sweep};

/// The sweep file at `config`, loaded and checked.
fn load(config: &str) -> PyResult<Sweep> {
    Sweep::load(std::path::Path::new(config)).py()
}

/// The jobs of the sweep file `config` in their order, each as a JSON object (`id`, `seed`,
/// `settings`, `world`) with `done`: whether it is finished in `out`.
#[pyfunction]
pub(crate) fn sweep_jobs(config: &str, out: PathBuf) -> PyResult<Vec<String>> {
    let s = load(config)?;
    s.jobs()
        .iter()
        .map(|j| {
            let mut v =
                serde_json::to_value(j).map_err(|e| invalid(format!("job {}: {e}", j.id)))?;
            v["done"] = sw::job_done(&out, j).into();
            Ok(v.to_string())
        })
        .collect()
}

/// Run the job `id` of the sweep file `config` into `out` with `threads` threads (nothing when it is
/// finished), as `swarmlens sweep --job ID` does.
#[pyfunction]
#[pyo3(signature = (config, out, id, threads=1))]
pub(crate) fn sweep_run_job(
    py: Python<'_>,
    config: &str,
    out: PathBuf,
    id: &str,
    threads: usize,
) -> PyResult<()> {
    let s = load(config)?;
    let job = s
        .jobs()
        .into_iter()
        .find(|j| j.id == id)
        .ok_or_else(|| invalid(format!("{config}: no job {id:?} in the sweep")))?;
    py.detach(|| sw::run_job(&s, &job, &out, threads))
        .map_err(|e| invalid(format!("job {id}: {}", e.one_line())))
}

/// Write the table of the sweep file `config` from the finished jobs in `out` (`results.csv`, `.json`,
/// `.md`), as `swarmlens sweep --gather`; returns the CSV's path.
#[pyfunction]
pub(crate) fn sweep_gather(py: Python<'_>, config: &str, out: PathBuf) -> PyResult<String> {
    let s = load(config)?;
    let p = py.detach(|| sw::gather(&s, &out)).py()?;
    Ok(p.display().to_string())
}

/// Run every unfinished job on the local pool (`workers` at once, `threads` each), then gather, as
/// `swarmlens sweep` does; returns the CSV's path.
#[pyfunction]
#[pyo3(signature = (config, out, workers=1, threads=1))]
pub(crate) fn sweep_run_local(
    py: Python<'_>,
    config: &str,
    out: PathBuf,
    workers: usize,
    threads: usize,
) -> PyResult<String> {
    let s = load(config)?;
    let p = py
        .detach(|| sw::run_local(&s, &out, workers, threads))
        .py()?;
    Ok(p.display().to_string())
}
