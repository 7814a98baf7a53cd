//! How much of a target shape the robots can cover while no two of them are closer than r_avoid: a
//! placement found by search, so a lower bound on the ceiling of the assembly coverage metric for a swarm
//! that never has a reward collision ([`swarmlens::task::packing`]).
//!
//! `cargo run --release --example packing_bound [-- WORLD.toml ...]` (default: the star, the letter B and
//! the hexagon worlds) prints, per world, the coverage of the best hexagonal lattice of spacing r_avoid and
//! of the placement improved by random moves, how many robots are inside and the placement's area coverage;
//! then the same search maximising the area coverage (the cell grid taken out); then the coverage of random
//! sequential drops at the same spacing (no order), the mean over 20 seeds with its 95% interval.
use swarmlens::task::{packing, Env, Task};

fn main() -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let worlds = if args.is_empty() {
        vec![
            "worlds/star_assembly.toml".to_string(),
            "worlds/letter_b_assembly.toml".into(),
            "worlds/hexagon_assembly.toml".into(),
        ]
    } else {
        args
    };
    for w in worlds {
        let run = || -> swarmlens::error::Result<()> {
            let world = swarmlens::world::World::load(&w)?;
            let env = Env::new(&world, world.spec.seed)?;
            let Task::Assembly(a) = env.task() else {
                return Err(swarmlens::error::Error::input(
                    &w,
                    "task",
                    "kind",
                    "not an assembly world",
                ));
            };
            let n = env.sim().len();
            let r = a.r_avoid();
            let p = packing::spaced_cover(a, n, 200_000, 1);
            let (lattice, improved) = (p.lattice_coverage, p.coverage);
            let inside = p
                .positions
                .iter()
                .filter(|q| a.shape().is_inside(**q))
                .count();
            println!(
                "{w}: {n} robots, {} cells, r_avoid {r} m, occupancy radius {} m: best hexagonal lattice covers {lattice:.3}, improved placement {improved:.3} ({inside} robots inside; area coverage {:.3}), no pair closer than r_avoid",
                a.shape().len(),
                a.occupancy_radius(),
                p.area_coverage
            );
            // the same search for the covered area: the ceiling with the cell grid taken out
            let q = packing::spaced_cover_for(a, n, r, 200_000, 1, packing::Objective::Area);
            println!(
                "{w}: searched for area instead: best hexagonal lattice covers {:.3} of the area, improved placement {:.3}",
                q.lattice_coverage, q.coverage
            );
            // the disordered counterpart: random sequential drops at r_avoid, 20 seeds
            let drops: Vec<_> = (1..=20)
                .map(|s| packing::random_sequential(a, n, 10_000, s))
                .collect();
            let cov: Vec<f64> = drops.iter().map(|d| d.coverage).collect();
            let placed: Vec<f64> = drops.iter().map(|d| d.positions.len() as f64).collect();
            let (c, cl, ch) = swarmlens::stats::mean_ci(&cov);
            let (k, kl, kh) = swarmlens::stats::mean_ci(&placed);
            println!(
                "{w}: random sequential drops at r_avoid (up to {n} robots, 20 seeds): coverage {c:.3} [{cl:.3}, {ch:.3}], {k:.1} [{kl:.1}, {kh:.1}] robots placed before the shape jams"
            );
            Ok(())
        };
        if let Err(e) = run() {
            eprintln!("error: {e}");
            return std::process::ExitCode::from(2);
        }
    }
    std::process::ExitCode::SUCCESS
}
