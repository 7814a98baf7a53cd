//! Stage 4, the mass: the sum of `<inertial><mass>` over every link of the tree (the rules are in the
//! [module documentation](super)).

use crate::error::{Error, Result};
use crate::robot::Sourced;
use std::path::Path;

/// The total mass of the robot `name` (`"urdf:inertial-sum"`). A sum that is not > 0 is an error unless
/// the extension gives the mass (`extension_mass`); then the derived value is missing.
pub(super) fn mass(
    model: &urdf_rs::Robot,
    name: &str,
    extension_mass: bool,
    path: &Path,
) -> Result<Sourced<f64>> {
    let total: f64 = model.links.iter().map(|l| l.inertial.mass.value).sum();
    if total > 0.0 && total.is_finite() {
        Ok(Sourced::from(total, "urdf:inertial-sum"))
    } else if extension_mass {
        Ok(Sourced::missing())
    } else {
        Err(Error::input(
            path,
            format!("robot {name}"),
            "inertial.mass",
            format!(
                "the <inertial><mass> values of all links sum to {total}; the total must be > 0 (or give \
                 mass in the swarmlens extension)"
            ),
        ))
    }
}
