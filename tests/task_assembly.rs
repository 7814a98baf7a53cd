//! Shape assembly: occupancy, the observation and the three reward conditions on hand-built scenes.
mod common;

use std::path::PathBuf;
use swarmlens::spatial::View;
use swarmlens::task::assembly::{Assembly, AssemblySpec, ObserveExtra, PlacementSpec};
use swarmlens::world::Arena;

const ARENA: Arena = Arena::Walled { half_width: 2.0 };

fn spec(occupancy_factor: f64) -> AssemblySpec {
    AssemblySpec {
        shape: PathBuf::from("shapes/square.toml"),
        train_shapes: vec![],
        randomise: false,
        max_rotation: 0.0,
        max_offset: 0.0,
        placement: PlacementSpec::default(),
        episode_steps: 200,
        r_sense: 0.4,
        n_neighbours: 6,
        n_cells: 80,
        delta: 0.05,
        occupancy_factor,
        r_avoid: Some(0.2),
        reward: vec![],
        observe_extra: vec![],
    }
}

/// The 10 x 10 square of 0.1 m cells (centres at -0.45 … 0.45), r_avoid 0.2, r_sense 0.4.
fn square(occupancy_factor: f64, n: usize) -> Assembly {
    Assembly::new(
        spec(occupancy_factor),
        &common::root().join("tests/data/x.toml"),
        n,
        2.0,
    )
    .unwrap()
}

struct Scene {
    p: Vec<[f64; 2]>,
    v: Vec<[f64; 2]>,
    h: Vec<f64>,
    t: Vec<usize>,
}

impl Scene {
    fn new(p: &[[f64; 2]]) -> Self {
        Scene {
            p: p.to_vec(),
            v: vec![[0.0; 2]; p.len()],
            h: vec![0.0; p.len()],
            t: vec![0; p.len()],
        }
    }
    fn view(&self) -> View<'_> {
        View {
            arena: ARENA,
            positions: &self.p,
            velocities: &self.v,
            headings: &self.h,
            teams: &self.t,
        }
    }
}

fn reward(a: &mut Assembly, s: &Scene, i: usize) -> f64 {
    a.update_occupancy(&s.p);
    let view = s.view();
    a.reward(
        &view,
        &view.observer(i),
        a.occupied(),
        &mut Default::default(),
    )
}

fn observe(a: &mut Assembly, s: &Scene, i: usize) -> Vec<f32> {
    a.update_occupancy(&s.p);
    let view = s.view();
    let mut out = vec![f32::NAN; a.obs_len()];
    a.observe(
        &view,
        &view.observer(i),
        a.occupied(),
        &mut Default::default(),
        &mut out,
    );
    out
}

#[test]
fn inside_the_shape_with_room_around_is_rewarded_and_outside_is_not() {
    let mut a = square(0.5, 1);
    assert_eq!(a.shape().len(), 100);
    // at a cell centre in the middle: every condition holds (free cells all around, symmetric)
    assert_eq!(reward(&mut a, &Scene::new(&[[0.05, 0.05]]), 0), 1.0);
    // outside
    assert_eq!(reward(&mut a, &Scene::new(&[[1.5, 0.0]]), 0), 0.0);
    // just outside the inside radius of the corner cell (0.45, 0.45): sqrt(2) * 0.05 = 0.0707
    assert_eq!(reward(&mut a, &Scene::new(&[[0.51, 0.51]]), 0), 0.0);
    assert!(a.shape().is_inside([0.49, 0.49]));
}

#[test]
fn a_neighbour_closer_than_r_avoid_removes_the_reward() {
    // every cell occupied: the mean-shift condition holds trivially, only spacing matters
    let mut a = square(100.0, 2);
    assert_eq!(
        reward(&mut a, &Scene::new(&[[0.05, 0.05], [0.25, 0.05]]), 0),
        1.0,
        "0.2 apart is not closer than r_avoid"
    );
    assert_eq!(
        reward(&mut a, &Scene::new(&[[0.05, 0.05], [0.19, 0.05]]), 0),
        0.0
    );
    assert_eq!(
        reward(&mut a, &Scene::new(&[[0.05, 0.05], [0.19, 0.05]]), 1),
        0.0,
        "both robots of the pair lose it"
    );
}

#[test]
fn the_mean_shift_condition_is_met_in_the_middle_and_not_at_the_edge() {
    let mut a = square(0.5, 1);
    assert_eq!(reward(&mut a, &Scene::new(&[[0.05, 0.05]]), 0), 1.0);
    // at the edge cell every free cell lies to one side: the weighted mean is far from the robot
    assert_eq!(reward(&mut a, &Scene::new(&[[0.45, 0.05]]), 0), 0.0);
    assert!(a.shape().is_inside([0.45, 0.05]));
}

#[test]
fn with_no_free_cell_in_range_the_mean_shift_condition_holds() {
    let mut a = square(100.0, 1);
    let s = Scene::new(&[[0.45, 0.05]]);
    assert_eq!(reward(&mut a, &s, 0), 1.0);
    let o = observe(&mut a, &s, 0);
    let l = a.layout("robot");
    let first_cell = l.index("cell0.dx").unwrap();
    assert!(
        o[first_cell..].iter().all(|&x| x == 0.0),
        "cell slots must be zero padding"
    );
}

