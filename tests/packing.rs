//! The coverage ceiling without reward collisions (`swarmlens::task::packing`): the placement it finds keeps
//! every pair of robots at least r_avoid apart, its coverage is the task's own occupancy of those positions,
//! and on the star it clears the issue's 0.80 coverage target, so that target and "no pair closer than
//! r_avoid" can be met together.
use swarmlens::task::{packing, Env, Task};

/// The star world's assembly task.
fn star() -> Env {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let world = swarmlens::world::World::load(root.join("worlds/star_assembly.toml")).unwrap();
    Env::new(&world, world.spec.seed).unwrap()
}

fn task(env: &Env) -> &swarmlens::task::assembly::Assembly {
    let Task::Assembly(a) = env.task() else {
        panic!("an assembly world")
    };
    a
}

/// Every pair at least `r` apart.
fn assert_spaced(positions: &[[f64; 2]], r: f64) {
    for (i, x) in positions.iter().enumerate() {
        for y in &positions[i + 1..] {
            assert!((x[0] - y[0]).hypot(x[1] - y[1]) >= r);
        }
    }
}

/// The task's own occupancy of `positions`: the fraction of the shape's cells occupied.
fn occupancy(a: &swarmlens::task::assembly::Assembly, positions: &[[f64; 2]]) -> f64 {
    let mut b = a.clone();
    b.update_occupancy(positions);
    b.occupied().iter().filter(|&&o| o).count() as f64 / b.occupied().len() as f64
}

#[test]
fn a_spaced_placement_covers_the_star_beyond_the_coverage_target() {
    let env = star();
    let a = task(&env);
    let p = packing::spaced_cover(a, 30, 20_000, 3);
    assert_eq!(p.positions.len(), 30);
    assert_spaced(&p.positions, a.r_avoid());
    // the coverage is the task's occupancy of those positions
    assert_eq!(p.coverage, occupancy(a, &p.positions));
    assert!(p.coverage >= p.lattice_coverage);
    assert!(p.lattice_coverage > 0.8, "{p:?}");
    // the same seed gives the same placement
    assert_eq!(packing::spaced_cover(a, 30, 20_000, 3), p);
}

#[test]
fn random_sequential_drops_keep_r_avoid_and_cover_less_than_the_lattice() {
    let env = star();
    let a = task(&env);
    // as many robots as fit: the drops stop when the shape is jammed, well short of the lattice's 27
    let p = packing::random_sequential(a, 1000, 5000, 1);
    assert!(p.positions.len() < 27, "{} placed", p.positions.len());
    for x in &p.positions {
        assert!(a.shape().is_inside(*x) || a.shape().nearest_cell(*x).1 < a.shape().l_cell());
    }
    assert_spaced(&p.positions, a.r_avoid());
    assert_eq!(p.coverage, occupancy(a, &p.positions));
    assert!(p.coverage < packing::spaced_cover(a, 30, 20_000, 3).lattice_coverage);
    assert_eq!(packing::random_sequential(a, 1000, 5000, 1), p);
    // capped at n
    assert_eq!(packing::random_sequential(a, 5, 5000, 1).positions.len(), 5);
}
