//! The CAPT assembly planner (Turpin et al. 2014): its goals are spaced, its assignment is optimal, under the
//! safety shield it fills the star to the packing's level, it is deterministic, and bad settings or worlds
//! are clear errors. Its decentralised form (D-CAPT, `swap_range`) exchanges goals between neighbours until
//! no neighbouring pair can lower its summed squared distance, and fills the star as the centralised one does.
mod common;

use swarmlens::baseline::capt::{Capt, CaptParams, Plan};
use swarmlens::baseline::BaselineConfig;
use swarmlens::control::{act_all, Controller};
use swarmlens::registry;
use swarmlens::task::assembly::Assembly;
use swarmlens::task::{Env, Task};
use swarmlens::world::World;

fn star(shield: bool) -> World {
    let path = common::root().join("worlds").join("star_assembly.toml");
    let sets: Vec<String> = if shield {
        vec!["dynamics.filter.shield.range=1.01".into()]
    } else {
        Vec::new()
    };
    World::load_with(path, &sets).unwrap()
}

/// The assembly task of an environment of the star world.
fn assembly(env: &Env) -> &Assembly {
    let Task::Assembly(task) = env.task() else {
        panic!("the star world is an assembly world")
    };
    task
}

/// Coverage and close pairs at the end of `steps` steps of `world` with seed `seed` under CAPT, and every
/// step's actions.
fn run(world: &World, seed: u64, steps: usize) -> (f64, f64, Vec<Vec<f32>>) {
    common::run_assembly(
        world,
        seed,
        steps,
        Box::new(Capt::new(CaptParams::default())),
    )
}

#[test]
fn capt_goals_are_spaced_and_the_assignment_cannot_be_improved_by_a_swap() {
    let world = star(false);
    let env = Env::new(&world, 1000).unwrap();
    let task = assembly(&env);
    let start: Vec<[f64; 2]> = env.sim().positions().to_vec();
    let capt = Capt::new(CaptParams::default());
    let plan = capt.make_plan(task, &start, 0.5, 0);
    let goals: Vec<[f64; 2]> = plan.goal.iter().map(|g| g.expect("a goal each")).collect();
    assert_eq!(goals.len(), 30);
    let r = 1.02 * task.r_avoid();
    for i in 0..goals.len() {
        for j in 0..i {
            let d = (goals[i][0] - goals[j][0]).hypot(goals[i][1] - goals[j][1]);
            assert!(d >= r * (1.0 - 1e-9), "goals {i} and {j} are {d} m apart");
        }
    }
    assert!(
        plan.goal_coverage > 0.9,
        "goals cover {}",
        plan.goal_coverage
    );
    // the minimum sum of squared distances: no exchange of two robots' goals lowers it
    let sq = |s: [f64; 2], g: [f64; 2]| (s[0] - g[0]).powi(2) + (s[1] - g[1]).powi(2);
    for i in 0..30 {
        for j in 0..i {
            let now = sq(start[i], goals[i]) + sq(start[j], goals[j]);
            let swapped = sq(start[i], goals[j]) + sq(start[j], goals[i]);
            assert!(
                swapped >= now - 1e-9,
                "swapping {i} and {j}: {swapped} < {now}"
            );
        }
    }
    // every path ends together, at the longest path's length over the speed
    let longest = start
        .iter()
        .zip(&goals)
        .map(|(s, g)| sq(*s, *g).sqrt())
        .fold(0.0, f64::max);
    assert!((plan.t_f - longest / 0.5).abs() < 1e-12);
}

#[test]
fn capt_fills_the_star_under_the_shield_beyond_the_learned_policies() {
    // the shipped policy covers 0.81 of the star on the test seeds under the shield; the planner, which
    // knows the whole shape, reaches the packing's level with no pair closer than r_avoid at the end
    let (cov, pairs, _) = run(&star(true), 1000, 300);
    assert!(cov > 0.86, "coverage {cov}");
    assert_eq!(pairs, 0.0, "{pairs} close pairs");
    // the zero controller leaves the start cluster where it is
    let zero_ctl = registry::builtin("zero", 0, 1, None).unwrap();
    let (zero, _, _) = common::run_assembly(&star(true), 1000, 300, zero_ctl);
    assert!(cov > zero + 0.4, "{cov} against zero's {zero}");
}

