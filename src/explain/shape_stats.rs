//! Statistics of a critic map against the assembly task's target shape (paper Fig. 6): its mean and top-10%
//! mean inside and outside the shape, and how far from the shape's outline its best cells lie.

use super::arm::Map;
use crate::task::{Snapshot, Task};

/// Mean and top-10% mean of a critic map inside and outside the target shape:
/// `[in_mean, out_mean, in_top10, out_top10]`.
pub fn in_out_stats(map: &Map, snap: &Snapshot) -> Option<[f64; 4]> {
    let Task::Assembly(a) = &snap.task else {
        return None;
    };
    let (mut inside, mut outside) = (Vec::new(), Vec::new());
    for (c, v) in map.centers().iter().zip(&map.values) {
        if a.shape().is_inside(*c) {
            inside.push(*v)
        } else {
            outside.push(*v)
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let top = |v: &mut Vec<f64>| {
        v.sort_by(|x, y| y.total_cmp(x));
        let n = (v.len() / 10).max(1).min(v.len().max(1));
        v.iter().take(n).sum::<f64>() / n as f64
    };
    Some([
        mean(&inside),
        mean(&outside),
        top(&mut inside),
        top(&mut outside),
    ])
}

/// Mean distance to the shape's outline of the top 10% critic cells inside the shape (assembly), in m.
pub fn top_cells_boundary_distance(map: &Map, snap: &Snapshot) -> Option<f64> {
    let Task::Assembly(a) = &snap.task else {
        return None;
    };
    let outline = a.shape().outline();
    let mut cells: Vec<([f64; 2], f64)> = map
        .centers()
        .into_iter()
        .zip(map.values.iter().copied())
        .filter(|(c, _)| a.shape().is_inside(*c))
        .collect();
    if cells.is_empty() || outline.is_empty() {
        return None;
    }
    cells.sort_by(|x, y| y.1.total_cmp(&x.1));
    let n = (cells.len() / 10).max(1);
    let seg = |p: [f64; 2], s: &[[f64; 2]; 2]| {
        let (a, b) = (s[0], s[1]);
        let d = [b[0] - a[0], b[1] - a[1]];
        let l2 = d[0] * d[0] + d[1] * d[1];
        let t = if l2 > 0.0 {
            (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        ((p[0] - a[0] - t * d[0]).powi(2) + (p[1] - a[1] - t * d[1]).powi(2)).sqrt()
    };
    Some(
        cells[..n]
            .iter()
            .map(|(c, _)| {
                outline
                    .iter()
                    .map(|s| seg(*c, s))
                    .fold(f64::INFINITY, f64::min)
            })
            .sum::<f64>()
            / n as f64,
    )
}
