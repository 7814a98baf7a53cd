//! `swarmlens sim`: run a world with a controller, write `trajectory.csv` and `summary.json`.

use crate::control;
use crate::error::Result;
use crate::io::{create_dir, write_atomic, write_atomic_with};
use crate::sim::Sim;
use crate::world::World;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `swarmlens sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// The world file.
    #[arg(long)]
    pub world: PathBuf,
    /// Number of steps.
    #[arg(long, default_value_t = 300)]
    pub steps: u64,
    /// Seed (default: the world file's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Controller for every team: zero or random.
    #[arg(long, default_value = "random")]
    pub controller: String,
    /// Output directory (created if needed).
    #[arg(long)]
    pub out: PathBuf,
}

/// Run `swarmlens sim`.
pub fn run(a: &SimArgs) -> Result<()> {
    let world = World::load(&a.world)?;
    let seed = a.seed.unwrap_or(world.spec.seed);
    let mut controller = control::by_name(&a.controller, seed)?;
    let mut sim = Sim::new(&world, seed)?;
    let n = sim.len();
    let dt = sim.physics().dt;
    let mask = vec![true; n];
    let mut actions = vec![[0.0; 2]; n];
    let mut csv = String::with_capacity((a.steps as usize + 1) * n * 64);
    csv.push_str("step,t,agent,team,x,y,theta,vx,vy\n");
    let mut contact_steps = 0u64;
    let mut wall_steps = 0u64;
    let mut worst = sim.contacts().worst_overlap;
    let start = std::time::Instant::now();
    write_rows(&mut csv, &sim, &world, dt);
    for _ in 0..a.steps {
        controller.act(&sim, &mask, &mut actions)?;
        let c = sim.step(&actions)?;
        contact_steps += c.pairs.len() as u64;
        wall_steps += c.walls.len() as u64;
        worst = worst.max(c.worst_overlap);
        write_rows(&mut csv, &sim, &world, dt);
    }
    let secs = start.elapsed().as_secs_f64();
    let summary = serde_json::json!({
        "world": world.file.display().to_string(),
        "world_hash": world.hash,
        "seed": seed,
        "steps": a.steps,
        "dt": dt,
        "agents": n,
        "teams": world.teams,
        "controller": a.controller,
        "contact_pair_steps": contact_steps,
        "wall_contact_steps": wall_steps,
        "seam_crossings": sim.seam_crossings(),
        "worst_overlap": worst,
        "wall_seconds": secs,
    });
    create_dir(&a.out)?;
    write_atomic(a.out.join("trajectory.csv"), csv.as_bytes())?;
    write_atomic_with(a.out.join("summary.json"), |w| {
        serde_json::to_writer_pretty(&mut *w, &summary)?;
        writeln!(w)
    })?;
    println!("{summary}");
    Ok(())
}

fn write_rows(csv: &mut String, sim: &Sim, world: &World, dt: f64) {
    use std::fmt::Write;
    let step = sim.step_count();
    let t = step as f64 * dt;
    for (i, ((p, v), th)) in sim
        .positions()
        .iter()
        .zip(sim.velocities())
        .zip(sim.headings())
        .enumerate()
    {
        let team = &world.teams[sim.agents()[i].team];
        let _ = writeln!(
            csv,
            "{step},{t:.3},{i},{team},{:.6},{:.6},{:.6},{:.6},{:.6}",
            p[0], p[1], th, v[0], v[1]
        );
    }
}