#[test]
fn capt_is_deterministic_replans_each_episode_and_its_actions_stay_in_the_force_box() {
    let world = star(false);
    let (_, _, a) = run(&world, 7, 40);
    let (_, _, b) = run(&world, 7, 40);
    assert_eq!(a, b);
    assert!(a.iter().flatten().all(|x| x.is_finite() && x.abs() <= 1.0));
    // one controller over two episodes acts in the second as a fresh one does: it plans again at the reset
    let mut env = Env::new(&world, 7).unwrap();
    let mut ctls: Vec<Box<dyn Controller>> = vec![Box::new(Capt::new(CaptParams::default()))];
    let mut acts = vec![Vec::new()];
    for _ in 0..20 {
        act_all(&mut ctls, &mut env, &mut acts).unwrap();
        env.step(&[acts[0].as_slice()]).unwrap();
    }
    env.reset(8).unwrap();
    act_all(&mut ctls, &mut env, &mut acts).unwrap();
    let (_, _, fresh) = run(&world, 8, 1);
    assert_eq!(acts[0], fresh[0]);
}

#[test]
fn capt_goals_searched_for_area_cover_more_area_than_goals_searched_for_cells() {
    let world = star(false);
    let env = Env::new(&world, 1000).unwrap();
    let task = assembly(&env);
    let start: Vec<[f64; 2]> = env.sim().positions().to_vec();
    let cfg = BaselineConfig::from_toml("[capt]\nobjective = \"area\"\n", common::p("area.toml"))
        .unwrap();
    let goals = |params: CaptParams| -> (Vec<[f64; 2]>, f64) {
        let plan = Capt::new(params).make_plan(task, &start, 0.5, 0);
        let g = plan.goal.iter().map(|g| g.expect("a goal each")).collect();
        (g, plan.goal_coverage)
    };
    let (cells, cells_cov) = goals(CaptParams::default());
    let (area, area_cov) = goals(cfg.capt);
    // each plan reports its own objective, and each wins on it
    assert_eq!(area_cov, task.area_coverage(&area));
    assert!(area_cov > task.area_coverage(&cells), "{area_cov}");
    let mut t = task.clone();
    t.update_occupancy(&area);
    let area_cells = t.occupied().iter().filter(|&&o| o).count() as f64 / t.occupied().len() as f64;
    assert!(area_cells < cells_cov, "{area_cells} vs {cells_cov}");
    // the goals keep their spacing
    let r = 1.02 * task.r_avoid();
    for i in 0..area.len() {
        for j in 0..i {
            let d = (area[i][0] - area[j][0]).hypot(area[i][1] - area[j][1]);
            assert!(d >= r * (1.0 - 1e-9), "goals {i} and {j} are {d} m apart");
        }
    }
    // an unknown objective is refused, naming it
    let e = BaselineConfig::from_toml("[capt]\nobjective = \"volume\"\n", common::p("bad.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.toml") && e.contains("volume"), "{e}");
}

fn d_capt(range: f64) -> CaptParams {
    CaptParams {
        swap_range: range,
        ..CaptParams::default()
    }
}

#[test]
fn d_capt_pairs_in_range_exchange_goals_when_that_shortens_their_paths() {
    let world = star(false);
    let env = Env::new(&world, 1).unwrap();
    let task = assembly(&env);
    let plan = |goal: Vec<Option<[f64; 2]>>| {
        let mut p: Plan = Capt::new(d_capt(0.4)).make_plan(task, &[[0.0; 2]; 3], 0.5, 0);
        assert_eq!(p.t_f, 0.0, "the decentralised planner keeps no common time");
        p.goal = goal;
        p
    };
    // two robots 0.2 m apart with crossed goals swap them; a third, 1 m away, keeps its own
    let pos = [[0.0, 0.0], [0.2, 0.0], [1.0, 1.0]];
    let mut p = plan(vec![Some([0.3, 0.0]), Some([-0.1, 0.0]), Some([1.0, 1.2])]);
    assert_eq!(p.swap_within(&pos, 0.4), 1);
    assert_eq!(
        p.goal,
        vec![Some([-0.1, 0.0]), Some([0.3, 0.0]), Some([1.0, 1.2])]
    );
    // out of range, nothing changes, however much a swap would gain
    let mut far = plan(vec![Some([0.3, 0.0]), Some([-0.1, 0.0]), Some([1.0, 1.2])]);
    assert_eq!(far.swap_within(&pos, 0.1), 0);
    assert_eq!(far.goal[0], Some([0.3, 0.0]));
    // a goal passes to a closer robot without one
    let mut spare = plan(vec![Some([0.3, 0.0]), None, Some([1.0, 1.2])]);
    assert_eq!(spare.swap_within(&pos, 0.4), 1);
    assert_eq!(spare.goal[..2], [None, Some([0.3, 0.0])]);
}