#[test]
fn a_cell_is_occupied_within_half_r_avoid_of_its_centre() {
    let mut a = square(0.5, 1);
    let (c, d) = a.shape().nearest_cell([0.05, 0.05]);
    assert!(d < 1e-9);
    for (x, occupied) in [
        (0.05 + 0.0999, true),
        (0.05 + 0.1001, false),
        (0.05 - 0.0999, true),
        (0.05 - 0.1001, false),
    ] {
        a.update_occupancy(&[[x, 0.05]]);
        assert_eq!(a.occupied()[c], occupied, "robot at x = {x}");
    }
}

#[test]
fn the_area_coverage_does_not_depend_on_where_a_robot_sits_on_the_cell_grid() {
    // occupancy radius 0.12 m, 1.2 cells: a disc on a cell centre reaches 5 centres, on a corner 4
    let a = square(0.6, 1);
    let disc = std::f64::consts::PI * 0.12 * 0.12; // m^2, of the shape's 1 m^2
    let mut a2 = square(0.6, 1);
    for (p, centres) in [
        ([0.05, 0.05], 5.0),
        ([0.0, 0.0], 4.0),
        ([0.03, 0.01], f64::NAN),
    ] {
        a2.update_occupancy(&[p]);
        let cov = a2.occupied().iter().filter(|&&o| o).count() as f64 / 100.0;
        if centres.is_finite() {
            assert_eq!(cov, centres / 100.0, "robot at {p:?}");
        }
        let area = a.area_coverage(&[p]);
        assert!(
            (area - disc).abs() < 0.02 * disc,
            "robot at {p:?}: {area} vs {disc}"
        );
        // the lone-robot shortcut the packing searches use gives the same figure
        assert_eq!(a.disc_area(p), area, "robot at {p:?}");
    }
    // two robots on one spot cover it once; a disc half over the edge counts its inside half; far away, 0
    let area = a.area_coverage(&[[0.05, 0.05], [0.05, 0.05]]);
    assert!((area - disc).abs() < 0.02 * disc, "{area}");
    let half = a.area_coverage(&[[0.5, 0.0]]);
    assert!((half - disc / 2.0).abs() < 0.02 * disc, "{half}");
    assert_eq!(a.disc_area([0.5, 0.0]), half);
    assert_eq!(a.area_coverage(&[[1.5, 1.5]]), 0.0);
    assert_eq!(a.disc_area([1.5, 1.5]), 0.0);
    // robots on a lattice finer than the radius cover everything
    let grid: Vec<[f64; 2]> = (0..10)
        .flat_map(|i| (0..10).map(move |j| [-0.45 + 0.1 * i as f64, -0.45 + 0.1 * j as f64]))
        .collect();
    assert_eq!(a.area_coverage(&grid), 1.0);
}

#[test]
fn observation_slots_hold_what_their_names_say() {
    let mut a = square(0.5, 3);
    let l = a.layout("robot");
    assert_eq!(l.len(), a.obs_len());
    assert_eq!(l.len(), 192);
    let mut s = Scene::new(&[[0.05, 0.05], [0.25, 0.05], [-0.05, 0.35]]);
    s.v = vec![[0.1, -0.2], [0.3, 0.0], [0.0, 0.0]];
    let o = observe(&mut a, &s, 0);
    let at = |n: &str| o[l.index(n).unwrap()] as f64;
    assert!((at("self.x") - 0.05).abs() < 1e-6 && (at("self.vy") + 0.2).abs() < 1e-6);
    // neighbours by distance: (0.25, 0.05) at 0.2, then (-0.05, 0.35) at 0.316
    assert!((at("nb0.dx") - 0.2).abs() < 1e-6 && at("nb0.dy").abs() < 1e-6);
    assert!((at("nb0.dvx") - 0.2).abs() < 1e-6 && (at("nb0.dvy") - 0.2).abs() < 1e-6);
    assert!((at("nb1.dx") + 0.1).abs() < 1e-6 && (at("nb1.dy") - 0.3).abs() < 1e-6);
    assert!(at("nb2.dx") == 0.0 && at("nb5.dvy") == 0.0, "padding");
    // inside: the target cell's slots are zero
    assert!(at("target.dx") == 0.0 && at("target.dvx") == 0.0);
    // free cells nearest first: the first is 0.1 < d away (cells within r_avoid/2 = 0.1 are occupied)
    let d0 = at("cell0.dx").hypot(at("cell0.dy"));
    let d1 = at("cell1.dx").hypot(at("cell1.dy"));
    assert!(d0 > 0.1 && d0 <= d1 + 1e-9, "{d0} {d1}");
    // outside: the target slots point to the nearest cell, relative velocity -v
    let mut s = Scene::new(&[[0.8, 0.05]]);
    s.v = vec![[0.1, 0.2]];
    let o = observe(&mut a, &s, 0);
    let at = |n: &str| o[l.index(n).unwrap()] as f64;
    assert!((at("target.dx") + 0.35).abs() < 1e-6 && at("target.dy").abs() < 1e-6);
    assert!((at("target.dvx") + 0.1).abs() < 1e-6 && (at("target.dvy") + 0.2).abs() < 1e-6);
}

