//! The torus seam: contacts across the periodic boundary with the same physics as in the interior.
//!
//! Every body carries four extra ball colliders of zero density at the offsets `(-L, 0)`, `(0, -L)`,
//! `(-L, -L)` and `(-L, +L)`, attached to the body itself, so an impulse on an image is an impulse on the
//! body and momentum is conserved exactly. An image is enabled only while its body is within a margin of
//! the `+x` edge (and of the `+y` / `-y` edge for the diagonal ones), so each pair that touches across the
//! seam is seen through exactly one image: the one of the body near a `+` edge, meeting the other's own
//! collider near the `-` edge. Images collide with robots' own colliders only, never with each other.
//! Kinematic or dynamic image bodies were the alternatives: the first breaks momentum, the second fails
//! when a disc is touched on both sides.

use super::{AgentInfo, G_IMAGE, G_ROBOT};
use crate::world::Physics;
use rapier2d::prelude::*;

/// The image colliders of every body and which of them are enabled.
pub(crate) struct Seam {
    images: Vec<[ColliderHandle; 4]>,
    enabled: Vec<u8>,
    half: f64,
    margin: f64,
}

impl Seam {
    /// Attach the images (all disabled) to every body.
    pub(crate) fn new(
        pw: &mut PhysicsWorld,
        bodies: &[RigidBodyHandle],
        agents: &[AgentInfo],
        size: f64,
        margin: f64,
        ph: &Physics,
    ) -> Seam {
        let l = size as Real;
        let offsets = [
            Vector::new(-l, 0.0),
            Vector::new(0.0, -l),
            Vector::new(-l, -l),
            Vector::new(-l, l),
        ];
        let groups = InteractionGroups::new(G_IMAGE, G_ROBOT, InteractionTestMode::And);
        let images = bodies
            .iter()
            .zip(agents)
            .enumerate()
            .map(|(i, (&b, a))| {
                offsets.map(|o| {
                    let c = ColliderBuilder::ball(a.robot.radius as Real)
                        .translation(o)
                        .density(0.0)
                        .friction(ph.friction as Real)
                        .restitution(ph.restitution as Real)
                        .collision_groups(groups)
                        .enabled(false)
                        .user_data(i as u128);
                    pw.insert_collider(c, Some(b))
                })
            })
            .collect();
        Seam {
            images,
            enabled: vec![0; bodies.len()],
            half: size / 2.0,
            margin,
        }
    }

    /// Enable the images of the bodies near the `+` edges, disable the others.
    pub(crate) fn update(&mut self, pw: &mut PhysicsWorld, positions: &[[f64; 2]]) {
        let edge = self.half - self.margin;
        for (i, p) in positions.iter().enumerate() {
            let px = p[0] > edge;
            let py = p[1] > edge;
            let my = p[1] < -edge;
            let mask = (px as u8)
                | ((py as u8) << 1)
                | (((px && py) as u8) << 2)
                | (((px && my) as u8) << 3);
            let changed = mask ^ self.enabled[i];
            if changed != 0 {
                for k in 0..4 {
                    if changed >> k & 1 == 1 {
                        if let Some(c) = pw.colliders.get_mut(self.images[i][k]) {
                            c.set_enabled(mask >> k & 1 == 1);
                        }
                    }
                }
                self.enabled[i] = mask;
            }
        }
    }
}
