//! `swarmlens robustness`: a model in its world and in perturbed ones (pseudo-realities), every metric's
//! drop with a 95% interval over the samples, and single-axis sweeps ([`crate::eval::robustness`]).

use crate::dynamics::perturb::PerturbRange;
use crate::error::{Error, Result};
use crate::eval::robustness::{self, Robustness, RobustnessOptions};
use crate::eval::EvalOptions;
use crate::io::{create_dir, write_atomic};
use crate::policy::deploy::{self, DeployCard};
use crate::policy::model::Model;
use crate::stats::sig;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `swarmlens robustness`.
#[derive(Debug, Args)]
pub struct RobustnessArgs {
    /// The model directory.
    #[arg(long)]
    pub model: PathBuf,
    /// The world file (default: the model's default world).
    #[arg(long)]
    pub world: Option<PathBuf>,
    /// Override a world setting of the nominal world, `KEY=VALUE` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// A perturbation, `KEY=LO:HI` (repeatable): obs_noise, obs_bias, neighbour_dropout, mass, drag,
    /// dt, action_delay, actuator_gain, actuator_lag (docs/robustness.md).
    #[arg(long = "perturb", value_name = "KEY=LO:HI", required = true)]
    pub perturb: Vec<String>,
    /// Perturbed worlds drawn (each key uniform in its range).
    #[arg(long, default_value_t = 20)]
    pub samples: usize,
    /// Episodes per world (the same seeds in every world).
    #[arg(long, default_value_t = 10)]
    pub episodes: u64,
    /// Seed of the perturbations' generator and of the first episode (episode k uses seed + k).
    #[arg(long, default_value_t = 1000)]
    pub seed: u64,
    /// Steps per episode (default: the task's episode length).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Values per single-axis sweep, LO to HI (0: no sweeps).
    #[arg(long, default_value_t = 5)]
    pub sweep_points: usize,
    /// Output directory: robustness.json, samples.csv, sweep_KEY.csv and sweep_KEY.png.
    #[arg(long)]
    pub out: PathBuf,
}

/// Run `swarmlens robustness`.
pub fn run(a: &RobustnessArgs) -> Result<()> {
    if a.episodes < 2 {
        return Err(Error::flag(
            "--episodes",
            "needs at least 2 for an interval",
        ));
    }
    if a.steps == Some(0) {
        return Err(Error::flag("--steps", "must be > 0"));
    }
    if a.seed.checked_add(a.episodes - 1).is_none() {
        return Err(Error::flag(
            "--seed",
            format!(
                "{} + {} episodes runs past the largest seed",
                a.seed, a.episodes
            ),
        ));
    }
    let perturb = a
        .perturb
        .iter()
        .map(|s| PerturbRange::parse(s))
        .collect::<Result<Vec<_>>>()?;
    crate::io::probe_dir("--out", &a.out)?;
    let model = Model::load(&a.model)?;
    let card = DeployCard::of(&model)?;
    let d = deploy::load_world_for(Some(&card), a.world.as_deref(), &a.set, false)?;
    d.report_robot_changes();
    let mut eval = EvalOptions::new(&d.path);
    eval.set = d.sets.clone();
    eval.model = Some(a.model.clone());
    eval.episodes = a.episodes;
    eval.seed = a.seed;
    eval.steps = a.steps;
    let r = robustness::robustness(
        &d.world,
        &model,
        &RobustnessOptions {
            eval,
            perturb,
            samples: a.samples,
            sweep_points: a.sweep_points,
        },
    )?;
    create_dir(&a.out)?;
    let json = serde_json::to_value(&r).map_err(|e| Error::Invalid(e.to_string()))?;
    crate::io::write_json(a.out.join("robustness.json"), &json)?;
    write_atomic(a.out.join("samples.csv"), r.samples_csv().as_bytes())?;
    for s in &r.sweeps {
        write_atomic(
            a.out.join(format!("sweep_{}.csv", s.key)),
            Robustness::sweep_csv(s).as_bytes(),
        )?;
    }
    for (name, fig) in r.figures() {
        fig.render(a.out.join(name))?;
    }
    print_table(&a.model, &r);
    println!("wrote {}", a.out.join("robustness.json").display());
    Ok(())
}

/// The table: every metric's nominal value and mean drop over the samples with its interval.
fn print_table(model: &std::path::Path, r: &Robustness) {
    println!(
        "{} in {}: {} perturbed worlds ({}), {} episodes each from seed {}, {} steps",
        model.display(),
        r.world,
        r.samples.len(),
        r.perturb.join(" "),
        r.episodes,
        r.seed,
        r.steps
    );
    let width = r.metrics.iter().map(|m| m.metric.len()).max().unwrap_or(6);
    println!(
        "  {:<width$}  {:>7}  {:>10}  mean drop [95% interval]",
        "metric", "better", "nominal"
    );
    let s = |x: Option<f64>| x.map_or("-".to_string(), |v| sig(v, 3));
    for m in &r.metrics {
        println!(
            "  {:<width$}  {:>7}  {:>10}  {} [{}, {}]",
            m.metric,
            m.better.unwrap_or("-"),
            sig(m.nominal, 3),
            s(m.drop.mean),
            s(m.drop.lo),
            s(m.drop.hi)
        );
    }
}
