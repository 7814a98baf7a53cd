//! The same world file and seed give bit-identical trajectories, on one thread or two.
mod common;

use swarmlens::sim::{Sim, SimState};

fn run(world: &swarmlens::world::World, seed: u64, steps: usize) -> (Vec<SimState>, usize, u64) {
    let mut sim = Sim::new(world, seed).unwrap();
    let mut states = Vec::with_capacity(steps);
    let mut contacts = 0;
    common::random_steps(&mut sim, seed, steps, |sim, c| {
        contacts += c.pairs.len();
        states.push(sim.state().clone());
    });
    (states, contacts, sim.seam_crossings())
}

fn bits(s: &[SimState]) -> Vec<u64> {
    s.iter()
        .flat_map(|s| {
            s.positions
                .iter()
                .chain(&s.velocities)
                .flat_map(|p| [p[0].to_bits(), p[1].to_bits()])
                .chain(s.headings.iter().map(|h| h.to_bits()))
        })
        .collect()
}

#[test]
fn a_1000_step_random_run_is_bit_identical_on_one_and_two_threads() {
    for name in ["pursuit_open.toml", "pursuit_walled.toml"] {
        let w = common::shipped(name);
        let (a, contacts, crossings) = run(&w, 5, 1000);
        assert!(
            contacts > 0,
            "{name}: no contacts happened, the comparison would prove little"
        );
        if w.arena().is_torus() {
            assert!(crossings > 0, "{name}: no seam crossings happened");
        }
        // two more runs at once on two threads, and one more on this thread
        let (b, c) = std::thread::scope(|s| {
            let h1 = s.spawn(|| run(&w, 5, 1000));
            let h2 = s.spawn(|| run(&w, 5, 1000));
            (h1.join().unwrap(), h2.join().unwrap())
        });
        let d = run(&w, 5, 1000);
        let reference = bits(&a);
        assert_eq!(reference, bits(&b.0), "{name}: thread 1 differs");
        assert_eq!(reference, bits(&c.0), "{name}: thread 2 differs");
        assert_eq!(
            reference,
            bits(&d.0),
            "{name}: a second sequential run differs"
        );
        // a different seed gives a different run
        let e = run(&w, 6, 50);
        assert_ne!(bits(&a[..50]), bits(&e.0));
    }
}
