//! The mean-shift assembly controller (Sun et al. 2023): it fills the shape, its spring keeps the robots
//! apart, it is deterministic, and bad settings or worlds are clear errors.
mod common;

use swarmlens::baseline::meanshift::{
    LloydTerm, MeanShift, MeanShiftParams, MeanShiftTerm, SiteTerm,
};
use swarmlens::baseline::BaselineConfig;
use swarmlens::registry;
use swarmlens::task::{Env, Task};

/// Coverage and close pairs (the reward's collisions) at the end of `steps` steps of the star world with
/// seed `seed`, every robot driven by the mean-shift controller with `p`; and the actions of every step.
fn run_star(p: MeanShiftParams, seed: u64, steps: usize) -> (f64, f64, Vec<Vec<f32>>) {
    let world = common::shipped("star_assembly.toml");
    common::run_assembly(&world, seed, steps, Box::new(MeanShift::new(p)))
}

/// The mean of `points`.
fn centre(points: &[[f64; 2]]) -> [f64; 2] {
    let n = points.len() as f64;
    points
        .iter()
        .fold([0.0, 0.0], |a, g| [a[0] + g[0] / n, a[1] + g[1] / n])
}

#[test]
fn meanshift_fills_the_star_and_its_spring_sets_the_spacing() {
    // the defaults: the spring acts inside r_avoid only, so the robots crowd a little and cover most cells
    let (cov, pairs, _) = run_star(MeanShiftParams::default(), 1000, 200);
    assert!(cov > 0.85, "coverage {cov}");
    assert!(pairs > 10.0, "{pairs} close pairs");
    // a stiffer spring reaching past r_avoid leaves almost no pair closer than r_avoid, at less coverage
    let wide = MeanShiftParams {
        spacing: 1.15,
        avoid: 20.0,
        ..MeanShiftParams::default()
    };
    let (cov_w, pairs_w, _) = run_star(wide, 1000, 200);
    assert!(pairs_w <= 2.0, "{pairs_w} close pairs");
    assert!(cov_w > 0.6 && cov_w < cov, "coverage {cov_w} against {cov}");
    // the zero controller leaves the robots where they start
    let world = common::shipped("star_assembly.toml");
    let mut env = Env::new(&world, 1000).unwrap();
    for _ in 0..200 {
        env.step(&[&[0.0; 60]]).unwrap();
    }
    let names = env.task().metric_names();
    let zero = env.metrics()[names.iter().position(|x| *x == "coverage").unwrap()];
    assert!(cov > zero + 0.3, "{cov} against zero's {zero}");
}

#[test]
fn meanshift_is_deterministic_and_its_actions_stay_in_the_force_box() {
    let (_, _, a) = run_star(MeanShiftParams::default(), 7, 60);
    let (_, _, b) = run_star(MeanShiftParams::default(), 7, 60);
    assert_eq!(a, b);
    assert!(a.iter().flatten().all(|x| x.is_finite() && x.abs() <= 1.0));
    let (_, _, c) = run_star(MeanShiftParams::default(), 8, 60);
    assert_ne!(a, c);
}

#[test]
fn the_three_terms_point_where_they_should() {
    let world = common::shipped("star_assembly.toml");
    let env = Env::new(&world, 1).unwrap();
    let Task::Assembly(task) = env.task() else {
        panic!("an assembly world")
    };
    let only = |enter: f64, explore: f64, avoid: f64| MeanShiftParams {
        enter,
        explore,
        avoid,
        ..MeanShiftParams::default()
    };
    let shape = task.shape();
    // entering: from far outside, straight at the nearest cell centre
    let p = [2.3, 2.3];
    let (k, _) = shape.nearest_cell(p);
    let g = shape.cells()[k];
    let v = MeanShift::new(only(1.0, 0.0, 0.0)).desired(task, p, &[p]);
    assert!((v[0] - (g[0] - p[0])).abs() < 1e-12 && (v[1] - (g[1] - p[1])).abs() < 1e-12);
    // inside, the entering term is off
    let inside = shape.cells()[shape.len() / 2];
    assert_eq!(
        MeanShift::new(only(1.0, 0.0, 0.0)).desired(task, inside, &[inside]),
        [0.0, 0.0]
    );
    // interacting: two robots 0.1 m apart are pushed apart along their line, by avoid * (R - d)
    let q = [inside[0] + 0.1, inside[1]];
    let v = MeanShift::new(only(0.0, 0.0, 2.0)).desired(task, inside, &[inside, q]);
    let want = 2.0 * (task.r_avoid() - 0.1);
    assert!((v[0] + want).abs() < 1e-12 && v[1].abs() < 1e-12, "{v:?}");
    // beyond R, nothing
    let far = [inside[0] + task.r_avoid() + 0.01, inside[1]];
    let v = MeanShift::new(only(0.0, 0.0, 2.0)).desired(task, inside, &[inside, far]);
    assert_eq!(v, [0.0, 0.0]);
    // exploring: from the cell farthest from the shape's centre (a star tip) the free cells lie inward,
    // so the mean-shift vector points back toward the centre
    let cells = shape.cells();
    let c = centre(cells);
    let tip = *cells
        .iter()
        .max_by(|a, b| {
            let da = (a[0] - c[0]).hypot(a[1] - c[1]);
            let db = (b[0] - c[0]).hypot(b[1] - c[1]);
            da.total_cmp(&db)
        })
        .unwrap();
    let v = MeanShift::new(only(0.0, 1.0, 0.0)).desired(task, tip, &[tip]);
    let inward = (c[0] - tip[0]) * v[0] + (c[1] - tip[1]) * v[1];
    assert!(
        inward > 0.5 * v[0].hypot(v[1]) * (c[0] - tip[0]).hypot(c[1] - tip[1]),
        "{v:?} from {tip:?} toward {c:?}"
    );
}