#[test]
fn the_centroid_slots_hold_the_observers_voronoi_centroid_in_the_shape() {
    let mut with = Assembly::new(
        AssemblySpec {
            observe_extra: vec![ObserveExtra::VoronoiCentroid],
            ..spec(0.5)
        },
        &common::root().join("tests/data/x.toml"),
        3,
        2.0,
    )
    .unwrap();
    let mut without = square(0.5, 3);
    let l = with.layout("robot");
    assert_eq!((l.len(), with.obs_len()), (194, 194));
    assert_eq!(l.index("centroid.dx"), Some(192));
    // the square's cells centred at -0.45 ... 0.45; robot 0 at the centre, a neighbour 0.2 m east and
    // one 0.9 m east (beyond 2 r_sense = 0.8 m, so it takes none of robot 0's cells)
    let s = Scene::new(&[[0.05, 0.05], [0.25, 0.05], [0.95, 0.05]]);
    let o = observe(&mut with, &s, 0);
    assert_eq!(
        &o[..192],
        &observe(&mut without, &s, 0)[..],
        "the paper's part unchanged"
    );
    // brute force: the cells within r_sense of robot 0 no nearer to robot 1, their mean minus p
    let p = s.p[0];
    let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let mut own = Vec::new();
    for i in 0..10 {
        for j in 0..10 {
            let g = [-0.45 + 0.1 * i as f64, -0.45 + 0.1 * j as f64];
            if dist(g, p) <= 0.4 && dist(g, s.p[1]) >= dist(g, p) {
                own.push(g);
            }
        }
    }
    let n = own.len() as f64;
    let c = [
        own.iter().map(|g| g[0]).sum::<f64>() / n - p[0],
        own.iter().map(|g| g[1]).sum::<f64>() / n - p[1],
    ];
    assert!(
        (o[192] as f64 - c[0]).abs() < 1e-6 && (o[193] as f64 - c[1]).abs() < 1e-6,
        "{:?} against {c:?}",
        &o[192..]
    );
    // the neighbour to the east pushes the centroid west
    assert!(c[0] < -0.05, "{c:?}");
    // the task's own function, which the Lloyd term of the mean-shift rule uses, agrees
    let t = with.voronoi_centroid(p, &[s.p[1], s.p[2]]).unwrap();
    assert!((t[0] - p[0] - c[0]).abs() < 1e-12 && (t[1] - p[1] - c[1]).abs() < 1e-12);
    // outside the shape and beyond r_sense of every cell: zero
    let far = Scene::new(&[[1.5, 1.5]]);
    assert_eq!(&observe(&mut with, &far, 0)[192..], &[0.0, 0.0]);
}

#[test]
fn more_free_cells_than_slots_are_subsampled_evenly_from_nearest_to_farthest() {
    let mut a = square(0.5, 1);
    let s = Scene::new(&[[0.05, 0.05]]);
    let o = observe(&mut a, &s, 0);
    let l = a.layout("robot");
    let first = l.index("cell0.dx").unwrap();
    let d: Vec<f64> = (0..80)
        .map(|k| (o[first + 2 * k] as f64).hypot(o[first + 2 * k + 1] as f64))
        .collect();
    // about 40 free cells lie within 0.4 of a cell centre here: fewer than 80, so the tail is padding
    let used = d.iter().filter(|&&x| x > 0.0).count();
    assert!(used > 30 && used < 80, "{used}");
    assert!(
        d[..used].windows(2).all(|w| w[0] <= w[1] + 1e-6),
        "sorted by distance"
    );
    // a bigger sensing radius: more than 80 free cells, so an even subsample spanning near to far
    let mut sp = spec(0.5);
    sp.r_sense = 0.7;
    let mut a = Assembly::new(sp, &common::root().join("tests/data/x.toml"), 1, 2.0).unwrap();
    let o = observe(&mut a, &s, 0);
    let d: Vec<f64> = (0..80)
        .map(|k| (o[first + 2 * k] as f64).hypot(o[first + 2 * k + 1] as f64))
        .collect();
    assert!(d.iter().all(|&x| x > 0.0), "all 80 slots used");
    assert!(d.windows(2).all(|w| w[0] <= w[1] + 1e-6));
    assert!(
        d[79] > 0.6,
        "the subsample reaches the far cells: {}",
        d[79]
    );
}

#[test]
fn randomised_shapes_always_stay_inside_the_arena() {
    let w = common::world(
        r#"
        [arena]
        kind = "walled"
        half_width = 2.4
        [[population]]
        team = "robot"
        robot = "../robots/omni_disc.urdf"
        count = 30
        [task]
        kind = "assembly"
        shape = "../worlds/shapes/star.toml"
        train_shapes = ["../worlds/shapes/t.toml", "../worlds/shapes/ring.toml", "../worlds/shapes/cross.toml"]
        randomise = true
        "#,
    );
    let mut env = swarmlens::task::Env::new(&w, 0).unwrap();
    let mut names = std::collections::BTreeSet::new();
    for seed in 0..200 {
        env.reset(seed).unwrap();
        let swarmlens::task::Task::Assembly(a) = env.task() else {
            panic!()
        };
        let half = a.shape().l_cell() / 2.0;
        for c in a.shape().cells() {
            assert!(
                c[0].abs() + half <= 2.4 && c[1].abs() + half <= 2.4,
                "seed {seed}: cell {c:?} leaves the arena"
            );
        }
        names.insert(a.shape().name().to_string());
    }
    assert_eq!(names.len(), 3, "every training shape is drawn: {names:?}");
}

