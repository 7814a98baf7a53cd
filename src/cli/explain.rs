//! `swarmlens explain arm|sgm|voronoi|fig5f|critic|confined|shap`: the paper's explanation figures from a
//! trained model ([`crate::explain::figure`]). Here the flags are parsed into each figure's options and
//! checked (every error names its flag), the figure runs into `--out`, and its summary is written and
//! printed. `explain ablation` is `study ablation` ([`super::study`]).

use crate::error::{Error, Result};
use crate::explain::figure::arm::ArmOptions;
use crate::explain::figure::confined::ConfinedOptions;
use crate::explain::figure::critic::CriticOptions;
use crate::explain::figure::scene::{remove_team, team_index, Override, Scene};
use crate::explain::figure::sgm::SgmOptions;
use crate::explain::figure::shap::{Recording, ShapInput};
use crate::explain::figure::voronoi::{VoronoiOptions, STEADY_FROM};
use crate::explain::figure::{arm, confined, critic, fig5f, sgm, shap, voronoi};
use crate::explain::probe::ProbeState;
use crate::explain::shap::Method;
use crate::io::create_dir;
use crate::policy::Activation;
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};

/// Which figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum What {
    /// Agent Response Map of an action channel or the critic at one step (Fig. 5a-c, 6a-b).
    Arm,
    /// Spatial gradient magnitude of the ARM and its mean near the predators' Voronoi boundary (Fig. 5d).
    Sgm,
    /// Prey-to-Voronoi-boundary distance over time, mean and 95% band over seeds (Fig. 5e-f).
    Voronoi,
    /// Critic in-shape vs out-of-shape statistics over time and critic ARMs (Fig. 6).
    Critic,
    /// Fig. 5f: boundary distance in condition (f) for the learned prey and the Vicsek, Reynolds and Couzin
    /// baselines (their parameters from `--controller-config`), one plot.
    Fig5f,
    /// Fig. 7: predators removed, the prey's predator slots overridden to zero; the critic of every prey
    /// against the value of the same observation at the nearest wall point, and a critic ARM.
    Confined,
    /// SHAP attributions of a team's actor (Fig. 3a-b), or of any PyTorch MLP with `--mlp`.
    Shap,
    /// Causal ablations (Fig. 3c-d): the same as `swarmlens study ablation`.
    Ablation,
}

/// How `explain sgm` differentiates the map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Gradient {
    /// Central differences of the map as it is (the paper's SGM).
    Map,
    /// Differences only between cells whose probes carry the same state: with `--state nearest`, the seams
    /// where the copied robot changes are left out (the same as `map` for the other states).
    StateHeld,
}

/// Predator behaviour in the Voronoi analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Condition {
    /// (e): predators still for t < 100, acting 100 <= t < 150, still again from 150.
    Move,
    /// (f): predators still throughout, every prey kicked at t = 120.
    Impulse,
}

