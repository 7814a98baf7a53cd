//! `--what rapier`: the engine alone. The Rapier world a simulation of the world file steps
//! ([`crate::sim::RapierScene`]: the same discs, walls, torus images and integration parameters), stepped
//! with random forces (random velocities for the velocity drives) of the robots' magnitudes and nothing of
//! swarmlens around it: no drives integrated by us, no read-back, no contact search, no observations.
//!
//! What Rapier cannot do by itself it is given in its own terms, so that the swarm stays the same swarm:
//! the robots' drag is the bodies' linear damping (`drag / mass`), the speed cap is Rapier's maximum linear
//! velocity (the largest `max_speed` times sqrt 2, the corner of the sim's per-component box), and on a
//! torus the bodies that leave the square are moved back across it (Rapier has no periodic boundary); the
//! seam's images stay as enabled at the start.
//!
//! [`super::sim`] measures this figure of the same world at the same thread count right before and right
//! after each of its `sim` and `env` measurements: `ratio_to_rapier` is swarmlens's throughput over this one (1.0: no
//! overhead), a figure that machine noise moves far less than either throughput.

use super::par_max;
use crate::error::Result;
use crate::robot::Drive;
use crate::sim::{spawn, RapierScene};
use crate::world::{Arena, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier2d::prelude::*;
use std::f64::consts::{PI, SQRT_2};
use std::time::Instant;

/// Agent-steps per second of the bare Rapier world of `world`: `envs` worlds (placed as [`crate::sim::Sim`]
/// places them, from the world's seed on) stepped `steps` times each on `threads` threads.
pub fn bench_rapier(world: &World, steps: u64, threads: usize, envs: usize) -> Result<f64> {
    let mut scenes = (0..envs)
        .map(|e| bare_scene(world, world.spec.seed + e as u64))
        .collect::<Result<Vec<_>>>()?;
    let substeps = world.spec.physics.substeps;
    let torus = match world.arena() {
        Arena::Torus { size } => Some(size as Real),
        Arena::Walled { .. } | Arena::Open { .. } => None,
    };
    let start = Instant::now();
    par_max(&mut scenes, threads, |e, scene| {
        let mut rng = ChaCha8Rng::seed_from_u64(e as u64);
        for _ in 0..steps {
            push(scene, &mut rng);
            for _ in 0..substeps {
                scene.pw.step();
            }
            if let Some(size) = torus {
                wrap(scene, size);
            }
        }
        Ok(0.0)
    })?;
    let agent_steps = (envs * world.agent_count()) as f64 * steps as f64;
    Ok(agent_steps / start.elapsed().as_secs_f64())
}

/// The Rapier world of `world` placed from `seed`, with the drag as linear damping and the speed cap as
/// Rapier's maximum linear velocity.
fn bare_scene(world: &World, seed: u64) -> Result<RapierScene> {
    let mut scene = RapierScene::build(world, &spawn(world, seed)?)?;
    for (a, &h) in scene.agents.iter().zip(&scene.bodies) {
        let r = &a.robot;
        if r.mass > 0.0 && r.drag.is_finite() {
            scene.pw.bodies[h].set_linear_damping((r.drag / r.mass) as Real);
        }
    }
    let cap = scene
        .agents
        .iter()
        .map(|a| a.robot.max_speed)
        .fold(0.0, f64::max)
        * SQRT_2;
    let ip = &mut scene.pw.integration_parameters;
    if cap.is_finite() && cap > 0.0 {
        ip.normalized_max_linear_velocity = (cap / ip.length_unit as f64) as Real;
    }
    Ok(scene)
}

/// One step's random commands: a force of the drive's magnitude (a box of `max_force` per component, or a
/// thrust in [0, `max_force`] along a random heading), or a velocity (`max_speed` per component, or
/// `max_speed` along a random heading).
fn push(scene: &mut RapierScene, rng: &mut ChaCha8Rng) {
    for (a, &h) in scene.agents.iter().zip(&scene.bodies) {
        let r = &a.robot;
        let x: f64 = rng.random_range(-1.0..=1.0);
        let y: f64 = rng.random_range(-1.0..=1.0);
        let along = |len: f64, angle: f64| [len * angle.cos(), len * angle.sin()];
        let v = |v: [f64; 2]| Vector::new(v[0] as Real, v[1] as Real);
        let body = &mut scene.pw.bodies[h];
        match r.drive {
            Drive::Holonomic => {
                body.reset_forces(false);
                body.add_force(v([r.max_force * x, r.max_force * y]), true);
            }
            Drive::Unicycle => {
                body.reset_forces(false);
                body.add_force(v(along(r.max_force * (y + 1.0) * 0.5, PI * x)), true);
            }
            Drive::UnicycleVelocity => {
                body.set_linvel(v(along(r.max_speed * x, PI * y)), true);
            }
            Drive::HolonomicVelocity => {
                body.set_linvel(v([r.max_speed * x, r.max_speed * y]), true);
            }
        }
    }
}

/// Move the bodies that left the torus of side `size` back across it.
fn wrap(scene: &mut RapierScene, size: Real) {
    let half = size / 2.0;
    for &h in &scene.bodies {
        let body = &mut scene.pw.bodies[h];
        let mut t = body.translation();
        let mut moved = false;
        for c in [&mut t.x, &mut t.y] {
            if *c >= half {
                *c -= size;
                moved = true;
            } else if *c < -half {
                *c += size;
                moved = true;
            }
        }
        if moved {
            body.set_translation(t, false);
        }
    }
}