#[test]
fn the_lloyd_term_moves_a_robot_to_the_centroid_of_its_voronoi_cell() {
    let world = common::shipped("star_assembly.toml");
    let env = Env::new(&world, 1).unwrap();
    let Task::Assembly(task) = env.task() else {
        panic!("an assembly world")
    };
    let shape = task.shape();
    let r = task.spec.r_sense;
    // the cell nearest the shape's centre of mass: the star's core, cells all round within r_sense
    let cells = shape.cells();
    let p = cells[shape.nearest_cell(centre(cells)).0];
    // brute force: the mean of the cells within r of p that no robot of `others` is nearer to
    let brute = |others: &[[f64; 2]]| {
        let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
        let own: Vec<[f64; 2]> = cells
            .iter()
            .copied()
            .filter(|&g| dist(g, p) <= r && others.iter().all(|&q| dist(g, q) >= dist(g, p)))
            .collect();
        centre(&own)
    };
    let lloyd = MeanShiftParams {
        enter: 0.0,
        explore: 0.0,
        avoid: 0.0,
        term: vec![MeanShiftTerm::Lloyd(LloydTerm { gain: 2.0 })],
        ..MeanShiftParams::default()
    };
    let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9;
    // alone: the centroid of every cell within r_sense; the term is lloyd * (c - p)
    let mut ms = MeanShift::new(lloyd.clone());
    let c = ms.voronoi_centroid(task, p, &[p]).unwrap();
    assert!(close(c, brute(&[])), "{c:?} against {:?}", brute(&[]));
    let v = ms.desired(task, p, &[p]);
    assert!(
        close(v, [2.0 * (c[0] - p[0]), 2.0 * (c[1] - p[1])]),
        "{v:?}"
    );
    // a neighbour 0.2 m to the east takes the cells nearer to it: the robot is sent west
    let q = [p[0] + 0.2, p[1]];
    let c2 = ms.voronoi_centroid(task, p, &[p, q]).unwrap();
    assert!(close(c2, brute(&[q])), "{c2:?} against {:?}", brute(&[q]));
    assert!(c2[0] < c[0] - 0.05, "{c2:?} against {c:?} alone");
    // a robot farther than 2 r_sense changes nothing; without the entry the term is absent
    let far = [p[0] + 2.0 * r + 0.01, p[1]];
    assert_eq!(ms.voronoi_centroid(task, p, &[p, far]), Some(c));
    let off = MeanShiftParams {
        term: vec![],
        ..lloyd
    };
    assert_eq!(MeanShift::new(off).desired(task, p, &[p, q]), [0.0, 0.0]);
}