#[test]
fn potential_based_shaping_rewards_progress_towards_the_shape_only() {
    let a = Assembly::new(spec(0.5), &common::root().join("tests/data/x.toml"), 1, 2.0).unwrap();
    let nobody = View {
        arena: Arena::Walled { half_width: 2.0 },
        positions: &[],
        velocities: &[],
        headings: &[],
        teams: &[],
    };
    let mut scratch = swarmlens::task::assembly::Scratch::default();
    let mut phi_at = |p: [f64; 2]| {
        let o = swarmlens::spatial::Observer {
            pos: p,
            vel: [0.0; 2],
            heading: 0.0,
            team: 0,
            exclude: None,
        };
        a.potential_with(2.0, 0.0, &nobody, &o, &mut scratch)
    };
    assert_eq!(phi_at([0.05, 0.05]), 0.0, "no shaping inside");
    // 1.0 m right of the edge cell centre (0.45, 0.05): 1.0 - 0.0707 outside the inside radius
    let phi = phi_at([1.45, 0.05]);
    assert!(
        (phi + 2.0 * (1.0 - 0.1f64 / 2.0f64.sqrt())).abs() < 1e-9,
        "{phi}"
    );
    // in an environment: a robot driven towards the shape earns the shaping term, away from it pays it
    let w = common::world(
        r#"
        [arena]
        kind = "walled"
        half_width = 2.0
        [[population]]
        team = "robot"
        robot = "../robots/omni_disc.urdf"
        count = 1
        heading = 0.0
        spawn = { kind = "uniform", min = [1.5, 0.0], max = [1.5, 0.0] }
        [task]
        kind = "assembly"
        shape = "data/shapes/square.toml"
        r_avoid = 0.2
        [[task.reward]]
        term = "potential"
        weight = 1.0
        gamma = 1.0
        "#,
    );
    for (push, sign) in [(-1.0f32, 1.0), (1.0, -1.0)] {
        let mut env = swarmlens::task::Env::new(&w, 0).unwrap();
        let x0 = env.sim().positions()[0][0];
        let r = env.step(&[&[push, 0.0]]).unwrap().rewards[0][0] as f64;
        let x1 = env.sim().positions()[0][0];
        assert!(
            (r - sign * (x1 - x0).abs()).abs() < 1e-4 && r * sign > 0.005,
            "push {push}: reward {r}, moved {}",
            x1 - x0
        );
    }
}

/// The TOML text of a world with two robots at rest at `a` and `b`, the small square shape, r_avoid 0.2, and
/// the task settings `extra`.
fn two_robots(a: [f64; 2], b: [f64; 2], extra: &str) -> String {
    let population = |name: &str, p: [f64; 2]| {
        format!(
            r#"
        [[population]]
        name = "{name}"
        team = "robot"
        robot = "../robots/omni_disc.urdf"
        count = 1
        heading = 0.0
        spawn = {{ kind = "uniform", min = [{x}, {y}], max = [{x}, {y}] }}"#,
            x = p[0],
            y = p[1]
        )
    };
    format!(
        r#"
        [arena]
        kind = "walled"
        half_width = 2.0
        {}
        {}
        [task]
        kind = "assembly"
        shape = "data/shapes/square.toml"
        r_avoid = 0.2
        {extra}
        "#,
        population("a", a),
        population("b", b)
    )
}

/// Two robots at rest 0.1 m apart, far outside the square (no sparse reward), with the task settings `extra`.
fn two_close_robots(extra: &str) -> swarmlens::world::World {
    common::world(&two_robots([1.5, -0.05], [1.5, 0.05], extra))
}

#[test]
fn spacing_shaping_rewards_robots_that_move_apart_inside_r_avoid_and_charges_those_that_close_in() {
    // two robots 0.1 m apart, far outside the shape (no sparse reward), r_avoid 0.2: each one's potential is
    // -spacing * (0.2 - d), so with a discount of 1 a step earns spacing times the change of distance
    let w = two_close_robots("[[task.reward]]\nterm = \"potential\"\nspacing = 2.0\ngamma = 1.0");
    let dist = |env: &swarmlens::task::Env| {
        let p = env.sim().positions();
        ((p[0][0] - p[1][0]).powi(2) + (p[0][1] - p[1][1]).powi(2)).sqrt()
    };
    for (push, sign) in [(1.0f32, 1.0), (-1.0, -1.0)] {
        let mut env = swarmlens::task::Env::new(&w, 0).unwrap();
        let d0 = dist(&env);
        assert!((d0 - 0.1).abs() < 1e-9, "{d0}");
        // robot a pushed down and b up (apart), or the other way (together)
        let rewards = env.step(&[&[0.0, -push, 0.0, push]]).unwrap().rewards;
        let d1 = dist(&env);
        assert!(
            sign * (d1 - d0) > 0.005,
            "push {push}: distance {d0} -> {d1}"
        );
        for r in &rewards[0] {
            let r = *r as f64;
            assert!(
                (r - 2.0 * (d1 - d0)).abs() < 1e-4,
                "push {push}: reward {r}, distance {d0} -> {d1}"
            );
        }
    }
}

#[test]
fn a_spacing_cost_charges_every_step_spent_inside_r_avoid() {
    // two robots at rest 0.1 m apart, r_avoid 0.2: each pays cost * 0.1 per step, for as long as it stays
    let w = two_close_robots("[[task.reward]]\nterm = \"spacing_cost\"\nweight = 3.0");
    let mut env = swarmlens::task::Env::new(&w, 0).unwrap();
    for step in 0..5 {
        let rewards = env.step(&[&[0.0; 4]]).unwrap().rewards;
        for r in &rewards[0] {
            assert!((*r as f64 + 0.3).abs() < 1e-6, "step {step}: reward {r}");
        }
    }
}