/// Arguments of `swarmlens explain`.
#[derive(Debug, Clone, Args)]
pub struct ExplainArgs {
    /// The figure.
    #[arg(value_enum)]
    pub what: What,
    /// The model directory.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// The world file.
    #[arg(long)]
    pub world: Option<PathBuf>,
    /// Override a world setting, `KEY=VALUE` (repeatable): `dynamics.filter.shield.range=1.01`,
    /// `population.0.count=20` ([`World::load_with`]).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Step of the snapshot (arm, sgm); comma-separated steps for critic maps.
    #[arg(long, default_value = "80")]
    pub step: String,
    /// Seed of the run (the first one where several are run).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Seeds (voronoi, critic; sgm: the statistics over seeds, the figure of the first).
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// Team whose policy is probed (default: prey, or the only team).
    #[arg(long)]
    pub team: Option<String>,
    /// Action channel (`a_R`, `a_F`, `f_x`, `f_y`) or `critic`.
    #[arg(long, default_value = "a_R")]
    pub channel: String,
    /// Grid cells per side.
    #[arg(long, default_value_t = 200)]
    pub grid: usize,
    /// The probe's own state: fixed (heading 0, at rest, in every cell: the map is the response to
    /// position alone), nearest (copied from the nearest robot of the team) or mean (the team's mean).
    #[arg(long, default_value = "fixed")]
    pub state: String,
    /// sgm: half-width in m of the band around the predators' Voronoi boundary whose mean SGM is compared
    /// with the mean elsewhere (0.03: the issue's).
    #[arg(long, default_value_t = 0.03)]
    pub band: f64,
    /// sgm: differentiate the map as it is, or with the probe's own state held.
    #[arg(long, value_enum, default_value = "map")]
    pub gradient: Gradient,
    /// Controllers of the run (as in `sim`).
    #[arg(long, default_value = "policy")]
    pub controller: String,
    /// Observation overrides `PATTERN=VALUE` (layout names, `*` wildcards), repeatable.
    #[arg(long = "override")]
    pub overrides: Vec<String>,
    /// Gaussian observation noise (standard deviation), in the run and in the probes.
    #[arg(long, default_value_t = 0.0)]
    pub noise: f64,
    /// Voronoi condition.
    #[arg(long, value_enum, default_value = "impulse")]
    pub condition: Condition,
    /// Predator:prey speed ratio (predators' thrust and speed cap scaled together).
    #[arg(long, default_value_t = 1.0)]
    pub ratio: f64,
    /// Size of the impulse in m/s (condition impulse).
    #[arg(long, default_value_t = 0.5)]
    pub impulse: f64,
    /// Steps of a voronoi or critic run.
    #[arg(long, default_value_t = 250)]
    pub steps: u64,
    /// Parameters of the rule-based controllers (vicsek, reynolds, couzin) as TOML.
    #[arg(long)]
    pub controller_config: Option<PathBuf>,
    /// Remove a team from the world first.
    #[arg(long)]
    pub without_team: Option<String>,
    /// Team sizes `TEAM=N` replacing the world's (e.g. `prey=100`), repeatable.
    #[arg(long = "count")]
    pub counts: Vec<String>,
    /// SHAP: explain this PyTorch `nn.Sequential` (safetensors) instead of a model's actor.
    #[arg(long)]
    pub mlp: Option<PathBuf>,
    /// SHAP with `--mlp`: hidden activation (relu, leaky_relu, tanh, none).
    #[arg(long, default_value = "relu")]
    pub hidden_activation: String,
    /// SHAP with `--mlp`: output activation (tanh, none).
    #[arg(long, default_value = "tanh")]
    pub output_activation: String,
    /// SHAP with `--mlp`: background rows, CSV without header.
    #[arg(long)]
    pub background: Option<PathBuf>,
    /// SHAP with `--mlp`: rows to explain, CSV without header.
    #[arg(long)]
    pub rows: Option<PathBuf>,
    /// SHAP estimator: exact, kernel or permutation.
    #[arg(long, default_value = "permutation")]
    pub method: String,
    /// SHAP with a model: recorded steps (the paper: 500 steps of 50 prey).
    #[arg(long, default_value_t = 500)]
    pub record_steps: u64,
    /// SHAP with a model: background rows sampled from the recording.
    #[arg(long, default_value_t = 100)]
    pub background_rows: usize,
    /// SHAP with a model: rows explained, sampled from the recording (0: all).
    #[arg(long, default_value_t = 1000)]
    pub explain_rows: usize,
    /// SHAP, permutation method: antithetic pairs per background row (default: the explainer's default;
    /// below 1: the sampled design, see `explain::shap::PermutationConfig`).
    #[arg(long)]
    pub pairs: Option<f64>,
    /// Ablation: the study's config (TOML).
    #[arg(long)]
    pub config: Option<PathBuf>,
}

impl ExplainArgs {
    fn world_path(&self) -> Result<&PathBuf> {
        self.world
            .as_ref()
            .ok_or_else(|| Error::flag("--world", "this figure needs --world W"))
    }
    fn model_path(&self) -> Result<&PathBuf> {
        self.model
            .as_ref()
            .ok_or_else(|| Error::flag("--model", "this figure needs --model M"))
    }
}

/// `--name` as the flag is spelled (`record_steps` -> `--record-steps`).
fn flag(name: &str) -> String {
    format!("--{}", name.replace('_', "-"))
}

