//! `swarmlens sim`: run a world with controllers, write `trajectory.csv`, `metrics.csv`, `summary.json` and
//! `log.csv` (the canonical trajectory log: poses and, for velocity robots, the commands in force).

use crate::control;
use crate::error::Result;
use crate::io::{create_dir, write_atomic, write_atomic_with};
use crate::registry::{self, ControllerSpec};
use crate::task::Env;
use clap::Args;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `swarmlens sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// The world file (default: the --model's default world).
    #[arg(long)]
    pub world: Option<PathBuf>,
    /// Run without the action filters the --model's card deploys it under.
    #[arg(long)]
    pub no_deploy: bool,
    /// Where the robots are larger (or smaller) than the --model's: run in a world scaled by their
    /// radius ratio (the arena, the spawn regions and the shape; the policy sees it in its own units).
    #[arg(long)]
    pub scale_world: bool,
    /// Override a world setting, `KEY=VALUE` (repeatable): `dynamics.filter.shield.range=1.01`,
    /// `population.0.count=20`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Number of steps.
    #[arg(long, default_value_t = 300)]
    pub steps: u64,
    /// Seed (default: the world file's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Controller for every team or per team.
    #[arg(long, default_value = "random", help = controller_short_help(), long_help = controller_help())]
    pub controller: String,
    /// Parameters of the rule-based controllers (vicsek, reynolds, couzin) as TOML.
    #[arg(long)]
    pub controller_config: Option<PathBuf>,
    /// Model directory for the `policy` controller.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Output directory (created if needed).
    #[arg(long)]
    pub out: PathBuf,
}

/// The short help of `--controller` (`-h`): the two forms and every controller's name.
fn controller_short_help() -> String {
    format!(
        "Controller for every team or per team (`prey=random,predator=zero`): {} (--help describes each)",
        registry::known_names()
    )
}

/// The long help of `--controller`: the two forms and every controller name.
fn controller_help() -> String {
    format!(
        "Controller for every team (`random`) or per team (`prey=random,predator=zero`), by name:\n{}",
        registry::help()
    )
}

/// Run `swarmlens sim`.
pub fn run(a: &SimArgs) -> Result<()> {
    crate::io::probe_dir("--out", &a.out)?;
    let model = a
        .model
        .as_ref()
        .map(crate::policy::model::Model::load)
        .transpose()?;
    let card = model
        .as_ref()
        .map(crate::policy::deploy::DeployCard::of)
        .transpose()?;
    let deployed = crate::policy::deploy::load_world_scaled(
        card.as_ref(),
        a.world.as_deref(),
        &a.set,
        a.no_deploy,
        a.scale_world,
    )?;
    deployed.report_robot_changes();
    let world = &deployed.world;
    let seed = a.seed.unwrap_or(world.spec.seed);
    let spec = ControllerSpec::parse(&a.controller)?;
    let mut env = Env::new(world, seed)?;
    let baselines = a
        .controller_config
        .as_deref()
        .map(crate::baseline::BaselineConfig::load)
        .transpose()?;
    let mut ctls = registry::build(&spec, &env, seed, model.as_ref(), baselines.as_ref())?;
    let n = env.sim().len();
    let dt = env.sim().physics().dt;
    let names = env.task().metric_names();
    let teams = env.team_names().to_vec();
    let mut traj = String::with_capacity((a.steps as usize + 1) * n * 64);
    traj.push_str("step,t,agent,team,x,y,theta,vx,vy\n");
    let mut metrics = String::from("step,t");
    for m in names {
        let _ = write!(metrics, ",{m}");
    }
    for t in &teams {
        let _ = write!(metrics, ",reward_{t}");
    }
    metrics.push('\n');
    let mut actions = vec![Vec::new(); teams.len()];
    let (mut contact_steps, mut wall_steps) = (0u64, 0u64);
    let mut worst = env.sim().contacts().worst_overlap;
    let mut returns = vec![0.0f64; teams.len()];
    let mut log =
        crate::log::Recorder::new((0..n).map(|i| i.to_string()).collect(), env.log_commands());
    let start = std::time::Instant::now();
    record_poses(&mut log, &env, dt);
    write_rows(&mut traj, &env, dt);
    write_metrics(&mut metrics, &mut env, dt, &vec![0.0; teams.len()]);
    for _ in 0..a.steps {
        control::act_all(&mut ctls, &mut env, &mut actions)?;
        let refs: Vec<&[f32]> = actions.iter().map(|v| v.as_slice()).collect();
        let info = env.step(&refs)?;
        for i in 0..n {
            log.command(i, env.requested_velocity(i));
        }
        record_poses(&mut log, &env, dt);
        contact_steps += info.contacts.pairs.len() as u64;
        wall_steps += info.contacts.walls.len() as u64;
        worst = worst.max(info.contacts.worst_overlap);
        let mean: Vec<f64> = info
            .rewards
            .iter()
            .map(|r| r.iter().map(|&x| x as f64).sum::<f64>() / r.len().max(1) as f64)
            .collect();
        for (ret, m) in returns.iter_mut().zip(&mean) {
            *ret += m;
        }
        write_rows(&mut traj, &env, dt);
        write_metrics(&mut metrics, &mut env, dt, &mean);
    }
    let secs = start.elapsed().as_secs_f64();
    let last = env.metrics();
    let final_metrics: serde_json::Map<String, serde_json::Value> = names
        .iter()
        .zip(&last)
        .map(|(k, v)| (k.to_string(), (*v).into()))
        .collect();
    let summary = serde_json::json!({
        "world": world.file.display().to_string(),
        "world_hash": world.hash,
        "set": a.set,
        "filters": deployed.filters_json(),
        "robot_changes": deployed.robot_changes_json(),
        "length_scale": world.length_scale(),
        "task": env.task().name(),
        "seed": seed,
        "steps": a.steps,
        "dt": dt,
        "agents": n,
        "teams": teams,
        "controller": a.controller,
        "mean_return_per_agent": teams.iter().cloned().zip(returns).collect::<std::collections::BTreeMap<_, _>>(),
        "final_metrics": final_metrics,
        "contact_pair_steps": contact_steps,
        "wall_contact_steps": wall_steps,
        "seam_crossings": env.sim().seam_crossings(),
        "worst_overlap": worst,
        "nonfinite_actions": env.nonfinite_actions(),
        "wall_seconds": secs,
    });
    create_dir(&a.out)?;
    write_atomic(a.out.join("trajectory.csv"), traj.as_bytes())?;
    write_atomic(a.out.join("metrics.csv"), metrics.as_bytes())?;
    let log = log.finish(&world.file);
    write_atomic(a.out.join("log.csv"), crate::log::to_csv(&log)?.as_bytes())?;
    write_atomic_with(a.out.join("summary.json"), |w| {
        serde_json::to_writer_pretty(&mut *w, &summary)?;
        writeln!(w)
    })?;
    println!("{summary}");
    Ok(())
}

/// Every robot's pose now into the log (its command follows from the next step).
fn record_poses(log: &mut crate::log::Recorder, env: &Env, dt: f64) {
    let sim = env.sim();
    let t = sim.step_count() as f64 * dt;
    log.poses(
        t,
        sim.positions()
            .iter()
            .zip(sim.headings())
            .map(|(p, th)| [p[0], p[1], *th]),
    );
}

fn write_rows(csv: &mut String, env: &Env, dt: f64) {
    let sim = env.sim();
    let step = sim.step_count();
    let t = step as f64 * dt;
    let teams = env.team_names();
    for (i, ((p, v), th)) in sim
        .positions()
        .iter()
        .zip(sim.velocities())
        .zip(sim.headings())
        .enumerate()
    {
        let team = &teams[sim.agents()[i].team];
        let _ = writeln!(
            csv,
            "{step},{t:.3},{i},{team},{:.6},{:.6},{:.6},{:.6},{:.6}",
            p[0], p[1], th, v[0], v[1]
        );
    }
}

fn write_metrics(csv: &mut String, env: &mut Env, dt: f64, rewards: &[f64]) {
    let step = env.sim().step_count();
    let _ = write!(csv, "{step},{:.3}", step as f64 * dt);
    for m in env.metrics() {
        let _ = write!(csv, ",{m:.6}");
    }
    for r in rewards {
        let _ = write!(csv, ",{r:.6}");
    }
    csv.push('\n');
}