/// Robot `a` at rest at a cell centre in the middle of the square (rewarded), robot `b` far outside it
/// (not rewarded): the world's TOML text.
fn one_in_one_out(extra: &str) -> String {
    two_robots([0.05, 0.05], [1.5, 0.0], extra)
}

/// A world with the task setting `extra` is refused, its error naming `key`.
fn assert_refused(extra: &str, key: &str) {
    let text = one_in_one_out(extra);
    let bad = swarmlens::world::World::from_str(&text, &common::root().join("tests/inline.toml"))
        .and_then(|w| swarmlens::task::Env::new(&w, 0).map(|_| ()));
    assert!(
        bad.as_ref().is_err_and(|e| e.to_string().contains(key)),
        "{extra}: {:?}",
        bad.err()
    );
}

#[test]
fn a_team_share_of_the_reward_splits_the_rewarded_robots_reward_with_the_team() {
    for (w, want) in [(0.0, [1.0, 0.0]), (0.5, [0.75, 0.25]), (1.0, [0.5, 0.5])] {
        let world = common::world(&one_in_one_out(&format!(
            "[[task.reward]]\nterm = \"team\"\nweight = {w}"
        )));
        let mut env = swarmlens::task::Env::new(&world, 0).unwrap();
        let rewards = env.step(&[&[0.0; 4]]).unwrap().rewards;
        for (r, want) in rewards[0].iter().zip(want) {
            assert!(
                (*r as f64 - want).abs() < 1e-6,
                "team_reward {w}: {:?}",
                rewards[0]
            );
        }
    }
    assert_refused("[[task.reward]]\nterm = \"team\"\nweight = 1.5", "team");
}

#[test]
fn a_missing_shape_file_is_the_worlds_error_naming_its_key() {
    let star = std::fs::read_to_string(common::root().join("worlds/star_assembly.toml")).unwrap();
    let file = common::root().join("worlds/inline_missing_shape.toml");
    let cases = [
        (
            star.replacen("shapes/star.toml", "shapes/nope.toml", 1),
            "shape",
        ),
        (
            star.replacen(
                "occupancy_factor = 0.5",
                "train_shapes = [\"shapes/star.toml\", \"shapes/nope.toml\"]\noccupancy_factor = 0.5",
                1,
            ),
            "train_shapes",
        ),
    ];
    for (text, field) in cases {
        assert_ne!(text, star);
        let err = swarmlens::world::World::from_str(&text, &file)
            .and_then(|w| swarmlens::task::Env::new(&w, 0).map(|_| ()))
            .expect_err("a missing shape file must fail")
            .to_string();
        assert!(
            err.contains("inline_missing_shape.toml")
                && err.contains(&format!("{field}:"))
                && err.contains("nope.toml"),
            "{err}"
        );
    }
}

#[test]
fn a_difference_reward_pays_each_robot_the_cells_only_it_occupies() {
    // the 10 x 10 square of 0.1 m cells, r_avoid 0.2: a robot occupies the cells within 0.1 m, at most
    // pi of them per unit of the reward (pi 0.1^2 / 0.1^2)
    let centres: Vec<[f64; 2]> = (0..100)
        .map(|k| [-0.45 + 0.1 * (k % 10) as f64, -0.45 + 0.1 * (k / 10) as f64])
        .collect();
    let within = |p: [f64; 2], c: &[f64; 2]| (p[0] - c[0]).hypot(p[1] - c[1]) < 0.1;
    let a = [0.02, 0.03];
    for b in [[0.27, 0.23], [0.09, 0.06]] {
        let reward = |w: f64| {
            let world = common::world(&two_robots(
                a,
                b,
                &format!("[[task.reward]]\nterm = \"difference\"\nweight = {w}"),
            ));
            let mut env = swarmlens::task::Env::new(&world, 0).unwrap();
            env.step(&[&[0.0; 4]]).unwrap().rewards[0].clone()
        };
        let (with, without) = (reward(1.0), reward(0.0));
        for (i, (p, q)) in [(a, b), (b, a)].into_iter().enumerate() {
            let alone = centres
                .iter()
                .filter(|c| within(p, c) && !within(q, c))
                .count();
            let got = (with[i] - without[i]) as f64;
            let want = alone as f64 / std::f64::consts::PI;
            assert!(
                (got - want).abs() < 1e-5,
                "robots at {a:?} and {b:?}: robot {i} gets {got}, its own cells {alone} give {want}"
            );
        }
    }
    // overlapping discs earn less than apart ones
    let own = |b: [f64; 2]| {
        let world = common::world(&two_robots(
            a,
            b,
            "[[task.reward]]\nterm = \"difference\"\nweight = 1",
        ));
        let mut env = swarmlens::task::Env::new(&world, 0).unwrap();
        env.step(&[&[0.0; 4]]).unwrap().rewards[0][0]
    };
    assert!(own([0.09, 0.06]) < own([0.27, 0.23]));
    assert_refused(
        "[[task.reward]]\nterm = \"difference\"\nweight = -1",
        "difference",
    );
}

