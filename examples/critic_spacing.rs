//! Does an assembly critic value keeping apart? For every robot closer than r_avoid to its nearest
//! neighbour, in rollouts of the mean-shift rule on the star (its default gains, validation seeds
//! 2000-2004, every 20th step of 200), compare the critic's `Q(o, a)` for a full push away from that
//! neighbour with a full push toward it.
//!
//! `cargo run --release --example critic_spacing -- MODEL_DIR [MODEL_DIR ...]`
use swarmlens::control::Controller;
use swarmlens::error::{Error, Result};
use swarmlens::policy::model::Model;
use swarmlens::task::{Env, Task};
use swarmlens::world::World;

fn check(world: &World, dir: &str) -> Result<String> {
    let model = Model::load(dir)?;
    let (mut n, mut away, mut q_away, mut q_toward) = (0usize, 0usize, 0.0, 0.0);
    for seed in 2000..2005u64 {
        let mut env = Env::new(world, seed)?;
        let policy = model.for_team(&env, 0)?;
        let Task::Assembly(task) = env.task() else {
            return Err(Error::Invalid("the star world is an assembly world".into()));
        };
        let r_avoid = task.r_avoid();
        let mut rule: Box<dyn Controller> =
            swarmlens::control::builtin("meanshift", 0, seed, None)?;
        let (mut obs, mut nb) = (Vec::new(), Vec::new());
        for step in 0..200 {
            let k = env.members(0).len();
            let mut a = vec![0.0f32; 2 * k];
            rule.act(&mut env, 0, &mut a)?;
            if step % 20 == 19 {
                env.observe(0, &mut obs);
                let d = env.obs_len();
                let snap = env.snapshot();
                let view = snap.view(env.sim().arena());
                for i in 0..k {
                    // the nearest neighbour by the task's own query
                    view.nearest(view.positions[i], Some(0), Some(i), 1, r_avoid, &mut nb);
                    let Some(j) = nb.first().filter(|n| n.dist > 0.0 && n.dist < r_avoid) else {
                        continue;
                    };
                    // away from the neighbour: against its relative position
                    let u = [(-j.delta[0] / j.dist) as f32, (-j.delta[1] / j.dist) as f32];
                    let o = &obs[i * d..(i + 1) * d];
                    let two: Vec<f32> = o.iter().chain(o).copied().collect();
                    let q = policy.q(&two, &[u[0], u[1], -u[0], -u[1]], 2)?;
                    n += 1;
                    away += usize::from(q[0] > q[1]);
                    q_away += q[0] as f64;
                    q_toward += q[1] as f64;
                }
            }
            env.step(&[&a])?;
        }
    }
    let m = n.max(1) as f64;
    Ok(format!(
        "{dir}: {n} robots within r_avoid of their nearest neighbour; Q(away) > Q(toward) in {:.1}%; mean Q away {:.3}, toward {:.3}",
        100.0 * away as f64 / m,
        q_away / m,
        q_toward / m
    ))
}

fn main() {
    let dirs: Vec<String> = std::env::args().skip(1).collect();
    if dirs.is_empty() {
        eprintln!(
            "usage: cargo run --release --example critic_spacing -- MODEL_DIR [MODEL_DIR ...]"
        );
        std::process::exit(2);
    }
    let world = World::load("worlds/star_assembly.toml").unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2)
    });
    for d in &dirs {
        match check(&world, d) {
            Ok(line) => println!("{line}"),
            Err(e) => {
                eprintln!("error: {e}");
                std::process::exit(2);
            }
        }
    }
}
