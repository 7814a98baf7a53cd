//! The coverage ceiling without reward collisions (`swarmlens::task::packing`): the placement it finds keeps
//! every pair of robots at least r_avoid apart, its coverage is the task's own occupancy of those positions,
//! and on the star it clears the issue's 0.80 coverage target, so that target and "no pair closer than
//! r_avoid" can be met together.
use swarmlens::task::{packing, Env, Task};

#[test]
fn a_spaced_placement_covers_the_star_beyond_the_coverage_target() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let world = swarmlens::world::World::load(root.join("worlds/star_assembly.toml")).unwrap();
    let env = Env::new(&world, world.spec.seed).unwrap();
    let Task::Assembly(a) = env.task() else {
        panic!("an assembly world")
    };
    let p = packing::spaced_cover(a, 30, 20_000, 3);
    assert_eq!(p.positions.len(), 30);
    let r = a.r_avoid();
    for (i, x) in p.positions.iter().enumerate() {
        for y in &p.positions[i + 1..] {
            assert!((x[0] - y[0]).hypot(x[1] - y[1]) >= r);
        }
    }
    // the coverage is the task's occupancy of those positions
    let mut b = (**a).clone();
    b.update_occupancy(&p.positions);
    let occupied = b.occupied().iter().filter(|&&o| o).count() as f64 / b.occupied().len() as f64;
    assert_eq!(p.coverage, occupied);
    assert!(p.coverage >= p.lattice_coverage);
    assert!(p.lattice_coverage > 0.8, "{p:?}");
    // the same seed gives the same placement
    assert_eq!(packing::spaced_cover(a, 30, 20_000, 3), p);
}

#[test]
fn random_sequential_drops_keep_r_avoid_and_cover_less_than_the_lattice() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let world = swarmlens::world::World::load(root.join("worlds/star_assembly.toml")).unwrap();
    let env = Env::new(&world, world.spec.seed).unwrap();
    let Task::Assembly(a) = env.task() else {
        panic!("an assembly world")
    };
    let r = a.r_avoid();
    // as many robots as fit: the drops stop when the shape is jammed, well short of the lattice's 27
    let p = packing::random_sequential(a, 1000, 5000, 1);
    assert!(p.positions.len() < 27, "{} placed", p.positions.len());
    for (i, x) in p.positions.iter().enumerate() {
        assert!(a.shape().is_inside(*x) || a.shape().nearest_cell(*x).1 < a.shape().l_cell());
        for y in &p.positions[i + 1..] {
            assert!((x[0] - y[0]).hypot(x[1] - y[1]) >= r);
        }
    }
    let mut b = (**a).clone();
    b.update_occupancy(&p.positions);
    let occupied = b.occupied().iter().filter(|&&o| o).count() as f64 / b.occupied().len() as f64;
    assert_eq!(p.coverage, occupied);
    assert!(p.coverage < packing::spaced_cover(a, 30, 20_000, 3).lattice_coverage);
    assert_eq!(packing::random_sequential(a, 1000, 5000, 1), p);
    // capped at n
    assert_eq!(packing::random_sequential(a, 5, 5000, 1).positions.len(), 5);
}
