//! Stage 4, the radius: the planar footprint of primitive collision shapes about the base link's origin
//! (the rules are in the [module documentation](super)).

use super::scan::Scan;
use super::tree::Tree;
use crate::error::{Error, Result};
use crate::robot::Sourced;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use std::path::Path;

/// A URDF origin as an isometry.
pub(super) fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

/// Planar distance of a point from the frame's origin.
fn planar(p: &Point3<f64>) -> f64 {
    p.x.hypot(p.y)
}

/// The largest planar distance from the origin of the circle with centre `c` spanned by `u` and `v`
/// (orthonormal in 3-D), radius `r`: sampled, then refined by golden-section search.
fn circle_extent(c: &Point3<f64>, u: &Vector3<f64>, v: &Vector3<f64>, r: f64) -> f64 {
    const SAMPLES: usize = 1440;
    let f = |t: f64| planar(&(c + r * (t.cos() * u + t.sin() * v)));
    let step = std::f64::consts::TAU / SAMPLES as f64;
    let (mut best_t, mut best) = (0.0, f(0.0));
    for k in 1..SAMPLES {
        let t = k as f64 * step;
        let d = f(t);
        if d > best {
            (best_t, best) = (t, d);
        }
    }
    let golden = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (best_t - step, best_t + step);
    for _ in 0..80 {
        let x1 = b - golden * (b - a);
        let x2 = a + golden * (b - a);
        if f(x1) < f(x2) {
            a = x1;
        } else {
            b = x2;
        }
    }
    best.max(f((a + b) / 2.0))
}

/// The planar circumscribed radius, about the frame's origin, of a primitive shape at pose `at`;
/// `None` for a mesh.
fn footprint(g: &urdf_rs::Geometry, at: &Isometry3<f64>) -> Option<f64> {
    use urdf_rs::Geometry as G;
    let centre = at * Point3::origin();
    let axis_end = |half: f64| at * Point3::new(0.0, 0.0, half);
    match g {
        G::Box { size } => {
            let (hx, hy, hz) = (size[0] / 2.0, size[1] / 2.0, size[2] / 2.0);
            let mut r: f64 = 0.0;
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    for sz in [-1.0, 1.0] {
                        r = r.max(planar(&(at * Point3::new(sx * hx, sy * hy, sz * hz))));
                    }
                }
            }
            Some(r)
        }
        G::Cylinder { radius, length } => {
            let axis = at.rotation * Vector3::z();
            if axis.x.abs() < 1e-12 && axis.y.abs() < 1e-12 {
                // Upright: both end circles project onto one circle about the centre.
                return Some(planar(&centre) + radius);
            }
            let u = at.rotation * Vector3::x();
            let v = at.rotation * Vector3::y();
            let top = circle_extent(&axis_end(length / 2.0), &u, &v, *radius);
            let bottom = circle_extent(&axis_end(-length / 2.0), &u, &v, *radius);
            Some(top.max(bottom))
        }
        G::Sphere { radius } => Some(planar(&centre) + radius),
        G::Capsule { radius, length } => {
            Some(planar(&axis_end(length / 2.0)).max(planar(&axis_end(-length / 2.0))) + radius)
        }
        G::Mesh { .. } => None,
    }
}

/// The largest footprint of `link`'s primitive collision shapes, the link at `at` in the base frame.
fn link_extent(link: &urdf_rs::Link, at: &Isometry3<f64>) -> Option<f64> {
    link.collision
        .iter()
        .filter_map(|c| footprint(&c.geometry, &(at * pose(&c.origin))))
        .reduce(f64::max)
}

/// The radius of the robot whose base link is `base`: its own primitive collision shapes
/// (`"urdf:base-collision"`), else those of every other link carried into the base frame
/// (`"urdf:links-extent"`), else missing. A derived radius that is not > 0 is an error unless the
/// extension gives the radius (`extension_radius`).
pub(super) fn radius(
    model: &urdf_rs::Robot,
    scan: &Scan,
    tree: &Tree,
    base: usize,
    extension_radius: bool,
    path: &Path,
) -> Result<Sourced<f64>> {
    let poses = tree.root_poses(model);
    let to_base = poses[base].inverse();
    let own = link_extent(&model.links[base], &Isometry3::identity());
    let radius = match own {
        Some(r) => Some((r, "urdf:base-collision")),
        None => model
            .links
            .iter()
            .enumerate()
            .filter(|&(k, _)| k != base)
            .filter_map(|(k, link)| link_extent(link, &(to_base * poses[k])))
            .reduce(f64::max)
            .map(|r| (r, "urdf:links-extent")),
    };
    match radius {
        Some((r, rule)) if r > 0.0 => Ok(Sourced::from(r, rule)),
        Some((r, rule)) if !extension_radius => Err(Error::input(
            path,
            scan.link(&model.links[base].name),
            "collision",
            format!(
                "the footprint radius derived from the collision shapes ({rule}) is {r}; it must be \
                 > 0 (or give radius in the swarmlens extension)"
            ),
        )),
        _ => Ok(Sourced::missing()),
    }
}