#[test]
fn d_capt_leaves_no_neighbouring_pair_to_improve_and_fills_the_star_as_capt_does() {
    let world = star(true);
    let run_d = |range: f64| {
        let mut env = Env::new(&world, 1000).unwrap();
        let mut capt = Capt::new(d_capt(range));
        let mut out = vec![0.0f32; 2 * env.members(0).len()];
        let mut log = Vec::new();
        for _ in 0..300 {
            capt.act(&mut env, 0, &mut out).unwrap();
            log.push(out.clone());
            env.step(&[out.as_slice()]).unwrap();
        }
        // one more decision at the final positions, then the check of its assignment
        capt.act(&mut env, 0, &mut out).unwrap();
        let plan = capt.plan().unwrap().clone();
        let pos: Vec<[f64; 2]> = env.sim().positions().to_vec();
        let names = env.task().metric_names();
        let cov = env.metrics()[names.iter().position(|x| *x == "coverage").unwrap()];
        (cov, plan, pos, log)
    };
    let (cov, plan, pos, log) = run_d(0.4);
    // the swaps only permute the packing's goals: each is held by exactly one robot
    let env = Env::new(&world, 1000).unwrap();
    let task = assembly(&env);
    let fresh = Capt::new(d_capt(0.4)).make_plan(task, &plan.start, 0.5, 0);
    let key = |g: &[f64; 2]| ((g[0] * 1e9).round() as i64, (g[1] * 1e9).round() as i64);
    let mut held: Vec<_> = plan
        .goal
        .iter()
        .map(|g| key(&g.expect("a goal each")))
        .collect();
    let mut packed: Vec<_> = fresh.goal.iter().map(|g| key(&g.unwrap())).collect();
    held.sort();
    packed.sort();
    assert_eq!(held, packed);
    // no pair within range can lower its summed squared distance by a swap
    let sq = |p: [f64; 2], g: [f64; 2]| (p[0] - g[0]).powi(2) + (p[1] - g[1]).powi(2);
    for i in 0..pos.len() {
        for j in 0..i {
            if sq(pos[i], pos[j]) >= 0.4 * 0.4 {
                continue;
            }
            let (gi, gj) = (plan.goal[i].unwrap(), plan.goal[j].unwrap());
            let now = sq(pos[i], gi) + sq(pos[j], gj);
            assert!(
                sq(pos[i], gj) + sq(pos[j], gi) >= now - 1e-12,
                "{i} and {j}"
            );
        }
    }
    // it fills the star as the centralised planner does (0.86 in its own test), and exchanging goals is
    // what makes it work: with a 1 mm range, far below r_avoid, the robots keep their arbitrary first goals
    let (centralised, _, _) = run(&world, 1000, 300);
    assert!(
        cov > 0.86 && cov > centralised - 0.02,
        "{cov} against CAPT's {centralised}"
    );
    let (blind, _, _, _) = run_d(1e-3);
    assert!(cov > blind + 0.1, "{cov} against {blind} with a 1 mm range");
    // deterministic, and its actions stay in the force box
    let (_, _, _, again) = run_d(0.4);
    assert_eq!(log, again);
    assert!(log
        .iter()
        .flatten()
        .all(|x| x.is_finite() && x.abs() <= 1.0));
}

#[test]
fn capt_errors_are_clear() {
    // a pursuit world has no shape to assemble
    let world = common::shipped("pursuit_open.toml");
    let mut env = Env::new(&world, 1).unwrap();
    let mut c = Capt::new(CaptParams::default());
    let mut out = vec![0.0f32; 2 * env.members(0).len()];
    let e = c.act(&mut env, 0, &mut out).unwrap_err().to_string();
    assert!(e.contains("assembly"), "{e}");
    // a spacing below r_avoid is refused, naming the file, the table and the key
    let e = BaselineConfig::from_toml("[capt]\nspacing = 0.5\n", common::p("bad.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.toml") && e.contains("[capt]") && e.contains("spacing"),
        "{e}"
    );
    // so is a negative exchange range
    let e = BaselineConfig::from_toml("[capt]\nswap_range = -1\n", common::p("bad.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.toml") && e.contains("swap_range"), "{e}");
    // and a decentralised planner without a gain, whose robots would never move
    let e = BaselineConfig::from_toml(
        "[capt]\nswap_range = 0.4\ngain = 0\n",
        common::p("bad.toml"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("bad.toml") && e.contains("gain"), "{e}");
    assert!(BaselineConfig::from_toml("[capt]\ngain = 0\n", common::p("ok.toml")).is_ok());
    // unknown keys too
    let e = BaselineConfig::from_toml("[capt]\nspeeed = 0.5\n", common::p("bad.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("speeed"), "{e}");
    // and it is reachable by name
    assert!(registry::builtin("capt", 0, 1, None).is_ok());
}
