//! The replay's and the fit's figures: real against simulated paths, and the error at each horizon.

use super::{ReplayReport, WindowPath};
use crate::plot::figure::Figure;
use crate::plot::series::{LinePlot, Series};

/// Real paths (grey) and the simulated paths from the same starts (coloured, one per robot), in the
/// plane: `paths` from [`super::Replay::paths`], `horizon` their length in s, `what` the model's name.
pub fn paths_figure(paths: &[WindowPath], horizon: f64, what: &str) -> Figure {
    let mut plot = LinePlot::new(
        format!("Real and replayed paths ({horizon} s windows, {what} model)"),
        "x (m)",
        "y (m)",
    );
    let mut ids: Vec<&str> = Vec::new();
    for p in paths {
        if !ids.contains(&p.id.as_str()) {
            ids.push(&p.id);
        }
    }
    let grey = [150, 150, 150];
    for (k, p) in paths.iter().enumerate() {
        let mut real = Series::new(
            if k == 0 { "real" } else { "" },
            p.real.iter().map(|q| q[0]).collect(),
            p.real.iter().map(|q| q[1]).collect(),
        );
        real.color = Some(grey);
        plot.push(real);
    }
    for (k, p) in paths.iter().enumerate() {
        let first = paths[..k].iter().all(|q| q.id != p.id);
        let robot = ids.iter().position(|i| *i == p.id).unwrap_or(0);
        let mut sim = Series::new(
            if first {
                format!("replayed ({})", p.id)
            } else {
                String::new()
            },
            p.sim.iter().map(|q| q[0]).collect(),
            p.sim.iter().map(|q| q[1]).collect(),
        );
        sim.color = Some(crate::plot::series::TAB10[robot % crate::plot::series::TAB10.len()]);
        plot.push(sim);
    }
    Figure::Lines(plot)
}

/// The median position error (with the 90th percentile dashed as a band) against the horizon, one
/// series per report (`(name, report)`).
pub fn error_figure(reports: &[(&str, &ReplayReport)]) -> Figure {
    let mut plot = LinePlot::new(
        "Open-loop replay error",
        "horizon (s)",
        "position error at the window's end (m)",
    );
    for (name, r) in reports {
        let x: Vec<f64> = r.horizons.iter().map(|h| h.seconds).collect();
        let med: Vec<f64> = r
            .horizons
            .iter()
            .map(|h| h.median_position_error_m)
            .collect();
        let p90: Vec<f64> = r.horizons.iter().map(|h| h.p90_position_error_m).collect();
        plot.push(
            Series::new(
                format!("{name}: median (band to the 90th percentile)"),
                x,
                med.clone(),
            )
            .with_band(med, p90),
        );
    }
    Figure::Lines(plot)
}
