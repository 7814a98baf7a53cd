//! Predator-prey: observation order, padding and minimum images; rewards; metrics; batch stepping.
mod common;

use swarmlens::control::Random;
use swarmlens::sim::SimState;
use swarmlens::task::{Env, EnvBatch, ObsSettings};

fn world(arena: &str, predators: usize, prey: usize) -> swarmlens::world::World {
    common::world(&format!(
        r#"
        [arena]
        {arena}
        [[population]]
        team = "predator"
        robot = "../robots/predator.urdf"
        count = {predators}
        [[population]]
        team = "prey"
        robot = "../robots/prey.urdf"
        count = {prey}
        [task]
        kind = "pursuit"
        "#
    ))
}

const TORUS: &str = "kind = \"torus\"\nsize = 2.0";
const WALLED: &str = "kind = \"walled\"\nhalf_width = 1.0";

fn place(env: &mut Env, p: &[[f64; 2]], h: &[f64]) {
    let n = p.len();
    env.set_state(SimState {
        step: 0,
        positions: p.to_vec(),
        velocities: vec![[0.0; 2]; n],
        headings: h.to_vec(),
    })
    .unwrap();
}

fn obs_of(env: &mut Env, team: usize, row: usize) -> Vec<f32> {
    let mut o = Vec::new();
    env.observe(team, &mut o);
    let d = env.obs_len();
    o[row * d..(row + 1) * d].to_vec()
}

#[test]
fn neighbours_come_nearest_first_with_zero_padding() {
    let w = world(TORUS, 3, 4);
    let mut env = Env::new(&w, 0).unwrap();
    // predators at distance 0.5, 0.2, 0.3 from prey 0 at the origin; other prey at 0.4, 0.1, 0.25
    place(
        &mut env,
        &[
            [0.5, 0.0],
            [0.0, 0.2],
            [-0.3, 0.0],
            [0.0, 0.0],
            [0.0, -0.4],
            [0.1, 0.0],
            [0.0, 0.25],
        ],
        &[0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0],
    );
    let l = env.obs_layout(1).clone();
    assert_eq!(l.len(), 54);
    let o = obs_of(&mut env, 1, 0);
    let at = |n: &str| o[l.index(n).unwrap()];
    assert_eq!((at("pred0.dx"), at("pred0.dy")), (0.0, 0.2));
    assert_eq!((at("pred1.dx"), at("pred1.dy")), (-0.3, 0.0));
    assert_eq!((at("pred2.dx"), at("pred2.dy")), (0.5, 0.0));
    for k in 3..6 {
        for s in ["dx", "dy", "dhx", "dhy"] {
            assert_eq!(
                at(&format!("pred{k}.{s}")),
                0.0,
                "pred{k}.{s} must be padding"
            );
        }
    }
    // prey: itself excluded; 0.1, 0.25, 0.4; then padding
    assert_eq!((at("prey0.dx"), at("prey0.dy")), (0.1, 0.0));
    assert_eq!((at("prey1.dx"), at("prey1.dy")), (0.0, 0.25));
    assert_eq!((at("prey2.dx"), at("prey2.dy")), (0.0, -0.4));
    assert_eq!(at("prey3.dx"), 0.0);
    // relative orientation = h_j - h_i as unit vectors: prey at heading 2.0 seen from heading 0
    assert!(
        (at("prey0.dhx") - (2.0f32.cos() - 1.0)).abs() < 1e-6
            && (at("prey0.dhy") - 2.0f32.sin()).abs() < 1e-6
    );
    assert_eq!((at("self.hx"), at("self.hy")), (1.0, 0.0));
}

#[test]
fn observations_use_the_minimum_image_across_the_torus_seam() {
    let w = world(TORUS, 1, 2);
    let mut env = Env::new(&w, 0).unwrap();
    place(
        &mut env,
        &[[-0.95, 0.97], [0.95, -0.98], [0.0, 0.0]],
        &[0.0; 3],
    );
    let l = env.obs_layout(1).clone();
    let o = obs_of(&mut env, 1, 0);
    let at = |n: &str| o[l.index(n).unwrap()] as f64;
    // from (0.95, -0.98) to (-0.95, 0.97): across both seams, (+0.1, -0.05)
    assert!(
        (at("pred0.dx") - 0.1).abs() < 1e-6 && (at("pred0.dy") + 0.05).abs() < 1e-6,
        "{} {}",
        at("pred0.dx"),
        at("pred0.dy")
    );
    // the same scene in a walled arena sees the far side
    let w = world(WALLED, 1, 2);
    let mut env = Env::new(&w, 0).unwrap();
    place(&mut env, &[[-0.9, 0.9], [0.9, -0.9], [0.0, 0.0]], &[0.0; 3]);
    let o = obs_of(&mut env, 1, 0);
    assert!((o[l.index("pred0.dx").unwrap()] as f64 - -1.8).abs() < 1e-6);
}

