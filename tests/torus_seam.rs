//! The torus: contacts across the seam behave exactly as in the interior, and positions stay inside.
mod common;

use swarmlens::sim::{Sim, SimState};

/// Two free-flying discs of different masses (drive off: no thrust, no drag) on a 2 m torus.
fn torus_pair() -> swarmlens::world::World {
    common::world(
        r#"
        [arena]
        kind = "torus"
        size = 2.0
        [physics]
        restitution = 0.5
        [[population]]
        name = "heavy"
        team = "a"
        robot = "../robots/predator.urdf"
        count = 1
        overrides = { max_force = 0.0, drag = 0.0 }
        [[population]]
        name = "light"
        team = "a"
        robot = "../robots/prey.urdf"
        count = 1
        overrides = { max_force = 0.0, drag = 0.0 }
        "#,
    )
}

fn run(
    w: &swarmlens::world::World,
    p: [[f64; 2]; 2],
    v: [[f64; 2]; 2],
    steps: usize,
) -> (Sim, usize) {
    let mut sim = Sim::from_state(
        w,
        SimState {
            step: 0,
            positions: p.to_vec(),
            velocities: v.to_vec(),
            headings: vec![0.0, 0.0],
        },
    )
    .unwrap();
    let mut touched = 0;
    for _ in 0..steps {
        touched += sim.step(&[[0.0, -1.0], [0.0, -1.0]]).unwrap().pairs.len();
    }
    (sim, touched)
}

fn momentum(w: &swarmlens::world::World, v: &[[f64; 2]]) -> [f64; 2] {
    let m: Vec<f64> = w.populations.iter().map(|p| p.robot.mass).collect();
    [
        m[0] * v[0][0] + m[1] * v[1][0],
        m[0] * v[0][1] + m[1] * v[1][1],
    ]
}

#[test]
fn a_collision_across_the_seam_equals_the_same_collision_inside() {
    let w = torus_pair();
    let v0 = [[0.3, 0.05], [-0.3, 0.0]];
    // interior: they meet near x = 0
    let (inside, t_in) = run(&w, [[-0.4, 0.0], [0.4, 0.04]], v0, 30);
    assert!(t_in > 0, "interior run: no contact");
    // the same, shifted by 1.0 in x and in x and y: they meet on the seam and at the corner
    for shift in [
        [1.0, 0.0],
        [0.0, 1.0],
        [1.0, 1.0],
        [1.0, -1.0],
        [0.97, 0.99],
    ] {
        let wrap = |q: [f64; 2]| w.arena().wrap([q[0] + shift[0], q[1] + shift[1]]);
        let (seam, t_seam) = run(&w, [wrap([-0.4, 0.0]), wrap([0.4, 0.04])], v0, 30);
        assert_eq!(t_in, t_seam, "shift {shift:?}: contact steps differ");
        for i in 0..2 {
            for c in 0..2 {
                let (a, b) = (inside.velocities()[i][c], seam.velocities()[i][c]);
                assert!(
                    (a - b).abs() <= 1e-4,
                    "shift {shift:?}: robot {i} v{c}: interior {a} vs seam {b}"
                );
            }
            let d = w.arena().delta(
                w.arena().wrap([
                    inside.positions()[i][0] + shift[0],
                    inside.positions()[i][1] + shift[1],
                ]),
                seam.positions()[i],
            );
            assert!(
                d[0].abs() < 1e-4 && d[1].abs() < 1e-4,
                "shift {shift:?}: robot {i} ends elsewhere: {d:?}"
            );
        }
        let (p0, p1) = (momentum(&w, &v0), momentum(&w, seam.velocities()));
        assert!(
            (p0[0] - p1[0]).abs() < 1e-5 && (p0[1] - p1[1]).abs() < 1e-5,
            "shift {shift:?}: momentum {p0:?} -> {p1:?}"
        );
        // it really was a collision: the velocities changed
        assert!((seam.velocities()[1][0] - v0[1][0]).abs() > 0.05);
        assert!(
            seam.seam_crossings() > 0 || shift == [0.97, 0.99],
            "shift {shift:?}: nobody crossed the seam"
        );
    }
}

#[test]
fn three_discs_squeezed_across_the_seam_hold() {
    let w = common::world(
        r#"
        [arena]
        kind = "torus"
        size = 2.0
        [[population]]
        team = "a"
        robot = "../robots/omni_disc.urdf"
        count = 3
        "#,
    );
    let r = w.populations[0].robot.radius;
    for (axis, y) in [(0usize, 0.0), (1, 0.0), (0, 0.999)] {
        let place = |x: f64| if axis == 0 { [x, y] } else { [y, x] };
        let mut sim = Sim::from_state(
            &w,
            SimState {
                step: 0,
                positions: vec![place(0.85), place(0.995), place(-0.86)],
                velocities: vec![[0.0; 2]; 3],
                headings: vec![0.0; 3],
            },
        )
        .unwrap();
        let push = |s: f64| if axis == 0 { [s, 0.0] } else { [0.0, s] };
        let act = [push(1.0), [0.0, 0.0], push(-1.0)];
        let mut worst: f64 = 0.0;
        let mut touching = 0;
        for _ in 0..80 {
            let c = sim.step(&act).unwrap();
            worst = worst.max(c.worst_overlap);
            touching += c.pairs.len();
        }
        assert!(touching > 50, "axis {axis}: the squeeze never happened");
        assert!(
            worst <= 0.15,
            "axis {axis}: overlap {worst} of the radius {r}"
        );
    }
}

#[test]
fn wrap_around_keeps_every_position_inside_the_arena() {
    let w = common::shipped("pursuit_open.toml");
    let mut sim = Sim::new(&w, 11).unwrap();
    common::random_steps(&mut sim, 11, 1000, |sim, _| {
        for p in sim.positions() {
            assert!(
                (-1.0..1.0).contains(&p[0]) && (-1.0..1.0).contains(&p[1]),
                "outside: {p:?}"
            );
        }
    });
    assert!(
        sim.seam_crossings() > 20,
        "only {} seam crossings",
        sim.seam_crossings()
    );
}
