//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use swarmlens::world::World;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A world from TOML text whose relative robot paths resolve from the repository's `tests/` folder
/// (so `../robots/prey.urdf` is a shipped robot).
pub fn world(text: &str) -> World {
    World::from_str(text, &root().join("tests").join("inline.toml")).expect("test world must load")
}

/// A shipped world file.
pub fn shipped(name: &str) -> World {
    World::load(root().join("worlds").join(name)).expect("shipped world must load")
}

/// A fresh temporary directory.
pub fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("tempdir")
}

/// Path helper.
pub fn p(s: &str) -> &Path {
    Path::new(s)
}

/// Step `sim` `steps` times with uniform random actions from `seed`, calling `f` after each step.
pub fn random_steps(
    sim: &mut swarmlens::sim::Sim,
    seed: u64,
    steps: usize,
    mut f: impl FnMut(&swarmlens::sim::Sim, &swarmlens::sim::Contacts),
) {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut act = vec![[0.0; 2]; sim.len()];
    for _ in 0..steps {
        swarmlens::sim::random_actions(&mut rng, &mut act);
        let c = sim.step(&act).unwrap().clone();
        f(sim, &c);
    }
}

/// A predator that turns toward its nearest prey at full speed (a stand-in for trained predators; in the
/// walled arena it drives fleeing prey toward the walls).
pub struct Chaser;

impl swarmlens::control::Controller for Chaser {
    fn act(
        &mut self,
        env: &mut swarmlens::task::Env,
        team: usize,
        out: &mut [f32],
    ) -> swarmlens::Result<()> {
        let sim = env.sim();
        let arena = sim.arena();
        let prey: Vec<usize> = (0..sim.len())
            .filter(|&j| sim.agents()[j].team != team)
            .collect();
        for (k, &i) in env.members(team).iter().enumerate() {
            let p = sim.positions()[i];
            let mut best = ([1.0, 0.0], f64::INFINITY);
            for &j in &prey {
                let d = arena.delta(p, sim.positions()[j]);
                let l = d[0].hypot(d[1]);
                if l < best.1 {
                    best = (d, l);
                }
            }
            let a = swarmlens::baseline::unicycle_action(
                &sim.agents()[i].robot,
                sim.headings()[i],
                sim.velocities()[i],
                best.0,
                1.0,
                None,
                sim.physics().dt,
            );
            out[2 * k] = a[0] as f32;
            out[2 * k + 1] = a[1] as f32;
        }
        Ok(())
    }
}

/// Run the `swarmlens` binary with `args` in the repository root.
pub fn swarmlens(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_swarmlens"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run swarmlens")
}

/// The standard output of a run of the binary that must succeed (else its output, in the failure).
pub fn ok(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).to_string()
}

/// Coverage and close pairs (the reward's collisions) at the end of `steps` steps of the one-team assembly
/// `world` with seed `seed`, its robots driven by `ctl`; and every step's actions.
pub fn run_assembly(
    world: &World,
    seed: u64,
    steps: usize,
    ctl: Box<dyn swarmlens::control::Controller>,
) -> (f64, f64, Vec<Vec<f32>>) {
    let mut env = swarmlens::task::Env::new(world, seed).unwrap();
    let mut ctls = vec![ctl];
    let mut acts = vec![Vec::new()];
    let mut log = Vec::new();
    for _ in 0..steps {
        swarmlens::control::act_all(&mut ctls, &mut env, &mut acts).unwrap();
        log.push(acts[0].clone());
        env.step(&[acts[0].as_slice()]).unwrap();
    }
    let names = env.task().metric_names();
    let m = env.metrics();
    let get = |n: &str| m[names.iter().position(|x| *x == n).unwrap()];
    (get("coverage"), get("reward_collisions"), log)
}