#[test]
fn the_sole_intruder_is_the_robot_whose_removal_alone_would_give_the_reward() {
    // brute force over random scenes: remove each robot i, occupancy held as it is, and count the robots
    // whose 0/1 reward turns from 0 to 1; that is the number that name i their sole intruder
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut sole_cases = 0;
    for scene in 0..200 {
        let n = 4 + scene % 9;
        let mut a = square(0.5, n);
        let p: Vec<[f64; 2]> = (0..n)
            .map(|_| [rng.random_range(-0.55..0.55), rng.random_range(-0.55..0.55)])
            .collect();
        let full = Scene::new(&p);
        a.update_occupancy(&full.p);
        let occupied = a.occupied().to_vec();
        let view = full.view();
        let mut scratch = Default::default();
        let mut named = vec![0usize; n];
        for j in 0..n {
            if let Some(i) = a.sole_intruder(&view, &view.observer(j), &occupied, &mut scratch) {
                assert_ne!(i, j);
                assert_eq!(
                    a.reward(&view, &view.observer(j), &occupied, &mut scratch),
                    0.0
                );
                named[i] += 1;
                sole_cases += 1;
            }
        }
        for (i, &count) in named.iter().enumerate() {
            let rest: Vec<[f64; 2]> = (0..n).filter(|&k| k != i).map(|k| p[k]).collect();
            let without = Scene::new(&rest);
            let wview = without.view();
            let mut gained = 0;
            for (j_rest, j) in (0..n).filter(|&k| k != i).enumerate() {
                let before = a.reward(&view, &view.observer(j), &occupied, &mut scratch);
                let after = a.reward(&wview, &wview.observer(j_rest), &occupied, &mut scratch);
                assert!(
                    after >= before,
                    "removing a robot never takes a reward away"
                );
                gained += (after - before) as usize;
            }
            assert_eq!(count, gained, "scene {scene}, robot {i} of {p:?}");
        }
    }
    assert!(
        sole_cases > 20,
        "the scenes hold {sole_cases} sole intruders"
    );
}

#[test]
fn a_crowding_difference_charges_each_robot_for_the_rewards_it_alone_blocks() {
    // every cell occupied: the mean-shift condition holds, only spacing matters
    let rewards = |b: [f64; 2], w: f64| {
        let extra = format!("occupancy_factor = 100.0\n[[task.reward]]\nterm = \"crowding_difference\"\nweight = {w}");
        let world = common::world(&two_robots([0.05, 0.05], b, &extra));
        let mut env = swarmlens::task::Env::new(&world, 0).unwrap();
        env.step(&[&[0.0; 4]]).unwrap().rewards[0].clone()
    };
    // 0.14 apart inside: each keeps the other from the reward
    assert_eq!(rewards([0.19, 0.05], 0.0), vec![0.0, 0.0]);
    assert_eq!(rewards([0.19, 0.05], 2.0), vec![-2.0, -2.0]);
    // 0.3 apart: both rewarded, nothing to pay
    assert_eq!(rewards([0.35, 0.05], 2.0), vec![1.0, 1.0]);
    // one inside at the edge, one 0.13 m from it outside the shape: only the outside one pays, since
    // the inside one keeps from the reward a robot that would not earn it anyway
    let rewards = |w: f64| {
        let extra = format!("occupancy_factor = 100.0\n[[task.reward]]\nterm = \"crowding_difference\"\nweight = {w}");
        let world = common::world(&two_robots([0.45, 0.05], [0.58, 0.05], &extra));
        let mut env = swarmlens::task::Env::new(&world, 0).unwrap();
        env.step(&[&[0.0; 4]]).unwrap().rewards[0].clone()
    };
    assert_eq!(rewards(0.0), vec![0.0, 0.0]);
    assert_eq!(rewards(1.0), vec![0.0, -1.0]);
    assert_refused(
        "[[task.reward]]\nterm = \"crowding_difference\"\nweight = -1",
        "crowding_difference",
    );
}

#[test]
fn an_avoidance_reflex_pushes_robots_apart_inside_its_range_only() {
    let velocities = |b: [f64; 2], extra: &str| {
        let world = common::world(&two_robots([0.05, 0.05], b, extra));
        let mut env = swarmlens::task::Env::new(&world, 0).unwrap();
        env.step(&[&[0.0; 4]]).unwrap();
        env.sim().velocities().to_vec()
    };
    // 0.2 apart, the reflex's range 1.5 r_avoid = 0.3: pushed apart along x, equally
    let v = velocities(
        [0.25, 0.05],
        "[[dynamics.filter]]\nkind = \"reflex\"\ngain = 1.0\nrange = 1.5",
    );
    assert!(v[0][0] < -1e-3 && v[1][0] > 1e-3, "{v:?}");
    assert!(
        (v[0][0] + v[1][0]).abs() < 1e-9 && v[0][1].abs() < 1e-9,
        "{v:?}"
    );
    // a larger intrusion pushes harder
    let closer = velocities(
        [0.15, 0.05],
        "[[dynamics.filter]]\nkind = \"reflex\"\ngain = 1.0\nrange = 1.5",
    );
    assert!(closer[1][0] > v[1][0], "{closer:?} vs {v:?}");
    // out of range, or without the reflex: no push
    for (b, extra) in [
        (
            [0.4, 0.05],
            "[[dynamics.filter]]\nkind = \"reflex\"\ngain = 1.0\nrange = 1.5",
        ),
        ([0.25, 0.05], ""),
    ] {
        let v = velocities(b, extra);
        assert!(
            v.iter().all(|v| v[0] == 0.0 && v[1] == 0.0),
            "{extra}: {v:?}"
        );
    }
    // the reflex is added to the policy's action and clipped to the action box: a full push toward the
    // neighbour is slowed, not reversed, by a weak reflex
    let world = common::world(&two_robots(
        [0.05, 0.05],
        [0.25, 0.05],
        "[[dynamics.filter]]\nkind = \"reflex\"\ngain = 0.2",
    ));
    let mut env = swarmlens::task::Env::new(&world, 0).unwrap();
    env.step(&[&[1.0, 0.0, -1.0, 0.0]]).unwrap();
    let slowed = env.sim().velocities()[0][0];
    let world = common::world(&two_robots([0.05, 0.05], [0.25, 0.05], ""));
    let mut env = swarmlens::task::Env::new(&world, 0).unwrap();
    env.step(&[&[1.0, 0.0, -1.0, 0.0]]).unwrap();
    let free = env.sim().velocities()[0][0];
    assert!(slowed > 0.0 && slowed < free, "{slowed} vs {free}");
    assert_refused(
        "[[dynamics.filter]]\nkind = \"reflex\"\ngain = 1.0\nrange = 3.0",
        "range",
    );
}

