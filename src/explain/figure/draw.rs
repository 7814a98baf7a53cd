//! A map drawn over its snapshot: the heat map with contour lines, the agents, the predators' Voronoi
//! edges, the target shape's outline and trails.

use crate::error::Result;
use crate::explain::arm::Map;
use crate::explain::voronoi::{edges, predators};
use crate::plot::{heatmap, Extent, HeatMap, Marker, MarkerKind};
use crate::task::{Env, Snapshot, Task};

/// The agents of a snapshot as plot markers (predators as triangles; headings for unicycles).
pub fn markers(snap: &Snapshot, env: &Env) -> Vec<Marker> {
    let pred = env.team_names().iter().position(|t| t == "predator");
    (0..snap.state.positions.len())
        .map(|i| {
            let p = snap.state.positions[i];
            let heading = if matches!(snap.task, Task::Pursuit(_)) {
                Some(snap.state.headings[i])
            } else {
                None
            };
            Marker {
                kind: if Some(snap.teams[i]) == pred {
                    MarkerKind::Triangle
                } else {
                    MarkerKind::Circle
                },
                x: p[0],
                y: p[1],
                heading,
                radius_m: env.sim().agents()[i].robot.radius,
            }
        })
        .collect()
}

/// Draw `map` over the snapshot's arena as a heat map: contour lines at 4 levels, the agents, the
/// predators' Voronoi edges, the target shape's outline and `trails` (polylines; NaN points break them).
#[allow(clippy::too_many_arguments)]
pub fn draw_map(
    path: std::path::PathBuf,
    map: &Map,
    snap: &Snapshot,
    env: &Env,
    title: &str,
    label: &str,
    trails: Vec<Vec<[f64; 2]>>,
) -> Result<()> {
    let [x0, x1, y0, y1] = map.extent;
    let mut h = HeatMap::new(
        map.values.clone(),
        map.nx,
        map.ny,
        Extent::new(x0, x1, y0, y1),
    );
    h.title = title.to_string();
    h.x_label = "x (m)".into();
    h.y_label = "y (m)".into();
    h.value_label = label.into();
    let finite: Vec<f64> = map
        .values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    if let (Some(lo), Some(hi)) = (
        finite.iter().copied().reduce(f64::min),
        finite.iter().copied().reduce(f64::max),
    ) {
        if hi > lo {
            h.contour_levels = (1..5).map(|k| lo + (hi - lo) * k as f64 / 5.0).collect();
        }
    }
    h.markers = markers(snap, env);
    let preds = predators(snap, env);
    if preds.len() >= 2 {
        h.voronoi = edges(env.sim().arena(), &preds);
    }
    if let Task::Assembly(a) = &snap.task {
        h.outline = a.shape().outline();
    }
    h.trajectories = trails;
    heatmap(path, &h)
}
