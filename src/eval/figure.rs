//! Fig. 2e-f: the predators' relative orientation and distance to their nearest prey over time, the mean
//! and 95% band over the episodes of an evaluation.

use super::{summary::band, EvalOptions, Rollouts};
use crate::error::Result;
use crate::plot::{line_plot, LinePlot, Series};
use std::path::Path;

/// The figures drawn, where the task has their metric: `(metric, file, axis label)`.
pub const NEAREST_PREY_FIGURES: [(&str, &str, &str); 2] = [
    (
        "nearest_prey_angle",
        "fig2e_relative_orientation.png",
        "angle to the nearest prey's heading (rad)",
    ),
    (
        "nearest_prey_distance",
        "fig2f_relative_distance.png",
        "distance to the nearest prey (m)",
    ),
];

/// Draw Fig. 2e-f into `out` for the metrics of [`NEAREST_PREY_FIGURES`] the task has (none for assembly).
pub fn nearest_prey(out: &Path, o: &EvalOptions, r: &Rollouts) -> Result<()> {
    for (metric, file, label) in NEAREST_PREY_FIGURES {
        if let Some(m) = r.metrics.iter().position(|n| n == metric) {
            let (mu, lo, hi) = band(r, m);
            let mut plot = LinePlot::new(
                format!("{metric} ({} episodes, 95% band)", o.episodes),
                "step (t = 0.1 s per step)",
                label,
            );
            plot.series.push(
                Series::new(
                    o.controller.clone(),
                    (0..r.rows()).map(|s| s as f64).collect(),
                    mu,
                )
                .with_band(lo, hi),
            );
            line_plot(out.join(file), &plot)?;
        }
    }
    Ok(())
}