#[test]
fn a_safety_shield_keeps_robots_apart_and_leaves_free_robots_alone() {
    let dist = |env: &swarmlens::task::Env| {
        let p = env.sim().positions();
        (p[0][0] - p[1][0]).hypot(p[0][1] - p[1][1])
    };
    // two robots 0.6 m apart driven at each other at full force: without the shield they end far closer
    // than r_avoid (0.2); with it no step ends closer than the shield's range, 0.2
    let run = |extra: &str| {
        let world = common::world(&two_robots([0.05, 0.05], [0.65, 0.05], extra));
        let mut env = swarmlens::task::Env::new(&world, 0).unwrap();
        let mut closest = f64::INFINITY;
        for _ in 0..60 {
            env.step(&[&[1.0, 0.0, -1.0, 0.0]]).unwrap();
            closest = closest.min(dist(&env));
        }
        (closest, dist(&env))
    };
    let (free, _) = run("");
    assert!(free < 0.1, "{free}");
    let (closest, last) = run("[[dynamics.filter]]\nkind = \"shield\"\nrange = 1.0");
    assert!(closest >= 0.2 - 1e-6, "{closest}");
    // and they are not kept needlessly far: pressed together, they settle near the range
    assert!(last < 0.25, "{last}");
    // far apart, the shield changes nothing: the same velocities bit for bit
    let velocities = |extra: &str| {
        let world = common::world(&two_robots([0.05, 0.05], [1.65, 0.05], extra));
        let mut env = swarmlens::task::Env::new(&world, 0).unwrap();
        env.step(&[&[0.3, -0.7, -0.2, 0.9]]).unwrap();
        env.sim().velocities().to_vec()
    };
    assert_eq!(
        velocities("[[dynamics.filter]]\nkind = \"shield\"\nrange = 1.0"),
        velocities("")
    );
    // a pair already too close at rest is pushed apart as fast as the force box allows: 0.1 m apart,
    // each robot gains at most 0.1 m/s in a step of 0.1 s (1 N on 1 kg), so the gap grows by 0.02 m
    let world = common::world(&two_robots(
        [0.05, 0.05],
        [0.15, 0.05],
        "[[dynamics.filter]]\nkind = \"shield\"\nrange = 1.0",
    ));
    let mut env = swarmlens::task::Env::new(&world, 0).unwrap();
    env.step(&[&[0.0; 4]]).unwrap();
    assert!((dist(&env) - 0.12).abs() < 1e-6, "{}", dist(&env));
    assert_refused(
        "[[dynamics.filter]]\nkind = \"shield\"\nrange = 2.5",
        "range",
    );
    assert_refused(
        "[[dynamics.filter]]\nkind = \"shield\"\nrange = -1.0",
        "range",
    );
}

