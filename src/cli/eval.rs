//! `swarmlens eval`: run K episodes of a world with a model (or any controllers) and summarise the task
//! metrics with 95% t-intervals over episodes.

use crate::error::{Error, Result};
use crate::io::{create_dir, write_atomic};
use crate::policy::model::Model;
use crate::registry::ControllerSpec;
use crate::stats::mean_ci;
use crate::task::Env;
use crate::world::World;
use clap::Args;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `swarmlens eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The model directory (needed by the `policy` controller).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// The world file.
    #[arg(long)]
    pub world: PathBuf,
    /// Override a world setting, `KEY=VALUE` (repeatable): `task.shield_range=1.01`,
    /// `population.0.count=20` ([`World::load_with`]).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Episodes (at least 10 for the intervals to mean much).
    #[arg(long, default_value_t = 10)]
    pub episodes: u64,
    /// Seed of the first episode (episode k uses seed + k).
    #[arg(long, default_value_t = 1000)]
    pub seed: u64,
    /// Steps per episode (default: the task's episode length).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Controllers: one for all teams or per team (`prey=policy,predator=zero`).
    #[arg(long, default_value = "policy")]
    pub controller: String,
    /// Parameters of the rule-based controllers (vicsek, reynolds, couzin) as TOML.
    #[arg(long)]
    pub controller_config: Option<PathBuf>,
    /// Remove a team from the world first (e.g. `predator`, for flocking without predators).
    #[arg(long)]
    pub without_team: Option<String>,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

/// Per-step metrics of every episode: `[episode][step][metric]`, step 0 being the start.
pub type Curves = Vec<Vec<Vec<f64>>>;

/// Run the episodes; returns the metric names and the curves.
pub fn run_episodes(a: &EvalArgs) -> Result<(Vec<String>, Curves, Env)> {
    run_episodes_with(a, |_, ctls| Ok(ctls))
}

/// [`run_episodes`] with every episode's controllers passed through `adjust` (e.g. to fix an action
/// channel of a team, [`crate::explain::ablation::FixedChannels`]).
pub fn run_episodes_with(
    a: &EvalArgs,
    adjust: impl Fn(
        &Env,
        Vec<Box<dyn crate::control::Controller>>,
    ) -> Result<Vec<Box<dyn crate::control::Controller>>>,
) -> Result<(Vec<String>, Curves, Env)> {
    if a.episodes == 0 {
        return Err(Error::input(
            "--episodes",
            "command line",
            "episodes",
            "must be > 0",
        ));
    }
    if a.steps == Some(0) {
        return Err(Error::input(
            "--steps",
            "command line",
            "steps",
            "must be > 0",
        ));
    }
    if a.seed.checked_add(a.episodes - 1).is_none() {
        return Err(Error::input(
            "--seed",
            "command line",
            "seed",
            format!(
                "{} + {} episodes runs past the largest seed",
                a.seed, a.episodes
            ),
        ));
    }
    let mut world = World::load_with(&a.world, &a.set)?;
    if let Some(t) = &a.without_team {
        if world.team_index(t).is_none() {
            return Err(Error::input(
                &a.world,
                "command line",
                "without_team",
                format!("unknown team {t:?}"),
            ));
        }
        world = world.without_team(t);
    }
    let model = a.model.as_ref().map(Model::load).transpose()?;
    let spec = ControllerSpec::parse(&a.controller)?;
    let baselines = a
        .controller_config
        .as_deref()
        .map(crate::baseline::BaselineConfig::load)
        .transpose()?;
    let mut env = Env::new(&world, a.seed)?;
    let names: Vec<String> = env
        .task()
        .metric_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let steps = a.steps.unwrap_or_else(|| env.task().episode_steps());
    let mut curves = Vec::new();
    for k in 0..a.episodes {
        env.reset(a.seed + k)?;
        let mut ctls = adjust(
            &env,
            crate::registry::build(&spec, &env, a.seed + k, model.as_ref(), baselines.as_ref())?,
        )?;
        let mut acts = vec![Vec::new(); env.team_names().len()];
        let mut ep = vec![env.metrics()];
        for _ in 0..steps {
            crate::control::act_all(&mut ctls, &mut env, &mut acts)?;
            let refs: Vec<&[f32]> = acts.iter().map(|v| v.as_slice()).collect();
            env.step(&refs)?;
            ep.push(env.metrics());
        }
        curves.push(ep);
    }
    Ok((names, curves, env))
}

/// Run `swarmlens eval`.
pub fn run(a: &EvalArgs) -> Result<()> {
    let (names, curves, env) = run_episodes(a)?;
    let steps = curves[0].len();
    let dt = env.sim().physics().dt;
    let mut raw = String::from("episode,step,t");
    let mut banded = String::from("step,t");
    for m in &names {
        let _ = write!(raw, ",{m}");
        let _ = write!(banded, ",{m}_mean,{m}_lo,{m}_hi");
    }
    raw.push('\n');
    banded.push('\n');
    for (k, ep) in curves.iter().enumerate() {
        for (s, row) in ep.iter().enumerate() {
            let _ = write!(raw, "{k},{s},{:.3}", s as f64 * dt);
            for v in row {
                let _ = write!(raw, ",{v:.6}");
            }
            raw.push('\n');
        }
    }
    for s in 0..steps {
        let _ = write!(banded, "{s},{:.3}", s as f64 * dt);
        for m in 0..names.len() {
            let (mu, lo, hi) = mean_ci(&curves.iter().map(|e| e[s][m]).collect::<Vec<_>>());
            let _ = write!(banded, ",{mu:.6},{lo:.6},{hi:.6}");
        }
        banded.push('\n');
    }
    let interval = |v: Vec<f64>| {
        let (m, lo, hi) = mean_ci(&v);
        serde_json::json!({"mean": m, "lo": lo, "hi": hi})
    };
    let mut fin = serde_json::Map::new();
    let mut over_time = serde_json::Map::new();
    for (m, name) in names.iter().enumerate() {
        fin.insert(
            name.clone(),
            interval(curves.iter().map(|e| e[steps - 1][m]).collect()),
        );
        over_time.insert(
            name.clone(),
            interval(
                curves
                    .iter()
                    .map(|e| e[1..].iter().map(|r| r[m]).sum::<f64>() / (steps - 1).max(1) as f64)
                    .collect(),
            ),
        );
    }
    let mut derived = serde_json::Map::new();
    let agents = env.sim().len() as f64;
    let col = |n: &str| names.iter().position(|x| x == n);
    if let Some(c) = col("reward_collisions") {
        derived.insert(
            "reward_collisions_per_robot_step".into(),
            interval(
                curves
                    .iter()
                    .map(|e| {
                        e[1..].iter().map(|r| r[c]).sum::<f64>()
                            / ((steps - 1).max(1) as f64 * agents)
                    })
                    .collect(),
            ),
        );
    }
    let prey = env
        .team_names()
        .iter()
        .position(|t| t == "prey")
        .map(|t| env.members(t).len() as f64);
    if let (Some(c), Some(np)) = (col("wall_contacts"), prey) {
        derived.insert(
            "wall_contacts_per_prey_step".into(),
            interval(
                curves
                    .iter()
                    .map(|e| {
                        e[1..].iter().map(|r| r[c]).sum::<f64>() / ((steps - 1).max(1) as f64 * np)
                    })
                    .collect(),
            ),
        );
    }
    if let Some(c) = col("nearest_prey_distance") {
        derived.insert(
            "nearest_prey_distance_start".into(),
            interval(curves.iter().map(|e| e[0][c]).collect()),
        );
        if steps > 50 {
            derived.insert(
                "nearest_prey_distance_step50".into(),
                interval(curves.iter().map(|e| e[50][c]).collect()),
            );
            derived.insert(
                "nearest_prey_distance_final_over_step50".into(),
                interval(curves.iter().map(|e| e[steps - 1][c] / e[50][c]).collect()),
            );
        }
        derived.insert(
            "nearest_prey_distance_final_over_start".into(),
            interval(curves.iter().map(|e| e[steps - 1][c] / e[0][c]).collect()),
        );
    }
    let summary = serde_json::json!({
        "world": a.world.display().to_string(),
        "world_hash": env.world().hash,
        "set": a.set,
        "model": a.model.as_ref().map(|m| m.display().to_string()),
        "controller": a.controller,
        "without_team": a.without_team,
        "episodes": a.episodes,
        "seed": a.seed,
        "steps": steps - 1,
        "final": fin,
        "mean_over_steps": over_time,
        "derived": derived,
    });
    create_dir(&a.out)?;
    // Fig. 2e-f: relative orientation and distance to the nearest prey over time, 95% bands over episodes
    for (metric, file, label) in [
        (
            "nearest_prey_angle",
            "fig2e_relative_orientation.png",
            "angle to the nearest prey's heading (rad)",
        ),
        (
            "nearest_prey_distance",
            "fig2f_relative_distance.png",
            "distance to the nearest prey (m)",
        ),
    ] {
        if let Some(m) = names.iter().position(|n| n == metric) {
            let (mut mu, mut lo, mut hi) = (Vec::new(), Vec::new(), Vec::new());
            for s in 0..steps {
                let (x, l, h) = mean_ci(&curves.iter().map(|e| e[s][m]).collect::<Vec<_>>());
                mu.push(x);
                lo.push(l);
                hi.push(h);
            }
            let mut plot = crate::plot::LinePlot::new(
                format!("{metric} ({} episodes, 95% band)", a.episodes),
                "step (t = 0.1 s per step)",
                label,
            );
            plot.series.push(
                crate::plot::Series::new(
                    a.controller.clone(),
                    (0..steps).map(|s| s as f64).collect(),
                    mu,
                )
                .with_band(lo, hi),
            );
            crate::plot::line_plot(a.out.join(file), &plot)?;
        }
    }
    write_atomic(a.out.join("metrics.csv"), raw.as_bytes())?;
    write_atomic(a.out.join("metrics_by_step.csv"), banded.as_bytes())?;
    crate::io::write_json(a.out.join("summary.json"), &summary)?;
    println!("{summary}");
    Ok(())
}
