//! Contacts come from Rapier and hold: walls stop robots, robots never pass through each other.
mod common;

use swarmlens::sim::{Sim, SimState};

fn walled(robot: &str, extra: &str) -> swarmlens::world::World {
    common::world(&format!(
        r#"
        [arena]
        kind = "walled"
        half_width = 1.0
        [[population]]
        team = "a"
        robot = "../robots/{robot}"
        count = 1
        {extra}
        "#
    ))
}

fn state(p: &[[f64; 2]], v: &[[f64; 2]], h: &[f64]) -> SimState {
    SimState {
        step: 0,
        positions: p.to_vec(),
        velocities: v.to_vec(),
        headings: h.to_vec(),
    }
}

#[test]
fn holonomic_robot_driven_into_a_wall_stops_at_it_from_every_angle() {
    let w = walled("omni_disc.urdf", "");
    let r = w.populations[0].robot.radius;
    for k in 0..48 {
        let ang = k as f64 * std::f64::consts::TAU / 48.0;
        let mut sim = Sim::new(&w, 0).unwrap();
        sim = Sim::from_state(&w, state(&[[0.0, 0.0]], &[[0.0, 0.0]], &[0.0])).unwrap_or(sim);
        let (c, s) = (ang.cos(), ang.sin());
        let m = c.abs().max(s.abs());
        let a = [[c / m, s / m]];
        let mut worst: f64 = 0.0;
        let mut touched = false;
        for _ in 0..120 {
            let contacts = sim.step(&a).unwrap();
            worst = worst.max(contacts.worst_overlap);
            touched |= !contacts.walls.is_empty();
        }
        let p = sim.positions()[0];
        assert!(touched, "angle {ang}: never reached the wall");
        assert!(worst <= 0.15, "angle {ang}: overlap {worst} of the radius");
        assert!(
            p[0].abs() <= 1.0 - r * 0.85 && p[1].abs() <= 1.0 - r * 0.85,
            "angle {ang}: ended at {p:?}"
        );
        let v = sim.velocities()[0];
        // pressed into the wall: no velocity left into it
        if p[0].abs() > 0.9 {
            assert!(
                v[0] * p[0].signum() < 0.05,
                "angle {ang}: still moving into the x wall at {v:?}"
            );
        }
        if p[1].abs() > 0.9 {
            assert!(
                v[1] * p[1].signum() < 0.05,
                "angle {ang}: still moving into the y wall at {v:?}"
            );
        }
    }
}

#[test]
fn unicycle_at_full_thrust_stops_at_the_wall_from_every_angle() {
    let w = walled("predator.urdf", "");
    for k in 0..36 {
        let ang = k as f64 * std::f64::consts::TAU / 36.0;
        let mut sim = Sim::from_state(&w, state(&[[0.0, 0.0]], &[[0.0, 0.0]], &[ang])).unwrap();
        let mut worst: f64 = 0.0;
        let mut touched = false;
        for _ in 0..100 {
            let c = sim.step(&[[0.0, 1.0]]).unwrap();
            worst = worst.max(c.worst_overlap);
            touched |= !c.walls.is_empty();
        }
        assert!(touched, "angle {ang}");
        assert!(worst <= 0.15, "angle {ang}: overlap {worst}");
        let p = sim.positions()[0];
        assert!(p[0].abs() < 1.0 && p[1].abs() < 1.0);
    }
}

fn pair(robot: &str) -> swarmlens::world::World {
    common::world(&format!(
        r#"
        [arena]
        kind = "walled"
        half_width = 2.0
        [[population]]
        team = "a"
        robot = "../robots/{robot}"
        count = 2
        "#
    ))
}

#[test]
fn robots_driven_head_on_at_full_speed_never_overlap() {
    for (robot, act) in [
        ("omni_disc.urdf", [[1.0, 0.0], [-1.0, 0.0]]),
        ("prey.urdf", [[0.0, 1.0], [0.0, 1.0]]),
        ("predator.urdf", [[0.0, 1.0], [0.0, 1.0]]),
    ] {
        for dy in [0.0, 0.01, 0.03] {
            let w = pair(robot);
            let s = w.populations[0].robot.max_speed;
            let mut sim = Sim::from_state(
                &w,
                state(
                    &[[-0.6, 0.0], [0.6, dy]],
                    &[[s, 0.0], [-s, 0.0]],
                    &[0.0, std::f64::consts::PI],
                ),
            )
            .unwrap();
            let r = w.populations[0].robot.radius;
            let mut min_d = f64::INFINITY;
            let mut deflected: f64 = 0.0;
            for _ in 0..60 {
                sim.step(&act).unwrap();
                let p = sim.positions();
                min_d = min_d.min(w.arena().distance(p[0], p[1]));
                // with no contact the first robot would keep moving at +s along x
                deflected = deflected
                    .max((sim.velocities()[0][0] - s).abs() + sim.velocities()[0][1].abs());
            }
            // positions are sampled at the end of each step, so a grazing collision may leave a gap there;
            // that it happened shows in the velocities
            assert!(
                deflected > 0.2 * s,
                "{robot} dy {dy}: they never met (closest {min_d})"
            );
            assert!(
                min_d >= 2.0 * r * (1.0 - 0.05),
                "{robot} dy {dy}: overlap: closest {min_d} for radii {r}"
            );
            if dy == 0.0 {
                let p = sim.positions();
                assert!(
                    p[0][0] < p[1][0],
                    "{robot}: passed through each other: {p:?}"
                );
            }
        }
    }
}

#[test]
fn a_crowd_under_random_control_keeps_its_contacts() {
    for world in [
        "pursuit_walled.toml",
        "pursuit_open.toml",
        "star_assembly.toml",
    ] {
        let w = common::shipped(world);
        let mut sim = Sim::new(&w, 3).unwrap();
        let mut worst: f64 = 0.0;
        common::random_steps(&mut sim, 3, 500, |_, c| worst = worst.max(c.worst_overlap));
        assert!(worst <= 0.15, "{world}: worst overlap {worst}");
    }
}