#[test]
fn the_shield_cost_charges_each_robot_for_how_far_the_shield_moved_its_action() {
    // two robots 0.42 m apart on a diagonal, driven at each other at full force under a shield at 0.2 m:
    // the shield brakes them. Each robot pays shield_cost times the change of its action, which the velocities
    // give (mass 1 kg, 1 N per action unit, dt 0.1 s, no drag: the applied action is 10 dv). The cost
    // changes the rewards only: the motion is the same bit for bit.
    let run = |extra: &str, start_b: f64| {
        let world = common::world(&two_robots([0.05, 0.05], [start_b, start_b], extra));
        let mut env = swarmlens::task::Env::new(&world, 0).unwrap();
        let mut out = Vec::new();
        for _ in 0..40 {
            let v0 = env.sim().velocities().to_vec();
            let info = env.step(&[&[1.0, 1.0, -1.0, -1.0]]).unwrap();
            let v1 = env.sim().velocities().to_vec();
            let mut applied = Vec::new();
            env.applied_actions(0, &mut applied);
            let moved: Vec<f64> = (0..2)
                .map(|i| {
                    let given = if i == 0 { [1.0, 1.0] } else { [-1.0, -1.0] };
                    let applied_v = [10.0 * (v1[i][0] - v0[i][0]), 10.0 * (v1[i][1] - v0[i][1])];
                    // the env reports the action the shield let through: the one the velocities show
                    for c in 0..2 {
                        assert!((applied[2 * i + c] as f64 - applied_v[c]).abs() < 1e-4);
                    }
                    let applied = applied_v;
                    (applied[0] - given[0]).hypot(applied[1] - given[1])
                })
                .collect();
            out.push((
                info.rewards[0].clone(),
                moved,
                env.sim().positions().to_vec(),
            ));
        }
        out
    };
    let plain = run("[[dynamics.filter]]\nkind = \"shield\"\nrange = 1.0", 0.35);
    let costly = run("[[task.reward]]\nterm = \"shield_cost\"\nweight = 0.5\n[[dynamics.filter]]\nkind = \"shield\"\nrange = 1.0", 0.35);
    let mut charged = 0;
    for ((r0, moved, p0), (r1, _, p1)) in plain.iter().zip(&costly) {
        assert_eq!(p0, p1);
        for i in 0..2 {
            let paid = (r0[i] - r1[i]) as f64;
            assert!((paid - 0.5 * moved[i]).abs() < 1e-4, "{paid} {}", moved[i]);
            charged += usize::from(paid > 0.01);
        }
    }
    // the shield acted on both robots over several steps
    assert!(charged >= 4, "{charged}");
    // robots the shield leaves alone pay nothing
    let far = run("[[dynamics.filter]]\nkind = \"shield\"\nrange = 1.0", 1.65);
    let far_costly = run("[[task.reward]]\nterm = \"shield_cost\"\nweight = 0.5\n[[dynamics.filter]]\nkind = \"shield\"\nrange = 1.0", 1.65);
    for ((r0, _, _), (r1, _, _)) in far.iter().zip(&far_costly).take(5) {
        assert_eq!(r0, r1);
    }
    assert_refused(
        "[[task.reward]]\nterm = \"shield_cost\"\nweight = 0.5",
        "shield_cost",
    );
    assert_refused("[[task.reward]]\nterm = \"shield_cost\"\nweight = -0.5\n[[dynamics.filter]]\nkind = \"shield\"\nrange = 1.0", "shield_cost");
}

#[test]
fn under_the_shield_a_random_swarm_keeps_its_spacing() {
    // the star world, 30 robots (half of them starting in a cluster), every robot driven by random
    // forces, which keep changing direction (far harsher than a policy)
    let root = common::root();
    let run = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let world =
            swarmlens::world::World::load_with(root.join("worlds/star_assembly.toml"), &sets)
                .unwrap();
        let mut env = swarmlens::task::Env::new(&world, 5).unwrap();
        let r_avoid = match env.task() {
            swarmlens::task::Task::Assembly(a) => a.r_avoid(),
            _ => unreachable!(),
        };
        let mut rng = swarmlens::control::Random::new(5, 0);
        let mut actions = vec![0.0f32; 60];
        let (mut close, mut worst) = (Vec::new(), 0.0f64);
        for _ in 0..300 {
            let before = env.sim().positions().to_vec();
            rng.fill(&mut actions);
            env.step(&[&actions]).unwrap();
            let after = env.sim().positions();
            let d =
                |p: &[[f64; 2]], i: usize, j: usize| (p[i][0] - p[j][0]).hypot(p[i][1] - p[j][1]);
            let mut n = 0;
            for i in 0..30 {
                for j in i + 1..30 {
                    let d1 = d(after, i, j);
                    n += usize::from(d1 < r_avoid);
                    // how far a pair that started the step at least 1.01 r_avoid apart ends inside it
                    if d(&before, i, j) >= 1.01 * r_avoid {
                        worst = worst.max(1.0 - d1 / (1.01 * r_avoid));
                    }
                }
            }
            close.push(n);
        }
        (close, worst)
    };
    let (free, _) = run(&[]);
    let (shielded, worst) = run(&["dynamics.filter.shield.range=1.01"]);
    // the cluster starts with close pairs in both; the shield takes them apart and keeps them apart
    assert!(
        free[0] > 5 && shielded[0] > 5,
        "{} {}",
        free[0],
        shielded[0]
    );
    let late = |c: &[usize]| c[100..].iter().sum::<usize>();
    assert!(late(&free) > 200, "{}", late(&free));
    assert!(
        late(&shielded) * 50 < late(&free),
        "{} vs {}",
        late(&shielded),
        late(&free)
    );
    // where the force box cannot stop a pair (a robot squeezed between neighbours or pinned at a wall),
    // it ends a little inside the range, never deep
    assert!(worst < 0.15, "{worst}");
}

#[test]
fn a_reset_clears_the_applied_actions_of_the_last_episode() {
    let world = common::world(&two_robots(
        [0.05, 0.05],
        [0.35, 0.35],
        "[[dynamics.filter]]\nkind = \"shield\"\nrange = 1.0",
    ));
    let mut env = swarmlens::task::Env::new(&world, 0).unwrap();
    let mut applied = Vec::new();
    env.applied_actions(0, &mut applied);
    assert_eq!(applied, vec![0.0; 4], "zeros before the first step");
    env.step(&[&[1.0, 0.5, -1.0, -0.5]]).unwrap();
    applied.clear();
    env.applied_actions(0, &mut applied);
    assert!(applied.iter().any(|&a| a != 0.0), "{applied:?}");
    env.reset(1).unwrap();
    applied.clear();
    env.applied_actions(0, &mut applied);
    assert_eq!(applied, vec![0.0; 4], "zeros again after a reset");
}