/// `Err` naming the flag `--name` unless `v` is finite and > 0.
fn positive(name: &str, v: f64) -> Result<()> {
    finite_from_zero(name, v, true)
}

/// `Err` naming the flag `--name` unless `v` is finite and >= 0.
fn non_negative(name: &str, v: f64) -> Result<()> {
    finite_from_zero(name, v, false)
}

/// `Err` naming the flag `--name` unless `v` is finite and above 0 (`strict`) or at least 0.
fn finite_from_zero(name: &str, v: f64, strict: bool) -> Result<()> {
    let (ok, op) = if strict {
        (v > 0.0, ">")
    } else {
        (v >= 0.0, ">=")
    };
    if v.is_finite() && ok {
        Ok(())
    } else {
        Err(Error::flag(
            flag(name),
            format!("must be finite and {op} 0, got {v}"),
        ))
    }
}

/// An error about `value` of the flag `--name`, with the message of `e` (which did not name the flag).
pub(crate) fn on_flag(name: &str, value: &str, e: Error) -> Error {
    let message = match e {
        Error::Parse { message, .. } | Error::Invalid(message) => message,
        other => other.to_string(),
    };
    let message = if message.contains(value) {
        message
    } else {
        format!("{value:?}: {message}")
    };
    Error::flag(flag(name), message)
}

/// Refuse bad flag values before anything is written; every error names its flag.
fn check_args(a: &ExplainArgs) -> Result<()> {
    let zero = |name: &str| Error::flag(flag(name), "must be > 0");
    positive("band", a.band)?;
    positive("ratio", a.ratio)?;
    non_negative("noise", a.noise)?;
    non_negative("impulse", a.impulse)?;
    if a.grid == 0 {
        return Err(zero("grid"));
    }
    if a.seeds == 0 {
        return Err(zero("seeds"));
    }
    let runs_seeds = matches!(
        a.what,
        What::Sgm | What::Voronoi | What::Critic | What::Fig5f
    );
    if runs_seeds && a.seed.checked_add(a.seeds - 1).is_none() {
        return Err(Error::flag(
            "--seed",
            format!("{} + {} seeds runs past the largest seed", a.seed, a.seeds),
        ));
    }
    parse_steps(&a.step)?;
    state(a)?;
    if let Some(p) = a.pairs {
        positive("pairs", p)?;
    }
    match a.what {
        What::Voronoi | What::Fig5f if a.steps < STEADY_FROM => Err(Error::flag(
            "--steps",
            format!(
                "must be at least {STEADY_FROM} (the steady window starts at step {STEADY_FROM}), got {}",
                a.steps
            ),
        )),
        What::Confined if first_step(a)? > a.steps => Err(Error::flag(
            "--step",
            format!(
                "the critic map's step {} is after the run's last (--steps {})",
                first_step(a)?,
                a.steps
            ),
        )),
        What::Shap if a.mlp.is_none() && a.record_steps == 0 => Err(zero("record_steps")),
        What::Shap if a.mlp.is_none() && a.background_rows == 0 => Err(zero("background_rows")),
        _ => Ok(()),
    }
}

fn parse_steps(s: &str) -> Result<Vec<u64>> {
    s.split(',')
        .map(|x| {
            x.trim()
                .parse::<u64>()
                .map_err(|_| Error::flag("--step", format!("{x:?} is not a step")))
        })
        .collect()
}

/// The first of `--step` (the step of a single map).
fn first_step(a: &ExplainArgs) -> Result<u64> {
    Ok(*parse_steps(&a.step)?.first().unwrap_or(&80))
}

fn state(a: &ExplainArgs) -> Result<ProbeState> {
    a.state
        .parse::<ProbeState>()
        .map_err(|e| on_flag("state", &a.state, e))
}

/// `TEAM=N` of `--count`.
fn parse_count(c: &str) -> Result<(String, usize)> {
    let (t, n) = c
        .split_once('=')
        .ok_or_else(|| Error::flag("--count", format!("{c:?} is not TEAM=N")))?;
    let t = t.trim();
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| Error::flag("--count", format!("{t}: {n:?} is not a count")))?;
    if n == 0 {
        return Err(Error::flag(
            "--count",
            format!("{t}: must be > 0 (--without-team removes a team)"),
        ));
    }
    Ok((t.to_string(), n))
}

