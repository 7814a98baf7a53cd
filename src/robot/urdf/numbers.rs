//! Stage 3 of loading a URDF file: every number of the standard model is finite, and the sizes, masses
//! and limits that cannot be negative are not.

use super::scan::Scan;
use crate::error::{Error, Result};
use std::path::Path;

/// Checks numbers, naming the file and the context.
struct Numbers<'a> {
    path: &'a Path,
    context: String,
}

impl Numbers<'_> {
    fn finite(&self, field: &str, v: f64) -> Result<()> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(Error::input(
                self.path,
                &self.context,
                field,
                format!("must be a finite number, got {v}"),
            ))
        }
    }

    fn non_negative(&self, field: &str, v: f64) -> Result<()> {
        self.finite(field, v)?;
        if v >= 0.0 {
            Ok(())
        } else {
            Err(Error::input(
                self.path,
                &self.context,
                field,
                format!("must be >= 0, got {v}"),
            ))
        }
    }

    fn finite_all(&self, field: &str, v: &[f64]) -> Result<()> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(Error::input(
                self.path,
                &self.context,
                field,
                format!("must be finite numbers, got {v:?}"),
            ))
        }
    }

    fn pose(&self, field: &str, pose: &urdf_rs::Pose) -> Result<()> {
        self.finite_all(&format!("{field}origin.xyz"), &pose.xyz[..])?;
        self.finite_all(&format!("{field}origin.rpy"), &pose.rpy[..])
    }

    fn geometry(&self, field: &str, g: &urdf_rs::Geometry) -> Result<()> {
        use urdf_rs::Geometry as G;
        match g {
            G::Box { size } => {
                for (k, v) in size.iter().enumerate() {
                    self.non_negative(&format!("{field}.box.size[{k}]"), *v)?;
                }
                Ok(())
            }
            G::Cylinder { radius, length } => {
                self.non_negative(&format!("{field}.cylinder.radius"), *radius)?;
                self.non_negative(&format!("{field}.cylinder.length"), *length)
            }
            G::Capsule { radius, length } => {
                self.non_negative(&format!("{field}.capsule.radius"), *radius)?;
                self.non_negative(&format!("{field}.capsule.length"), *length)
            }
            G::Sphere { radius } => self.non_negative(&format!("{field}.sphere.radius"), *radius),
            G::Mesh { scale, .. } => match scale {
                Some(s) => self.finite_all(&format!("{field}.mesh.scale"), &s[..]),
                None => Ok(()),
            },
        }
    }

    fn material(&self, field: &str, m: &urdf_rs::Material) -> Result<()> {
        match &m.color {
            Some(c) => self.finite_all(&format!("{field}.color.rgba"), &c.rgba[..]),
            None => Ok(()),
        }
    }
}

/// Check every number of the model.
pub(super) fn check_numbers(model: &urdf_rs::Robot, scan: &Scan, path: &Path) -> Result<()> {
    for link in &model.links {
        let n = Numbers {
            path,
            context: scan.link(&link.name),
        };
        let inertial = &link.inertial;
        n.pose("inertial.", &inertial.origin)?;
        n.non_negative("inertial.mass", inertial.mass.value)?;
        let i = &inertial.inertia;
        for (name, v) in [
            ("ixx", i.ixx),
            ("ixy", i.ixy),
            ("ixz", i.ixz),
            ("iyy", i.iyy),
            ("iyz", i.iyz),
            ("izz", i.izz),
        ] {
            n.finite(&format!("inertial.inertia.{name}"), v)?;
        }
        for (k, v) in link.visual.iter().enumerate() {
            n.pose(&format!("visual[{k}]."), &v.origin)?;
            n.geometry(&format!("visual[{k}].geometry"), &v.geometry)?;
            if let Some(m) = &v.material {
                n.material(&format!("visual[{k}].material"), m)?;
            }
        }
        for (k, c) in link.collision.iter().enumerate() {
            n.pose(&format!("collision[{k}]."), &c.origin)?;
            n.geometry(&format!("collision[{k}].geometry"), &c.geometry)?;
        }
    }
    for joint in &model.joints {
        let n = Numbers {
            path,
            context: scan.joint(&joint.name),
        };
        n.pose("", &joint.origin)?;
        n.finite_all("axis.xyz", &joint.axis.xyz[..])?;
        let l = &joint.limit;
        n.finite("limit.lower", l.lower)?;
        n.finite("limit.upper", l.upper)?;
        n.non_negative("limit.effort", l.effort)?;
        n.non_negative("limit.velocity", l.velocity)?;
        if let Some(d) = &joint.dynamics {
            n.finite("dynamics.damping", d.damping)?;
            n.finite("dynamics.friction", d.friction)?;
        }
        if let Some(c) = &joint.calibration {
            for (name, v) in [("rising", c.rising), ("falling", c.falling)] {
                if let Some(v) = v {
                    n.finite(&format!("calibration.{name}"), v)?;
                }
            }
        }
        if let Some(m) = &joint.mimic {
            for (name, v) in [("multiplier", m.multiplier), ("offset", m.offset)] {
                if let Some(v) = v {
                    n.finite(&format!("mimic.{name}"), v)?;
                }
            }
        }
        if let Some(s) = &joint.safety_controller {
            n.finite("safety_controller.soft_lower_limit", s.soft_lower_limit)?;
            n.finite("safety_controller.soft_upper_limit", s.soft_upper_limit)?;
            n.finite("safety_controller.k_position", s.k_position)?;
            n.finite("safety_controller.k_velocity", s.k_velocity)?;
        }
    }
    for m in &model.materials {
        let n = Numbers {
            path,
            context: format!("material {}", m.name),
        };
        n.material("material", m)?;
    }
    Ok(())
}