#[test]
fn the_site_term_moves_a_robot_off_the_shapes_edge_to_the_free_corner_of_a_triangle() {
    let world = common::shipped("star_assembly.toml");
    let env = Env::new(&world, 1).unwrap();
    let Task::Assembly(task) = env.task() else {
        panic!("an assembly world")
    };
    let shape = task.shape();
    let cells = shape.cells();
    let core = cells[shape.nearest_cell(centre(cells)).0];
    let full = task.disc_area(core);
    // walk out from the core (along +x, towards an arm) to where the disc overhangs the edge
    let mut p = core;
    while task.disc_area(p) > 0.6 * full {
        p[0] += 0.005;
    }
    let u = [-1.0, 0.0]; // back towards the core
    let sp = 1.02 * task.r_avoid();
    let h = sp * 3f64.sqrt() / 2.0;
    // two robots whose triangle's free corner `c` lies 0.1 m inside of p; their other corner is out of
    // sensing range
    let c = [p[0] + 0.1 * u[0], p[1] + 0.1 * u[1]];
    let a = [c[0] + h * u[0], c[1] + sp / 2.0];
    let b = [c[0] + h * u[0], c[1] - sp / 2.0];
    assert!(task.disc_area(c) > task.disc_area(p));
    let site = MeanShiftParams {
        enter: 0.0,
        explore: 0.0,
        avoid: 0.0,
        term: vec![MeanShiftTerm::Site(SiteTerm {
            gain: 4.0,
            spacing: 1.02,
        })],
        ..MeanShiftParams::default()
    };
    let close = |x: [f64; 2], y: [f64; 2]| (x[0] - y[0]).abs() < 1e-9 && (x[1] - y[1]).abs() < 1e-9;
    let mut ms = MeanShift::new(site.clone());
    let got = ms.best_site(task, p, &[p, a, b], 1.02).expect("a site");
    assert!(close(got, c), "{got:?} against {c:?}");
    let v = ms.desired(task, p, &[p, a, b]);
    assert!(
        close(v, [4.0 * (c[0] - p[0]), 4.0 * (c[1] - p[1])]),
        "{v:?}"
    );
    // taken by another robot, the corner is no site: what is chosen instead (a corner of a triangle with
    // the newcomer) is free and covers more than p; alone, a robot has none
    let taken = [c[0] - 0.01, c[1]];
    let team = [p, a, b, taken];
    let other = ms.best_site(task, p, &team, 1.02).expect("another site");
    assert!(!close(other, c));
    let dist = |x: [f64; 2], y: [f64; 2]| (x[0] - y[0]).hypot(x[1] - y[1]);
    assert!(team[1..].iter().all(|&q| dist(q, other) >= 0.999 * sp));
    assert!(task.disc_area(other) > task.disc_area(p));
    assert_eq!(ms.best_site(task, p, &[p], 1.02), None);
    // a robot on its triangle's corner in the core, its disc wholly in the shape, stays
    let (a2, b2) = (
        [core[0] + h, core[1] + sp / 2.0],
        [core[0] + h, core[1] - sp / 2.0],
    );
    assert_eq!(ms.best_site(task, core, &[core, a2, b2], 1.02), None);
    assert_eq!(ms.desired(task, core, &[core, a2, b2]), [0.0, 0.0]);
    // without the entry the term is absent
    let off = MeanShiftParams {
        term: vec![],
        ..site
    };
    assert_eq!(MeanShift::new(off).desired(task, p, &[p, a, b]), [0.0, 0.0]);
}

#[test]
fn bad_settings_and_worlds_are_clear_errors() {
    let dir = common::tempdir();
    let path = dir.path().join("c.toml");
    let bad = |text: &str| -> String {
        std::fs::write(&path, text).unwrap();
        BaselineConfig::load(&path).unwrap_err().to_string()
    };
    let e = bad("[meanshift]\nspacing = 3.0\n");
    assert!(
        e.contains("c.toml") && e.contains("[meanshift]") && e.contains("spacing"),
        "{e}"
    );
    let e = bad("[meanshift]\nspeed = 0.0\n");
    assert!(e.contains("speed"), "{e}");
    let e = bad("[meanshift]\navoid = nan\n");
    assert!(e.contains("avoid"), "{e}");
    let e = bad("[[meanshift.term]]\nkind = \"lloyd\"\ngain = -1.0\n");
    assert!(
        e.contains("meanshift.term[0] (lloyd)") && e.contains("gain"),
        "{e}"
    );
    let e = bad("[[meanshift.term]]\nkind = \"site\"\ngain = 1.0\nspacing = 0.9\n");
    assert!(e.contains("(site)") && e.contains("spacing"), "{e}");
    // the old flat keys: refused, the new form named
    let e = bad("[meanshift]\nlloyd = 2.0\n");
    assert!(
        e.contains("lloyd") && e.contains("[[meanshift.term]] kind = \"lloyd\", gain = 2.0"),
        "{e}"
    );
    let e = bad("[meanshift]\nstiffness = 1.0\n");
    assert!(e.contains("stiffness"), "{e}");
    std::fs::write(&path, "[meanshift]\nspacing = 1.1\n").unwrap();
    assert_eq!(BaselineConfig::load(&path).unwrap().meanshift.spacing, 1.1);
    // by name, like every controller; a pursuit world is refused when it acts
    let mut ctl = registry::builtin("meanshift", 0, 1, None).unwrap();
    let world = common::shipped("pursuit_open.toml");
    let mut env = Env::new(&world, 1).unwrap();
    let n = env.members(0).len();
    let e = ctl
        .act(&mut env, 0, &mut vec![0.0; 2 * n])
        .unwrap_err()
        .to_string();
    assert!(e.contains("assembly"), "{e}");
}
