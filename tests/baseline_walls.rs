//! The baselines' wall-avoidance term: few wall contacts in the walled arena, none of its effect on the torus.

mod common;

use swarmlens::baseline::{Baseline, BaselineConfig, Flee, Walls};
use swarmlens::control::{act_all, Controller};
use swarmlens::task::Env;
use swarmlens::world::{Arena, World};

/// The default parameters with strong fleeing (flee gain 8, radius 1 m: the first tuning's values, which
/// drive the prey hardest into the walls) and the wall term `walls`, for every baseline.
fn config(walls: Walls) -> BaselineConfig {
    let mut cfg = BaselineConfig::default();
    for b in Baseline::ALL {
        cfg.set_flee(
            b,
            Flee {
                gain: 8.0,
                radius: 1.0,
            },
        );
        cfg.set_walls(b, walls);
    }
    cfg
}

/// Wall contacts per prey-step and catches per prey-step over `steps` from each seed: the prey driven by
/// baseline `b`, the predators by [`common::Chaser`] when `chase`, else by the same baseline.
fn run(
    world: &World,
    cfg: &BaselineConfig,
    b: Baseline,
    chase: bool,
    seeds: &[u64],
    steps: u64,
) -> (f64, f64) {
    let (mut walls, mut catches, mut prey_steps) = (0u64, 0u64, 0u64);
    for &seed in seeds {
        let mut env = Env::new(world, seed).unwrap();
        let prey = world.team_index("prey").unwrap();
        let mut ctls: Vec<Box<dyn Controller>> = (0..env.team_names().len())
            .map(|t| -> Box<dyn Controller> {
                if t == prey || !chase {
                    Box::new(cfg.controller(b, t, seed))
                } else {
                    Box::new(common::Chaser)
                }
            })
            .collect();
        let mut actions = vec![Vec::new(); ctls.len()];
        for _ in 0..steps {
            act_all(&mut ctls, &mut env, &mut actions).unwrap();
            let refs: Vec<&[f32]> = actions.iter().map(|v| v.as_slice()).collect();
            let info = env.step(&refs).unwrap();
            let at = env.agent_teams();
            walls += info
                .contacts
                .walls
                .iter()
                .filter(|&&i| at[i as usize] == prey)
                .count() as u64;
            catches += info
                .contacts
                .pairs
                .iter()
                .filter(|&&(i, j)| (at[i as usize] == prey) != (at[j as usize] == prey))
                .count() as u64;
            prey_steps += env.members(prey).len() as u64;
        }
    }
    (
        walls as f64 / prey_steps as f64,
        catches as f64 / prey_steps as f64,
    )
}

#[test]
fn wall_term_keeps_baseline_swarms_off_the_walls() {
    let world = common::shipped("pursuit_walled.toml");
    let (on, off) = (config(Walls::default()), config(Walls::OFF));
    for b in Baseline::ALL {
        for chase in [false, true] {
            let (w_on, c_on) = run(&world, &on, b, chase, &[301, 302], 300);
            let (w_off, c_off) = run(&world, &off, b, chase, &[301, 302], 300);
            let who = if chase { "chasers" } else { "baseline" };
            println!(
                "{} vs {who} predators: wall contacts per prey-step {w_on:.4} with the wall term, \
                 {w_off:.4} without; catches per prey-step {c_on:.4} / {c_off:.4}",
                b.name()
            );
            assert!(
                w_off > 0.05,
                "{}: without the wall term the swarm should press into the walls: {w_off}",
                b.name()
            );
            assert!(
                w_on < 0.01 && w_on < 0.2 * w_off,
                "{} vs {who}: with the wall term few wall contacts: {w_on} (without: {w_off})",
                b.name()
            );
        }
    }
}

#[test]
fn wall_vector_points_inward_near_walls_and_is_zero_on_the_torus() {
    let w = Walls {
        gain: 3.0,
        distance: 0.3,
    };
    let walled = Arena::Walled { half_width: 1.0 };
    // centre: nothing
    assert_eq!(w.vector(walled, [0.0, 0.0], 0.035), [0.0, 0.0]);
    // 0.1 m from the right wall's surface: pushed left with weight 1 - 0.1 / 0.3
    let v = w.vector(walled, [1.0 - 0.035 - 0.1, 0.2], 0.035);
    assert!((v[0] + 2.0 / 3.0).abs() < 1e-12 && v[1] == 0.0, "{v:?}");
    // in the bottom-left corner: pushed up and right, full weight when touching
    let v = w.vector(walled, [-1.0 + 0.035, -1.0 + 0.035], 0.035);
    assert!(
        (v[0] - 1.0).abs() < 1e-12 && (v[1] - 1.0).abs() < 1e-12,
        "{v:?}"
    );
    // the same place on the torus, or with the term off: nothing
    let torus = Arena::Torus { size: 2.0 };
    assert_eq!(w.vector(torus, [0.96, 0.96], 0.035), [0.0, 0.0]);
    assert_eq!(Walls::OFF.vector(walled, [0.96, 0.96], 0.035), [0.0, 0.0]);
}

#[test]
fn wall_term_does_not_change_the_torus() {
    // on the torus the controllers with and without the wall term act identically
    let world = common::shipped("pursuit_open.toml");
    let (on, off) = (config(Walls::default()), config(Walls::OFF));
    for b in Baseline::ALL {
        let mut env = Env::new(&world, 7).unwrap();
        let prey = world.team_index("prey").unwrap();
        let mut a = on.controller(b, prey, 7);
        let mut c = off.controller(b, prey, 7);
        let n = 2 * env.members(prey).len();
        let (mut x, mut y) = (vec![0.0f32; n], vec![0.0f32; n]);
        a.act(&mut env, prey, &mut x).unwrap();
        c.act(&mut env, prey, &mut y).unwrap();
        assert_eq!(x, y, "{}", b.name());
    }
}

#[test]
fn wall_settings_are_read_and_checked() {
    let dir = common::tempdir();
    let path = dir.path().join("walls.toml");
    std::fs::write(
        &path,
        "[reynolds]\nwalls = { gain = 5.0, distance = 0.2 }\n",
    )
    .unwrap();
    let cfg = BaselineConfig::load(&path).unwrap();
    assert_eq!(
        cfg.walls(Baseline::Reynolds),
        Walls {
            gain: 5.0,
            distance: 0.2
        }
    );
    assert_eq!(cfg.walls(Baseline::Vicsek), Walls::default());
    assert_eq!(cfg.walls(Baseline::Couzin), Walls::default());
    std::fs::write(&path, "[couzin]\nwalls = { gain = -1.0 }\n").unwrap();
    let e = BaselineConfig::load(&path).unwrap_err().to_string();
    assert!(
        e.contains("walls.toml") && e.contains("[couzin]") && e.contains("walls.gain"),
        "{e}"
    );
    std::fs::write(&path, "[vicsek]\nwalls = { distnce = 0.2 }\n").unwrap();
    let e = BaselineConfig::load(&path).unwrap_err().to_string();
    assert!(e.contains("distnce"), "{e}");
}