/// `PATTERN=VALUE` of `--override`.
fn parse_override(o: &str) -> Result<Override> {
    let (k, v) = o
        .split_once('=')
        .ok_or_else(|| Error::flag("--override", format!("{o:?} is not PATTERN=VALUE")))?;
    let k = k.trim();
    let value: f32 = v
        .trim()
        .parse()
        .ok()
        .filter(|x: &f32| x.is_finite())
        .ok_or_else(|| Error::flag("--override", format!("{k}: {v:?} is not a finite number")))?;
    Ok(Override {
        pattern: k.to_string(),
        value,
    })
}

/// The run the flags describe, its team names checked against the world (each error naming its flag).
fn scene(a: &ExplainArgs) -> Result<Scene> {
    let scene = Scene {
        world: a.world_path()?.clone(),
        set: a.set.clone(),
        model: a.model_path()?.clone(),
        without_team: a.without_team.clone(),
        counts: a
            .counts
            .iter()
            .map(|c| parse_count(c))
            .collect::<Result<_>>()?,
        ratio: a.ratio,
        team: a.team.clone(),
        overrides: a
            .overrides
            .iter()
            .map(|o| parse_override(o))
            .collect::<Result<_>>()?,
        noise: a.noise,
        controller: a.controller.clone(),
        controller_config: a.controller_config.clone(),
    };
    check_names(&scene, &a.counts)?;
    Ok(scene)
}

/// The teams that `scene` removes, resizes and probes exist in its world (`counts`: the `--count` values
/// as given).
fn check_names(scene: &Scene, counts: &[String]) -> Result<()> {
    let mut w = scene.load_world()?;
    if let Some(t) = &scene.without_team {
        w = remove_team(w, t).map_err(|e| on_flag("without_team", t, e))?;
    }
    for ((t, n), raw) in scene.counts.iter().zip(counts) {
        w.set_team_count(t, *n)
            .map_err(|e| on_flag("count", raw, e))?;
    }
    if let Some(t) = &scene.team {
        team_index(&w, t).map_err(|e| on_flag("team", t, e))?;
    }
    Ok(())
}

/// The options of the ARM (and the SGM's map), `--channel` checked against the probed team's actions.
fn arm_options(a: &ExplainArgs) -> Result<ArmOptions> {
    let o = ArmOptions {
        scene: scene(a)?,
        seed: a.seed,
        step: first_step(a)?,
        grid: a.grid,
        channel: a.channel.clone(),
        state: state(a)?,
    };
    arm::output(&o.scene.setup(o.seed)?, &o.channel)
        .map_err(|e| on_flag("channel", &a.channel, e))?;
    Ok(o)
}

fn voronoi_options(a: &ExplainArgs) -> Result<VoronoiOptions> {
    Ok(VoronoiOptions {
        scene: scene(a)?,
        seed: a.seed,
        seeds: a.seeds,
        steps: a.steps,
        condition: match a.condition {
            Condition::Move => voronoi::Condition::Move,
            Condition::Impulse => voronoi::Condition::Impulse,
        },
        impulse: a.impulse,
    })
}

fn critic_options(a: &ExplainArgs) -> Result<CriticOptions> {
    let steps = parse_steps(&a.step)?;
    Ok(CriticOptions {
        scene: scene(a)?,
        seed: a.seed,
        seeds: a.seeds,
        steps: a.steps,
        // one --step (the default): the maps at 10, 60 and 150
        map_steps: if steps.len() > 1 {
            steps
        } else {
            vec![10, 60, 150]
        },
        grid: a.grid,
        state: state(a)?,
    })
}

