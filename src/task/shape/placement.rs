//! Placement: a shape scaled, rotated and moved into the arena for an episode, drawn at random within
//! the reference ranges and clipped so that the shape stays inside.

use super::{PlacedShape, Shape};
use crate::error::{Error, Result};
use std::f64::consts::PI;

impl Shape {
    /// The shape scaled, rotated about the origin and then moved by the placement's offset.
    pub fn placed(&self, placement: &ShapePlacement) -> PlacedShape {
        let l_cell = self.l_cell * placement.scale;
        let (sin, cos) = placement.rotation.sin_cos();
        let local: Vec<[f64; 2]> = self
            .cells
            .iter()
            .map(|c| [c[0] * placement.scale, c[1] * placement.scale])
            .collect();
        let cells = local
            .iter()
            .map(|c| {
                [
                    cos * c[0] - sin * c[1] + placement.offset[0],
                    sin * c[0] + cos * c[1] + placement.offset[1],
                ]
            })
            .collect();
        PlacedShape::build(self.name.clone(), cells, local, l_cell, *placement)
    }

    /// The offset nearest to `placement.offset` for which every cell square of the scaled and rotated shape
    /// (its circumscribed circle) lies inside the square `[-half_width, half_width]^2`. An error when the
    /// shape cannot fit at any offset or the placement is not finite.
    pub fn clip_offset(&self, placement: &ShapePlacement, half_width: f64) -> Result<[f64; 2]> {
        let p = placement;
        if !(p.scale.is_finite()
            && p.scale > 0.0
            && p.rotation.is_finite()
            && p.offset.iter().all(|v| v.is_finite())
            && half_width.is_finite())
        {
            return Err(Error::Invalid(format!(
                "shape {}: placement {p:?} in half-width {half_width} is not finite and positive",
                self.name
            )));
        }
        let r = self.l_cell * p.scale * std::f64::consts::FRAC_1_SQRT_2;
        let (sin, cos) = p.rotation.sin_cos();
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for c in &self.cells {
            let q = [
                (cos * c[0] - sin * c[1]) * p.scale,
                (sin * c[0] + cos * c[1]) * p.scale,
            ];
            for k in 0..2 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        let mut out = p.offset;
        for k in 0..2 {
            let min = -half_width + r - lo[k];
            let max = half_width - r - hi[k];
            if min > max {
                return Err(Error::Invalid(format!(
                    "shape {} (scale {}, rotation {:.3} rad) does not fit in a square arena of half-width {}",
                    self.name, p.scale, p.rotation, half_width
                )));
            }
            out[k] = out[k].clamp(min, max);
        }
        Ok(out)
    }

    /// A random placement with the reference ranges ([`RandomPlacement::default`]), clipped into the
    /// square arena of half-width `half_width`.
    pub fn random_placement(
        &self,
        rng: &mut impl rand::Rng,
        half_width: f64,
    ) -> Result<ShapePlacement> {
        RandomPlacement::default().sample(self, rng, half_width)
    }
}

/// Scale, rotation (about the origin, radians, counter-clockwise) and offset (metres) of a placed shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapePlacement {
    /// Scale factor on the shape's size (1: as loaded).
    pub scale: f64,
    /// Rotation in radians.
    pub rotation: f64,
    /// Offset of the shape's origin in metres.
    pub offset: [f64; 2],
}

impl Default for ShapePlacement {
    fn default() -> Self {
        ShapePlacement {
            scale: 1.0,
            rotation: 0.0,
            offset: [0.0, 0.0],
        }
    }
}

/// Ranges of a random placement: rotation U[-max_rotation, max_rotation], offset U[-max_offset,
/// max_offset]^2, clipped so that the shape stays inside the arena.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomPlacement {
    /// Half-range of the rotation in radians (reference: pi).
    pub max_rotation: f64,
    /// Half-range of each offset component in metres (reference: 1.4).
    pub max_offset: f64,
    /// Scale of the placed shape (reference: 1).
    pub scale: f64,
}

impl Default for RandomPlacement {
    fn default() -> Self {
        RandomPlacement {
            max_rotation: PI,
            max_offset: 1.4,
            scale: 1.0,
        }
    }
}

impl RandomPlacement {
    /// Draw a placement of `shape` from `rng` and clip its offset into the arena of half-width `half_width`.
    pub fn sample(
        &self,
        shape: &Shape,
        rng: &mut impl rand::Rng,
        half_width: f64,
    ) -> Result<ShapePlacement> {
        if !(self.max_rotation.is_finite()
            && self.max_rotation >= 0.0
            && self.max_offset.is_finite()
            && self.max_offset >= 0.0)
        {
            return Err(Error::Invalid(format!(
                "random placement ranges must be finite and non-negative: {self:?}"
            )));
        }
        let rotation = rng.random_range(-self.max_rotation..=self.max_rotation);
        let offset = [
            rng.random_range(-self.max_offset..=self.max_offset),
            rng.random_range(-self.max_offset..=self.max_offset),
        ];
        let mut placement = ShapePlacement {
            scale: self.scale,
            rotation,
            offset,
        };
        placement.offset = shape.clip_offset(&placement, half_width)?;
        Ok(placement)
    }
}