#[test]
fn contact_rewards_the_predator_and_costs_the_prey_with_energy_and_wall_penalties() {
    let w = world(WALLED, 1, 2);
    let mut env = Env::new(&w, 0).unwrap();
    // predator and prey 0 touching (0.06 + 0.035 = 0.095 apart), prey 1 against the right wall
    place(
        &mut env,
        &[[0.0, 0.0], [0.0945, 0.0], [0.966, 0.5]],
        &[0.0, 0.0, 0.0],
    );
    // a_R = 0.5, a_F = -1 (no thrust) for everyone, so nobody moves much within the step
    let info = env.step(&[&[0.5, -1.0], &[0.5, -1.0, 0.5, -1.0]]).unwrap();
    let energy = -0.01 * 1.0 - 0.1 * 0.5;
    assert_eq!(info.contacts.pairs, vec![(0, 1)]);
    assert_eq!(info.contacts.walls, vec![2]);
    assert!(
        (info.rewards[0][0] as f64 - (1.0 + energy)).abs() < 1e-6,
        "{:?}",
        info.rewards
    );
    assert!((info.rewards[1][0] as f64 - (-1.0 + energy)).abs() < 1e-6);
    assert!((info.rewards[1][1] as f64 - (-0.1 + energy)).abs() < 1e-6);
}

#[test]
fn polarisation_and_milling_measure_alignment_and_rotation() {
    let w = world(WALLED, 1, 12);
    let names = Env::new(&w, 0).unwrap().task().metric_names();
    let ix = |n: &str| names.iter().position(|m| *m == n).unwrap();
    let mut env = Env::new(&w, 0).unwrap();
    // prey on a circle moving tangentially (counter-clockwise), headings along the velocity
    let mut p = vec![[0.9, 0.9]];
    let mut v = vec![[0.0, 0.0]];
    let mut h = vec![0.0];
    for k in 0..12 {
        let a = k as f64 * std::f64::consts::TAU / 12.0;
        p.push([0.5 * a.cos(), 0.5 * a.sin()]);
        v.push([-0.3 * a.sin(), 0.3 * a.cos()]);
        h.push(a + std::f64::consts::FRAC_PI_2);
    }
    env.set_state(SimState {
        step: 0,
        positions: p.clone(),
        velocities: v,
        headings: h,
    })
    .unwrap();
    let m = env.metrics();
    assert!(m[ix("milling")] > 0.99, "{m:?}");
    assert!(m[ix("polarisation")] < 0.01);
    // all aligned, moving the same way: polarised, no milling
    let h2 = vec![0.3; 13];
    let v2 = vec![[0.3 * 0.3f64.cos(), 0.3 * 0.3f64.sin()]; 13];
    env.set_state(SimState {
        step: 0,
        positions: p,
        velocities: v2,
        headings: h2,
    })
    .unwrap();
    let m = env.metrics();
    assert!(
        m[ix("polarisation")] > 0.999 && m[ix("milling")] < 0.2,
        "{m:?}"
    );
    assert!(m[ix("nearest_prey_angle")] < 1e-9);
}

#[test]
fn overrides_by_layout_name_and_noise_apply_inside_the_observation() {
    let w = world(TORUS, 3, 5);
    let mut env = Env::new(&w, 4).unwrap();
    env.set_obs_settings(ObsSettings {
        overrides: vec![("pred*.d*".into(), 0.0)],
        noise_sigma: 0.0,
        teams: vec!["prey".into()],
    })
    .unwrap();
    let l = env.obs_layout(1).clone();
    let o = obs_of(&mut env, 1, 2);
    for i in l.select("pred*.d*").unwrap() {
        assert_eq!(o[i], 0.0);
    }
    assert_ne!(o[l.index("prey0.dx").unwrap()], 0.0);
    assert!(env
        .set_obs_settings(ObsSettings {
            overrides: vec![("wolf0.dx".into(), 0.0)],
            ..Default::default()
        })
        .is_err());
    env.set_obs_settings(ObsSettings::default()).unwrap();
    let clean = obs_of(&mut env, 1, 2);
    env.set_obs_settings(ObsSettings {
        noise_sigma: 0.1,
        ..Default::default()
    })
    .unwrap();
    let noisy = obs_of(&mut env, 1, 2);
    let rms = (clean
        .iter()
        .zip(&noisy)
        .map(|(a, b)| ((a - b) as f64).powi(2))
        .sum::<f64>()
        / clean.len() as f64)
        .sqrt();
    assert!(rms > 0.05 && rms < 0.2, "noise rms {rms}");
}