/// The SHAP figure: its input from `--mlp` files or recorded under the model, `--pairs` checked against
/// the background.
fn shap_figure(a: &ExplainArgs, out: &Path) -> Result<serde_json::Value> {
    let mut method: Method = a
        .method
        .parse::<Method>()
        .map_err(|e| on_flag("method", &a.method, e))?
        .with_seed(a.seed);
    if let (Some(pairs), Method::Permutation(c)) = (a.pairs, &mut method) {
        c.pairs = pairs;
    }
    let input = match &a.mlp {
        Some(file) => {
            let activation =
                |name: &str, v: &str| v.parse::<Activation>().map_err(|e| on_flag(name, v, e));
            let hidden = activation("hidden_activation", &a.hidden_activation)?;
            let output = activation("output_activation", &a.output_activation)?;
            let background = a
                .background
                .as_ref()
                .ok_or_else(|| Error::flag("--background", "--mlp needs --background B.csv"))?;
            let rows = a
                .rows
                .as_ref()
                .ok_or_else(|| Error::flag("--rows", "--mlp needs --rows X.csv"))?;
            ShapInput::from_files(file, hidden, output, background, rows)?
        }
        None => ShapInput::record(&Recording {
            scene: scene(a)?,
            seed: a.seed,
            steps: a.record_steps,
            background_rows: a.background_rows,
            explain_rows: a.explain_rows,
        })?,
    };
    if let (Some(pairs), Method::Permutation(c)) = (a.pairs, &method) {
        c.check(input.background.rows())
            .map_err(|e| on_flag("pairs", &pairs.to_string(), e))?;
    }
    shap::figure(&input, &method, out)
}

/// Run `swarmlens explain`.
pub fn run(a: &ExplainArgs) -> Result<()> {
    check_args(a)?;
    write_summary(
        &a.out,
        a.world.as_deref(),
        a.model.as_deref(),
        &a.set,
        || figure(a),
    )
}

/// Run `figure` into `out` (created; removed again if the figure fails before writing to it), then write
/// its summary, with what it was made from (`world`, `model`, the world's overrides `set`), to
/// `out/summary.json` and print it.
pub(crate) fn write_summary(
    out: &Path,
    world: Option<&Path>,
    model: Option<&Path>,
    set: &[String],
    figure: impl FnOnce() -> Result<serde_json::Value>,
) -> Result<()> {
    let existed = out.exists();
    create_dir(out)?;
    let mut summary = match figure() {
        Ok(s) => s,
        Err(e) => {
            // an output directory made by this run goes again if nothing was written to it
            if !existed {
                let _ = std::fs::remove_dir(out);
            }
            return Err(e);
        }
    };
    if let Some(o) = summary.as_object_mut() {
        if let Some(w) = world {
            o.entry("world").or_insert(w.display().to_string().into());
        }
        if let Some(m) = model {
            o.entry("model").or_insert(m.display().to_string().into());
        }
        o.entry("set").or_insert(set.to_vec().into());
    }
    crate::io::write_json(out.join("summary.json"), &summary)?;
    println!("{summary}");
    Ok(())
}

/// The figure `a.what`: its files written into `--out`, its summary returned.
fn figure(a: &ExplainArgs) -> Result<serde_json::Value> {
    let out = &a.out;
    match a.what {
        What::Arm => arm::figure(&arm_options(a)?, out),
        What::Sgm => sgm::figure(
            &SgmOptions {
                arm: arm_options(a)?,
                seeds: a.seeds,
                band: a.band,
                gradient: match a.gradient {
                    Gradient::Map => sgm::Gradient::Map,
                    Gradient::StateHeld => sgm::Gradient::StateHeld,
                },
            },
            out,
        ),
        What::Voronoi => voronoi::figure(&voronoi_options(a)?, out),
        What::Fig5f => fig5f::figure(&voronoi_options(a)?, out),
        What::Critic => critic::figure(&critic_options(a)?, out),
        What::Confined => confined::figure(
            &ConfinedOptions {
                scene: scene(a)?,
                seed: a.seed,
                steps: a.steps,
                map_step: first_step(a)?,
                grid: a.grid,
                state: state(a)?,
            },
            out,
        ),
        What::Shap => shap_figure(a, out),
        What::Ablation => super::study::ablation(
            a.config
                .as_deref()
                .ok_or_else(|| Error::flag("--config", "the ablation needs --config FILE"))?,
            out,
        ),
    }
}
