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

#[test]
fn a_search_for_area_covers_more_area_and_fewer_cell_centres_than_the_search_for_cells() {
    let env = star();
    let a = task(&env);
    let cells = packing::spaced_cover(a, 30, 20_000, 3);
    let area = packing::spaced_cover_for(a, 30, a.r_avoid(), 20_000, 3, packing::Objective::Area);
    assert_eq!(area.positions.len(), 30);
    assert_spaced(&area.positions, a.r_avoid());
    // its coverage is the task's area coverage of those positions, and it keeps its lattice's
    assert_eq!(area.coverage, a.area_coverage(&area.positions));
    assert!(area.coverage >= area.lattice_coverage - 1e-12);
    assert_eq!(cells.area_coverage, a.area_coverage(&cells.positions));
    // each search wins on its own measure: part of the cell search's lead is where the discs sit on the grid
    assert!(
        area.coverage > cells.area_coverage,
        "{} vs {}",
        area.coverage,
        cells.area_coverage
    );
    assert!(occupancy(a, &area.positions) < cells.coverage);
    assert_eq!(
        packing::spaced_cover_for(a, 30, a.r_avoid(), 20_000, 3, packing::Objective::Area),
        area
    );
    // no robots: an empty placement covering nothing, for either objective
    for objective in [packing::Objective::Cells, packing::Objective::Area] {
        let p = packing::spaced_cover_for(a, 0, a.r_avoid(), 100, 3, objective);
        assert!(p.positions.is_empty() && p.coverage == 0.0 && p.area_coverage == 0.0);
    }
}

#[test]
fn a_search_for_area_with_overlapping_discs_keeps_its_spacing_and_never_loses_area() {
    // at 0.8 r_avoid the discs (radius r_avoid / 2) can overlap, so a move is scored on the whole coverage
    let env = star();
    let a = task(&env);
    let r = 0.8 * a.r_avoid();
    let p = packing::spaced_cover_for(a, 30, r, 500, 5, packing::Objective::Area);
    assert_eq!(p.positions.len(), 30);
    assert_spaced(&p.positions, r);
    assert_eq!(p.coverage, a.area_coverage(&p.positions));
    assert!(p.coverage >= p.lattice_coverage - 1e-12);
    assert!(p.coverage > 0.5, "{}", p.coverage);
    assert_eq!(
        packing::spaced_cover_for(a, 30, r, 500, 5, packing::Objective::Area),
        p
    );
}