#[test]
fn a_batch_steps_exactly_like_environments_stepped_one_by_one() {
    let w = common::shipped("pursuit_open.toml");
    let mut batch = EnvBatch::new(&w, 3, 10, 2).unwrap();
    let mut single: Vec<Env> = (0..3).map(|k| Env::new(&w, 10 + k).unwrap()).collect();
    let mut rng: Vec<Random> = (0..3).map(|k| Random::new(k, 0)).collect();
    for _ in 0..60 {
        let acts: Vec<Vec<Vec<f32>>> = (0..3)
            .map(|e| {
                (0..2)
                    .map(|t| {
                        let mut a = vec![0.0; 2 * single[e].members(t).len()];
                        rng[e].fill(&mut a);
                        a
                    })
                    .collect()
            })
            .collect();
        let infos = batch.step(&acts).unwrap();
        for e in 0..3 {
            let refs: Vec<&[f32]> = acts[e].iter().map(|v| v.as_slice()).collect();
            let one = single[e].step(&refs).unwrap();
            assert_eq!(one.rewards, infos[e].rewards);
        }
        for t in 0..2 {
            let obs = batch.observe(t);
            for (s, b) in single.iter_mut().zip(&obs) {
                let mut o = Vec::new();
                s.observe(t, &mut o);
                assert_eq!(&o, b);
            }
        }
    }
    for (b, s) in batch.envs.iter().zip(&single) {
        assert_eq!(b.sim().state(), s.sim().state());
    }
}

fn world_in_frame(frame: &str) -> swarmlens::world::World {
    common::world(&format!(
        r#"
        [arena]
        kind = "walled"
        half_width = 3.0
        [[population]]
        team = "predator"
        robot = "../robots/predator.urdf"
        count = 2
        [[population]]
        team = "prey"
        robot = "../robots/prey.urdf"
        count = 3
        [task]
        kind = "pursuit"
        frame = "{frame}"
        "#
    ))
}

#[test]
fn a_body_frame_observation_turns_with_the_robot_and_carries_no_compass() {
    // prey 0 (agent 2) at the origin; the others around it, all with velocities
    let p = [
        [0.5, 0.2],
        [-0.3, 0.6],
        [0.0, 0.0],
        [0.2, -0.4],
        [-0.5, -0.1],
    ];
    let v = [
        [0.1, 0.0],
        [0.0, -0.2],
        [0.3, 0.1],
        [-0.1, 0.2],
        [0.05, 0.05],
    ];
    let h = [0.3, -1.2, 0.7, 2.0, -2.5];
    let state = |alpha: f64| {
        let r = |q: [f64; 2]| {
            let (c, s) = (alpha.cos(), alpha.sin());
            [c * q[0] - s * q[1], s * q[0] + c * q[1]]
        };
        SimState {
            step: 0,
            positions: p.iter().map(|q| r(*q)).collect(),
            velocities: v.iter().map(|q| r(*q)).collect(),
            headings: h.iter().map(|a| a + alpha).collect(),
        }
    };
    let obs = |frame: &str, alpha: f64| {
        let mut env = Env::new(&world_in_frame(frame), 1).unwrap();
        env.set_state(state(alpha)).unwrap();
        obs_of(&mut env, 1, 0)
    };
    let (world, body) = (obs("world", 0.0), obs("body", 0.0));
    // the body frame is the world frame rotated by minus the prey's heading
    let (c, s) = (0.7f64.cos(), 0.7f64.sin());
    let rot = |x: f32, y: f32| {
        let (x, y) = (x as f64, y as f64);
        [c * x + s * y, -s * x + c * y]
    };
    assert_eq!(&body[..2], &world[..2], "own position stays in world axes");
    for (k, name) in [(2, "own velocity"), (6, "nearest predator position")] {
        let want = rot(world[k], world[k + 1]);
        assert!(
            (body[k] as f64 - want[0]).abs() < 1e-6 && (body[k + 1] as f64 - want[1]).abs() < 1e-6,
            "{name}: {:?} vs {want:?}",
            &body[k..k + 2]
        );
    }
    assert_eq!(&body[4..6], &[1.0, 0.0], "own orientation");
    // turning the whole scene about the prey changes the world-frame observation, not the body-frame one
    // (beyond the own position)
    for alpha in [0.9, -2.2] {
        let (w2, b2) = (obs("world", alpha), obs("body", alpha));
        let moved = world[2..]
            .iter()
            .zip(&w2[2..])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(moved > 0.1, "world frame: {moved}");
        for (k, (a, b)) in body.iter().zip(&b2).enumerate().skip(2) {
            assert!((a - b).abs() < 1e-5, "alpha {alpha}: slot {k}: {a} vs {b}");
        }
    }
    // a model trained in the world frame refuses a body-frame world, naming the encoding
    let w = world_in_frame("body");
    let env = Env::new(&w, 1).unwrap();
    let m =
        swarmlens::policy::model::Model::load(common::root().join("models/pursuit_open")).unwrap();
    let err = m.for_team(&env, 1).expect_err("must refuse").to_string();
    assert!(
        err.contains("relative_position") || err.contains("encoding"),
        "{err}"
    );
}
