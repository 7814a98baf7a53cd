//! `swarmlens explain arm|sgm|voronoi|critic`: the paper's explanation figures from a trained model.

use crate::control::{act_all, Controller};
use crate::error::{Error, Result};
use crate::explain::arm::{arm, sgm, sgm_state_held, state_sources, ArmOutput, ArmSpec, Map};
use crate::explain::probe::ProbeState;
use crate::explain::report::{
    draw_map as draw, in_out_stats, predators, top_cells_boundary_distance,
};
use crate::explain::voronoi::{boundary_distance, steps_back_below};
use crate::io::{create_dir, write_atomic};
use crate::plot::{line_plot, LinePlot, Series};
use crate::policy::model::Model;
use crate::registry::ControllerSpec;
use crate::stats::mean_ci;
use crate::task::{Env, ObsSettings, Snapshot};
use crate::world::World;
use clap::{Args, ValueEnum};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;
use std::path::PathBuf;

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
    /// Causal ablations (Fig. 3c-d): retrain with features masked, test every model on the same seeds
    /// (`--config FILE`, see [`crate::explain::ablation`]).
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
    /// Override a world setting, `KEY=VALUE` (repeatable): `task.shield_range=1.01`,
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
        self.world.as_ref().ok_or_else(|| {
            Error::input(
                "--world",
                "command line",
                "world",
                "this figure needs --world W",
            )
        })
    }
    fn model_path(&self) -> Result<&PathBuf> {
        self.model.as_ref().ok_or_else(|| {
            Error::input(
                "--model",
                "command line",
                "model",
                "this figure needs --model M",
            )
        })
    }
}

struct Setup {
    env: Env,
    model: Model,
    team: usize,
}

fn setup(a: &ExplainArgs, seed: u64) -> Result<Setup> {
    setup_with(a, World::load_with(a.world_path()?, &a.set)?, seed)
}

/// [`setup`] for a `world` already loaded from `a`'s world file and `--set`s.
fn setup_with(a: &ExplainArgs, mut world: World, seed: u64) -> Result<Setup> {
    if let Some(t) = &a.without_team {
        if world.team_index(t).is_none() {
            return Err(Error::input(
                "--without-team",
                "command line",
                "without_team",
                format!("unknown team {t:?} (teams: {})", world.teams.join(", ")),
            ));
        }
        world = world.without_team(t);
    }
    for c in &a.counts {
        let (t, n) = c.split_once('=').ok_or_else(|| {
            Error::input(
                "--count",
                "command line",
                "count",
                format!("{c:?} is not TEAM=N"),
            )
        })?;
        let n: usize = n.trim().parse().map_err(|_| {
            Error::input(
                "--count",
                "command line",
                t,
                format!("{n:?} is not a count"),
            )
        })?;
        if n == 0 {
            return Err(Error::input(
                "--count",
                "command line",
                t.trim(),
                "must be > 0 (--without-team removes a team)",
            ));
        }
        world
            .set_team_count(t.trim(), n)
            .map_err(|e| on_flag("count", c, e))?;
    }
    if a.ratio != 1.0 {
        // --ratio is checked with the other flags (check_args)
        world.scale_team_speed("predator", a.ratio);
    }
    let model = Model::load(a.model_path()?)?;
    let mut env = Env::new(&world, seed)?;
    let team = match &a.team {
        Some(t) => world.team_index(t).ok_or_else(|| {
            Error::input(
                "--team",
                "command line",
                "team",
                format!("unknown team {t:?}"),
            )
        })?,
        None => world.team_index("prey").unwrap_or(0),
    };
    let mut overrides = Vec::new();
    for o in &a.overrides {
        let (k, v) = o.split_once('=').ok_or_else(|| {
            Error::input(
                "--override",
                "command line",
                "override",
                format!("{o:?} is not PATTERN=VALUE"),
            )
        })?;
        let v: f32 = v
            .trim()
            .parse()
            .ok()
            .filter(|x: &f32| x.is_finite())
            .ok_or_else(|| {
                Error::input(
                    "--override",
                    "command line",
                    k,
                    format!("{v:?} is not a finite number"),
                )
            })?;
        overrides.push((k.trim().to_string(), v));
    }
    env.set_obs_settings(ObsSettings {
        overrides,
        noise_sigma: a.noise,
        teams: vec![],
    })?;
    Ok(Setup { env, model, team })
}

fn controllers(a: &ExplainArgs, s: &Setup, seed: u64) -> Result<Vec<Box<dyn Controller>>> {
    let baselines = a
        .controller_config
        .as_deref()
        .map(crate::baseline::BaselineConfig::load)
        .transpose()?;
    crate::registry::build(
        &ControllerSpec::parse(&a.controller)?,
        &s.env,
        seed,
        Some(&s.model),
        baselines.as_ref(),
    )
}

fn step_env(env: &mut Env, ctls: &mut [Box<dyn Controller>], still: Option<usize>) -> Result<()> {
    let mut acts = vec![Vec::new(); env.team_names().len()];
    act_all(ctls, env, &mut acts)?;
    if let Some(t) = still {
        for pair in acts[t].chunks_mut(2) {
            pair.copy_from_slice(&[0.0, -1.0]);
        }
    }
    let refs: Vec<&[f32]> = acts.iter().map(|v| v.as_slice()).collect();
    env.step(&refs)?;
    Ok(())
}

fn channel(a: &ExplainArgs, s: &Setup) -> Result<ArmOutput> {
    if a.channel == "critic" {
        return Ok(ArmOutput::Critic);
    }
    let index = s
        .env
        .action_layout(s.team)
        .index(&a.channel)
        .map_err(|e| on_flag("channel", &a.channel, e))?;
    Ok(ArmOutput::Channel(index))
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
        Err(Error::input(
            format!("--{name}"),
            "command line",
            name,
            format!("must be finite and {op} 0, got {v}"),
        ))
    }
}

/// An error about `value` of the flag `--name`, with the message of `e` (which did not name the flag).
fn on_flag(name: &str, value: &str, e: Error) -> Error {
    let message = match e {
        Error::Parse { message, .. } => message,
        other => other.to_string(),
    };
    let message = if message.contains(value) {
        message
    } else {
        format!("{value:?}: {message}")
    };
    Error::input(
        format!("--{}", name.replace('_', "-")),
        "command line",
        name,
        message,
    )
}

/// The first step of the Voronoi figures' steady window (steps 80 to 120).
const STEADY_FROM: u64 = 80;

/// Refuse bad flag values before anything is written; every error names its flag.
fn check_args(a: &ExplainArgs) -> Result<()> {
    let zero = |name: &str| {
        Error::input(
            format!("--{}", name.replace('_', "-")),
            "command line",
            name,
            "must be > 0",
        )
    };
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
        return Err(Error::input(
            "--seed",
            "command line",
            "seed",
            format!("{} + {} seeds runs past the largest seed", a.seed, a.seeds),
        ));
    }
    parse_steps(&a.step)?;
    a.state.parse::<ProbeState>()?;
    if let Some(p) = a.pairs {
        positive("pairs", p)?;
    }
    match a.what {
        What::Voronoi | What::Fig5f if a.steps < STEADY_FROM => Err(Error::input(
            "--steps",
            "command line",
            "steps",
            format!(
                "must be at least {STEADY_FROM} (the steady window starts at step {STEADY_FROM}), got {}",
                a.steps
            ),
        )),
        What::Shap if a.mlp.is_none() && a.record_steps == 0 => Err(zero("record_steps")),
        What::Shap if a.mlp.is_none() && a.background_rows == 0 => Err(zero("background_rows")),
        _ => Ok(()),
    }
}

/// Run `swarmlens explain`.
pub fn run(a: &ExplainArgs) -> Result<()> {
    check_args(a)?;
    let existed = a.out.exists();
    create_dir(&a.out)?;
    let mut summary = match figure(a) {
        Ok(s) => s,
        Err(e) => {
            // an output directory made by this run goes again if nothing was written to it
            if !existed {
                let _ = std::fs::remove_dir(&a.out);
            }
            return Err(e);
        }
    };
    // what the figure was made from, with the world's overrides
    if let Some(o) = summary.as_object_mut() {
        if let Some(w) = &a.world {
            o.entry("world").or_insert(w.display().to_string().into());
        }
        if let Some(m) = &a.model {
            o.entry("model").or_insert(m.display().to_string().into());
        }
        o.entry("set").or_insert(a.set.clone().into());
    }
    crate::io::write_json(a.out.join("summary.json"), &summary)?;
    println!("{summary}");
    Ok(())
}

/// The figure `a.what`: its files written, its summary returned.
fn figure(a: &ExplainArgs) -> Result<serde_json::Value> {
    match a.what {
        What::Arm | What::Sgm => arm_figure(a),
        What::Voronoi => voronoi_figure(a),
        What::Critic => critic_figure(a),
        What::Fig5f => fig5f(a),
        What::Confined => confined(a),
        What::Shap => shap_figure(a),
        What::Ablation => ablation(a),
    }
}

fn parse_steps(s: &str) -> Result<Vec<u64>> {
    s.split(',')
        .map(|x| {
            x.trim().parse::<u64>().map_err(|_| {
                Error::input(
                    "--step",
                    "command line",
                    "step",
                    format!("{x:?} is not a step"),
                )
            })
        })
        .collect()
}

/// One probed snapshot: the run of `a` with `seed` to step `step`, its map, and the last 30 positions of
/// every member of the probed team.
struct Probed {
    s: Setup,
    snap: Snapshot,
    spec: ArmSpec,
    map: Map,
    trails: Vec<Vec<[f64; 2]>>,
    seconds: f64,
}

fn probe_at(a: &ExplainArgs, seed: u64, step: u64) -> Result<Probed> {
    let mut s = setup(a, seed)?;
    let mut ctls = controllers(a, &s, seed)?;
    let team = s.team;
    let mut trails: Vec<Vec<[f64; 2]>> = vec![Vec::new(); s.env.members(team).len()];
    for _ in 0..step {
        step_env(&mut s.env, &mut ctls, None)?;
        for (k, &i) in s.env.members(team).iter().enumerate() {
            let p = s.env.sim().positions()[i];
            if let Some(last) = trails[k].last() {
                if (last[0] - p[0]).abs() > 0.5 || (last[1] - p[1]).abs() > 0.5 {
                    trails[k].push([f64::NAN, f64::NAN]);
                }
            }
            trails[k].push(p);
        }
    }
    for t in trails.iter_mut() {
        let n = t.len();
        t.drain(..n.saturating_sub(30));
    }
    let snap = s.env.snapshot();
    let policy = s.model.for_team(&s.env, s.team)?;
    let spec = ArmSpec {
        grid: (a.grid, a.grid),
        extent: None,
        team: s.team,
        output: channel(a, &s)?,
        state: a.state.parse::<ProbeState>()?,
        seed,
    };
    let start = std::time::Instant::now();
    let map = arm(&s.env, &snap, &policy, &spec)?;
    let seconds = start.elapsed().as_secs_f64();
    Ok(Probed {
        s,
        snap,
        spec,
        map,
        trails,
        seconds,
    })
}

/// The SGM of a probed map, as `--gradient` says.
fn sgm_of(a: &ExplainArgs, p: &Probed) -> Map {
    match a.gradient {
        Gradient::Map => sgm(&p.map),
        Gradient::StateHeld => {
            sgm_state_held(&p.map, &state_sources(&p.s.env, &p.snap, &p.map, &p.spec))
        }
    }
}

/// Width in m of the distance bins of the SGM profile, and their number (0 to 0.3 m from the boundary).
const PROFILE_BIN: f64 = 0.01;
const PROFILE_BINS: usize = 30;

/// The SGM map's mean within `band` m of the predators' Voronoi boundary and elsewhere (NaN with fewer
/// than two predators), and its mean per 0.01 m bin of distance from the boundary (NaN where a bin holds
/// no cell).
fn sgm_near_far(g: &Map, p: &Probed, band: f64) -> (f64, f64, Vec<f64>) {
    let preds = predators(&p.snap, &p.s.env);
    let (mut near, mut far) = (Vec::new(), Vec::new());
    let mut bins = vec![(0.0, 0usize); PROFILE_BINS];
    if preds.len() >= 2 {
        for (c, v) in g.centers().iter().zip(&g.values) {
            let d = boundary_distance(p.s.env.sim().arena(), *c, &preds);
            if d <= band {
                near.push(*v);
            } else {
                far.push(*v);
            }
            if let Some(b) = bins.get_mut((d / PROFILE_BIN) as usize) {
                b.0 += *v;
                b.1 += 1;
            }
        }
    }
    let mean = |v: &[f64]| {
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let profile = bins
        .iter()
        .map(|&(s, n)| if n == 0 { f64::NAN } else { s / n as f64 })
        .collect();
    (mean(&near), mean(&far), profile)
}

/// `sgm_profile.csv` and `sgm_profile.png`: the mean SGM per bin of distance from the Voronoi boundary,
/// at `step`, with its 95% interval over the seeds (one profile per seed); returns the JSON summary.
fn sgm_profile(a: &ExplainArgs, step: u64, profiles: &[Vec<f64>]) -> Result<serde_json::Value> {
    let mut csv = String::from("distance_lo_m,distance_hi_m,mean,lo,hi,seeds\n");
    let (mut x, mut m, mut lo, mut hi) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for b in 0..PROFILE_BINS {
        let v: Vec<f64> = profiles
            .iter()
            .map(|p| p[b])
            .filter(|v| v.is_finite())
            .collect();
        let (mean, l, h) = mean_ci(&v);
        let d0 = b as f64 * PROFILE_BIN;
        csv.push_str(&format!(
            "{d0},{},{mean},{l},{h},{}\n",
            d0 + PROFILE_BIN,
            v.len()
        ));
        if !v.is_empty() {
            x.push(d0 + PROFILE_BIN / 2.0);
            m.push(mean);
            lo.push(if l.is_finite() { l } else { mean });
            hi.push(if h.is_finite() { h } else { mean });
        }
    }
    write_atomic(a.out.join("sgm_profile.csv"), csv.as_bytes())?;
    let mut plot = LinePlot::new(
        format!(
            "SGM of {} by distance from the predators' Voronoi boundary, step {}, probe state {}",
            a.channel, step, a.state
        ),
        "distance from the boundary (m), bins of 0.01 m",
        "mean |grad| per m",
    );
    plot.series.push(
        Series::new(
            format!("mean over {} seeds, 95% band", profiles.len()),
            x.clone(),
            m.clone(),
        )
        .with_band(lo, hi),
    );
    line_plot(a.out.join("sgm_profile.png"), &plot)?;
    Ok(serde_json::json!({
        "bin_m": PROFILE_BIN,
        "distance_m": x,
        "mean": m,
    }))
}

fn arm_figure(a: &ExplainArgs) -> Result<serde_json::Value> {
    let step = *parse_steps(&a.step)?.first().unwrap_or(&80);
    let mut p = probe_at(a, a.seed, step)?;
    if a.what == What::Sgm && predators(&p.snap, &p.s.env).len() < 2 {
        return Err(Error::input(
            a.world_path()?,
            "populations",
            "team",
            "explain sgm needs at least two predators (the SGM is compared near their Voronoi boundary)",
        ));
    }
    write_atomic(a.out.join("arm.csv"), p.map.to_csv().as_bytes())?;
    let t = step as f64 * p.s.env.sim().physics().dt;
    draw(
        a.out.join("arm.png"),
        &p.map,
        &p.snap,
        &p.s.env,
        &format!("ARM of {} at step {step} (t = {t:.1} s)", a.channel),
        &a.channel,
        std::mem::take(&mut p.trails),
    )?;
    let values = &p.map.values;
    let mut out = serde_json::json!({"what": "arm", "channel": a.channel, "step": step, "grid": a.grid, "state": a.state, "seconds": p.seconds, "min": values.iter().copied().fold(f64::INFINITY, f64::min), "max": values.iter().copied().fold(f64::NEG_INFINITY, f64::max)});
    if a.what == What::Sgm {
        let g = sgm_of(a, &p);
        write_atomic(a.out.join("sgm.csv"), g.to_csv().as_bytes())?;
        draw(
            a.out.join("sgm.png"),
            &g,
            &p.snap,
            &p.s.env,
            &format!("SGM of {} at step {step} (per m)", a.channel),
            "|grad| per m",
            vec![],
        )?;
        let (near, far, profile) = sgm_near_far(&g, &p, a.band);
        out["sgm_near_boundary"] = near.into();
        out["sgm_elsewhere"] = far.into();
        out["sgm_ratio"] = (near / far).into();
        out["band_m"] = a.band.into();
        out["gradient"] = a
            .gradient
            .to_possible_value()
            .map(|v| v.get_name().to_string())
            .into();
        out["what"] = "sgm".into();
        // the same figures on every seed of --seed .. --seed + --seeds - 1 (the map above is the first)
        let mut rows = vec![(near, far)];
        let mut profiles = vec![profile];
        for k in 1..a.seeds.max(1) {
            let q = probe_at(a, a.seed + k, step)?;
            let (n, f, prof) = sgm_near_far(&sgm_of(a, &q), &q, a.band);
            rows.push((n, f));
            profiles.push(prof);
        }
        out["profile"] = sgm_profile(a, step, &profiles)?;
        let ci = |v: Vec<f64>| {
            let (m, l, h) = mean_ci(&v);
            serde_json::json!({"mean": m, "lo": l, "hi": h})
        };
        let mut csv = String::from("seed,sgm_near_boundary,sgm_elsewhere,sgm_ratio\n");
        for (k, (n, f)) in rows.iter().enumerate() {
            csv.push_str(&format!("{},{n},{f},{}\n", a.seed + k as u64, n / f));
        }
        write_atomic(a.out.join("sgm_seeds.csv"), csv.as_bytes())?;
        out["over_seeds"] = serde_json::json!({
            "seeds": rows.len(),
            "sgm_near_boundary": ci(rows.iter().map(|r| r.0).collect()),
            "sgm_elsewhere": ci(rows.iter().map(|r| r.1).collect()),
            "sgm_ratio": ci(rows.iter().map(|r| r.0 / r.1).collect()),
        });
    }
    Ok(out)
}

/// Mean prey-to-boundary distance per step, one curve per seed, under the prey controller of `a`.
fn voronoi_curves(a: &ExplainArgs) -> Result<Vec<Vec<f64>>> {
    let mut curves: Vec<Vec<f64>> = Vec::new();
    for k in 0..a.seeds {
        let seed = a.seed + k;
        let mut s = setup(a, seed)?;
        let pred = s
            .env
            .team_names()
            .iter()
            .position(|t| t == "predator")
            .ok_or_else(|| {
                Error::input(
                    a.world.clone().unwrap_or_default(),
                    "populations",
                    "team",
                    "the Voronoi analysis needs a predator team",
                )
            })?;
        let prey = s.team;
        let mut ctls = controllers(a, &s, seed)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(7);
        let mut curve = Vec::new();
        for t in 0..=a.steps {
            let snap = s.env.snapshot();
            let preds = predators(&snap, &s.env);
            let d: Vec<f64> = s
                .env
                .members(prey)
                .iter()
                .map(|&i| boundary_distance(s.env.sim().arena(), snap.state.positions[i], &preds))
                .collect();
            curve.push(d.iter().sum::<f64>() / d.len().max(1) as f64);
            if t == a.steps {
                break;
            }
            let still = match a.condition {
                Condition::Move => !(100..150).contains(&t),
                Condition::Impulse => true,
            };
            if a.condition == Condition::Impulse && t == 120 {
                s.env.kick(prey, a.impulse, &mut rng)?;
            }
            step_env(&mut s.env, &mut ctls, still.then_some(pred))?;
        }
        curves.push(curve);
    }
    Ok(curves)
}

/// Fig. 5f: the boundary distance in condition (f) for the learned prey and for every baseline, one plot.
fn fig5f(a: &ExplainArgs) -> Result<serde_json::Value> {
    let mut plot = LinePlot::new(
        "prey distance to the predators' Voronoi boundary, predators still, impulse at t = 120",
        "step (t = 0.1 s per step)",
        "distance (m)",
    );
    let mut out = serde_json::Map::new();
    let mut csv = String::from("controller,step,mean,lo,hi\n");
    for ctl in ["policy", "vicsek", "reynolds", "couzin"] {
        let args = ExplainArgs {
            controller: format!("prey={ctl},predator=policy"),
            condition: Condition::Impulse,
            ..a.clone()
        };
        let curves = voronoi_curves(&args)?;
        let n = curves[0].len();
        let (mut m, mut lo, mut hi) = (Vec::new(), Vec::new(), Vec::new());
        for t in 0..n {
            let (x, l, h) = mean_ci(&curves.iter().map(|c| c[t]).collect::<Vec<_>>());
            let _ = writeln!(csv, "{ctl},{t},{x:.6},{l:.6},{h:.6}");
            m.push(x);
            lo.push(l);
            hi.push(h);
        }
        let steady: Vec<f64> = curves
            .iter()
            .map(|c| c[80..121.min(n)].iter().sum::<f64>() / (121.min(n) - 80) as f64)
            .collect();
        let (sm, sl, sh) = mean_ci(&steady);
        let back = steps_back_below(&m, 120, 0.07);
        out.insert(ctl.into(), serde_json::json!({"steady_80_120": {"mean": sm, "lo": sl, "hi": sh}, "max_after_impulse": m.get(121..).map(peak), "steps_back_below_0.07": back}));
        plot.series.push(
            Series::new(
                if ctl == "policy" { "RL" } else { ctl },
                (0..n).map(|t| t as f64).collect(),
                m,
            )
            .with_band(lo, hi),
        );
    }
    write_atomic(a.out.join("fig5f.csv"), csv.as_bytes())?;
    line_plot(a.out.join("fig5f.png"), &plot)?;
    Ok(
        serde_json::json!({"what": "fig5f", "seeds": a.seeds, "impulse": a.impulse, "controllers": out}),
    )
}

fn voronoi_figure(a: &ExplainArgs) -> Result<serde_json::Value> {
    let curves = voronoi_curves(a)?;
    let n = curves[0].len();
    let dt = 0.1;
    let mut csv = String::from("step,t,mean,lo,hi\n");
    let (mut m, mut lo, mut hi) = (Vec::new(), Vec::new(), Vec::new());
    for t in 0..n {
        let (a1, b, c) = mean_ci(&curves.iter().map(|c| c[t]).collect::<Vec<_>>());
        let _ = writeln!(csv, "{t},{:.1},{a1:.6},{b:.6},{c:.6}", t as f64 * dt);
        m.push(a1);
        lo.push(b);
        hi.push(c);
    }
    write_atomic(a.out.join("voronoi.csv"), csv.as_bytes())?;
    let x: Vec<f64> = (0..n).map(|t| t as f64).collect();
    let mut plot = LinePlot::new(
        format!(
            "prey distance to the predators' Voronoi boundary ({:?}, ratio {})",
            a.condition, a.ratio
        ),
        "step (t = 0.1 s per step)",
        "distance (m)",
    );
    plot.series.push(
        Series::new(
            format!("mean over {} seeds, 95% band", a.seeds),
            x,
            m.clone(),
        )
        .with_band(lo, hi),
    );
    line_plot(a.out.join("voronoi.png"), &plot)?;
    let window = |r: std::ops::Range<usize>| -> serde_json::Value {
        let per_seed: Vec<f64> = curves
            .iter()
            .map(|c| c[r.clone()].iter().sum::<f64>() / r.len() as f64)
            .collect();
        let (mu, l, h) = mean_ci(&per_seed);
        serde_json::json!({"mean": mu, "lo": l, "hi": h})
    };
    let mut out = serde_json::json!({"what": "voronoi", "condition": format!("{:?}", a.condition), "ratio": a.ratio, "seeds": a.seeds, "steps": a.steps, "steady_80_120": window(80..121.min(n))});
    if a.condition == Condition::Impulse && n > 121 {
        out["peak_after_impulse"] = peak(&m[121..]).into();
        out["steps_back_below_0.07"] = steps_back_below(&m, 120, 0.07).into();
    }
    if a.condition == Condition::Move && n > 151 {
        // the excursion while the predators act (100 <= t < 150) and the return once they stop
        out["peak_100_150"] = peak(&m[100..150]).into();
        out["steps_after_150_back_below_0.07"] = steps_back_below(&m, 150, 0.07).into();
    }
    Ok(out)
}

/// The largest value of a curve (minus infinity when empty).
fn peak(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

fn critic_figure(a: &ExplainArgs) -> Result<serde_json::Value> {
    let steps = parse_steps(&a.step)?;
    let map_steps: Vec<u64> = if steps.len() > 1 {
        steps.clone()
    } else {
        vec![10, 60, 150]
    };
    let horizon = a.steps.max(*map_steps.iter().max().unwrap_or(&0));
    let every = 10u64;
    let mut series: Vec<Vec<[f64; 5]>> = Vec::new();
    let mut maps = serde_json::Map::new();
    for k in 0..a.seeds {
        let seed = a.seed + k;
        let mut s = setup(a, seed)?;
        if !matches!(s.env.task(), crate::task::Task::Assembly(_)) {
            return Err(Error::input(
                a.world_path()?,
                "task",
                "kind",
                "the critic figure needs an assembly world (its statistics are inside vs outside the shape)",
            ));
        }
        let policy = s.model.for_team(&s.env, s.team)?;
        let mut ctls = controllers(a, &s, seed)?;
        let mut row = Vec::new();
        for t in 0..=horizon {
            if t % every == 0 || (k == 0 && map_steps.contains(&t)) {
                let snap = s.env.snapshot();
                let grid = if k == 0 && map_steps.contains(&t) {
                    a.grid
                } else {
                    a.grid.min(100)
                };
                let spec = ArmSpec {
                    grid: (grid, grid),
                    extent: None,
                    team: s.team,
                    output: ArmOutput::Critic,
                    state: a.state.parse::<ProbeState>()?,
                    seed,
                };
                let map = arm(&s.env, &snap, &policy, &spec)?;
                if t % every == 0 {
                    match (
                        in_out_stats(&map, &snap),
                        top_cells_boundary_distance(&map, &snap),
                    ) {
                        (Some(st), Some(d)) => row.push([st[0], st[1], st[2], st[3], d]),
                        _ => {
                            return Err(Error::input(
                                "--grid",
                                "command line",
                                "grid",
                                format!(
                                    "no cell of the {grid} x {grid} critic map at step {t} (seed {seed}) lies inside the shape: use a finer grid"
                                ),
                            ))
                        }
                    }
                }
                if k == 0 && map_steps.contains(&t) {
                    write_atomic(
                        a.out.join(format!("critic_step{t}.csv")),
                        map.to_csv().as_bytes(),
                    )?;
                    draw(
                        a.out.join(format!("critic_step{t}.png")),
                        &map,
                        &snap,
                        &s.env,
                        &format!("critic ARM at step {t} (t = {:.1} s)", t as f64 * 0.1),
                        "Q(o, pi(o))",
                        vec![],
                    )?;
                    maps.insert(format!("step{t}"), format!("critic_step{t}.png").into());
                }
            }
            if t < horizon {
                step_env(&mut s.env, &mut ctls, None)?;
            }
        }
        series.push(row);
    }
    let n = series[0].len();
    let names = [
        "in_shape_mean",
        "out_shape_mean",
        "in_shape_top10",
        "out_shape_top10",
        "top10_cells_boundary_distance_m",
    ];
    let mut csv = String::from("step");
    for nm in names {
        let _ = write!(csv, ",{nm}_mean,{nm}_lo,{nm}_hi");
    }
    csv.push('\n');
    let mut plot = LinePlot::new(
        "critic values inside vs outside the shape",
        "step (t = 0.1 s per step)",
        "Q(o, pi(o))",
    );
    let x: Vec<f64> = (0..n).map(|k| (k as u64 * every) as f64).collect();
    let mut bands = vec![(Vec::new(), Vec::new(), Vec::new()); names.len()];
    let mut always_above = true;
    for k in 0..n {
        let _ = write!(csv, "{}", k as u64 * every);
        for j in 0..names.len() {
            let (m, l, h) = mean_ci(&series.iter().map(|r| r[k][j]).collect::<Vec<_>>());
            let _ = write!(csv, ",{m:.6},{l:.6},{h:.6}");
            bands[j].0.push(m);
            bands[j].1.push(l);
            bands[j].2.push(h);
        }
        always_above &= bands[0].0[k] > bands[1].0[k];
        csv.push('\n');
    }
    let dist = &bands[4].0;
    let (first, last) = (
        dist.first().copied().unwrap_or(f64::NAN),
        dist.last().copied().unwrap_or(f64::NAN),
    );
    for (j, (m, l, h)) in bands.into_iter().enumerate().take(4) {
        plot.series
            .push(Series::new(names[j], x.clone(), m).with_band(l, h));
    }
    write_atomic(a.out.join("critic_in_out.csv"), csv.as_bytes())?;
    line_plot(a.out.join("critic_in_out.png"), &plot)?;
    Ok(
        serde_json::json!({"what": "critic", "seeds": a.seeds, "noise": a.noise, "state": a.state, "maps": maps, "in_shape_mean_above_out_shape_at_every_step": always_above, "top10_cells_boundary_distance_first_m": first, "top10_cells_boundary_distance_last_m": last}),
    )
}

fn confined(a: &ExplainArgs) -> Result<serde_json::Value> {
    let mut args = a.clone();
    args.without_team = Some(
        args.without_team
            .clone()
            .unwrap_or_else(|| "predator".into()),
    );
    if args.overrides.is_empty() {
        args.overrides = vec!["pred*.d*=0".into()];
    }
    let world = World::load_with(a.world_path()?, &a.set)?;
    if world.arena().is_torus() {
        return Err(Error::input(
            a.world_path()?,
            "arena",
            "kind",
            "the confined analysis needs a walled arena",
        ));
    }
    if !matches!(
        crate::task::TaskSpec::of(&world)?,
        Some(crate::task::TaskSpec::Pursuit(_))
    ) {
        return Err(Error::input(
            a.world_path()?,
            "task",
            "kind",
            "the confined analysis needs a pursuit world",
        ));
    }
    let map_step = *parse_steps(&a.step)?.first().unwrap_or(&80);
    if map_step > a.steps {
        return Err(Error::input(
            "--step",
            "command line",
            "step",
            format!(
                "the critic map's step {map_step} is after the run's last (--steps {})",
                a.steps
            ),
        ));
    }
    let mut s = setup_with(&args, world, a.seed)?;
    let hw = s.env.sim().arena().half_width();
    let policy = s.model.for_team(&s.env, s.team)?;
    let mut ctls = controllers(&args, &s, a.seed)?;
    let d = s.env.obs_len();
    let (mut above, mut total) = (0usize, 0usize);
    let mut csv = String::from("step,agent,critic,critic_at_wall\n");
    let mut trails: Vec<Vec<[f64; 2]>> = vec![Vec::new(); s.env.members(s.team).len()];
    let mut summary_map = serde_json::Value::Null;
    for t in 0..=a.steps {
        let snap = s.env.snapshot();
        let mut real = Vec::new();
        s.env.observe(s.team, &mut real);
        let members = s.env.members(s.team).to_vec();
        let values = policy.value(&real, members.len())?;
        // the same robots moved onto their nearest wall point, one body radius inside the wall
        let ghost = crate::explain::probe::GhostWorld::new(&s.env, &snap, s.team)?;
        let mut wall_obs = vec![0.0f32; members.len() * d];
        let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
        let mut scratch = crate::task::Scratch::default();
        for (k, &i) in members.iter().enumerate() {
            let p = snap.state.positions[i];
            let r = s.env.sim().agents()[i].robot.radius;
            let q = if p[0].abs() >= p[1].abs() {
                [p[0].signum() * (hw - r), p[1]]
            } else {
                [p[0], p[1].signum() * (hw - r)]
            };
            let o = crate::spatial::Observer {
                pos: q,
                vel: snap.state.velocities[i],
                heading: snap.state.headings[i],
                team: s.team,
                exclude: Some(i),
            };
            ghost.observe(
                &s.env,
                &o,
                &mut rng,
                &mut scratch,
                &mut wall_obs[k * d..(k + 1) * d],
            );
            trails[k].push(p);
        }
        let at_wall = policy.value(&wall_obs, members.len())?;
        for (k, (v, w)) in values.iter().zip(&at_wall).enumerate() {
            let _ = writeln!(csv, "{t},{},{v:.6},{w:.6}", members[k]);
            total += 1;
            above += (v > w) as usize;
        }
        if t == map_step {
            let spec = ArmSpec {
                grid: (a.grid, a.grid),
                extent: None,
                team: s.team,
                output: ArmOutput::Critic,
                state: a.state.parse::<ProbeState>()?,
                seed: a.seed,
            };
            let map = arm(&s.env, &snap, &policy, &spec)?;
            write_atomic(a.out.join("confined_critic.csv"), map.to_csv().as_bytes())?;
            let tr: Vec<Vec<[f64; 2]>> = trails
                .iter()
                .map(|t| t[t.len().saturating_sub(40)..].to_vec())
                .collect();
            draw(
                a.out.join("confined_critic.png"),
                &map,
                &snap,
                &s.env,
                &format!("critic ARM, predators removed and overridden, step {t}"),
                "Q(o, pi(o))",
                tr,
            )?;
            summary_map = "confined_critic.png".into();
        }
        if t == a.steps {
            break;
        }
        step_env(&mut s.env, &mut ctls, None)?;
    }
    write_atomic(a.out.join("confined_values.csv"), csv.as_bytes())?;
    let metrics = s.env.metrics();
    let names = s.env.task().metric_names();
    let fm: serde_json::Map<String, serde_json::Value> = names
        .iter()
        .zip(metrics)
        .map(|(k, v)| (k.to_string(), v.into()))
        .collect();
    Ok(
        serde_json::json!({"what": "confined", "steps": a.steps, "state": a.state, "prey_steps": total, "fraction_critic_above_wall_value": above as f64 / total.max(1) as f64, "critic_map": summary_map, "final_metrics": fm, "overrides": args.overrides}),
    )
}

fn shap_figure(a: &ExplainArgs) -> Result<serde_json::Value> {
    use crate::explain::shap::{Background, Explainer, Method};
    use crate::policy::{Activation, Mlp};
    let mut method: Method = a
        .method
        .parse::<Method>()
        .map_err(|e| on_flag("method", &a.method, e))?
        .with_seed(a.seed);
    if let (Some(pairs), Method::Permutation(c)) = (a.pairs, &mut method) {
        c.pairs = pairs;
    }
    let (mlp, names, bg, rows, channels): (Mlp, Vec<String>, Background, Vec<f32>, Vec<String>) =
        if let Some(file) = &a.mlp {
            let spec = Mlp::spec_from_file(
                file,
                a.hidden_activation
                    .parse::<Activation>()
                    .map_err(|e| on_flag("hidden_activation", &a.hidden_activation, e))?,
                a.output_activation
                    .parse::<Activation>()
                    .map_err(|e| on_flag("output_activation", &a.output_activation, e))?,
            )?;
            let mlp = Mlp::load(file, spec)?;
            let bpath = a.background.as_ref().ok_or_else(|| {
                Error::input(
                    "--background",
                    "command line",
                    "background",
                    "--mlp needs --background B.csv",
                )
            })?;
            let rpath = a.rows.as_ref().ok_or_else(|| {
                Error::input("--rows", "command line", "rows", "--mlp needs --rows X.csv")
            })?;
            let (b, bw) = crate::explain::shap::read_csv_rows(bpath)?;
            let (x, xw) = crate::explain::shap::read_csv_rows(rpath)?;
            for (p, w) in [(bpath, bw), (rpath, xw)] {
                if w != mlp.spec.input {
                    return Err(Error::input(
                        p,
                        "csv",
                        "columns",
                        format!("{w} values per row, the network takes {}", mlp.spec.input),
                    ));
                }
            }
            let names = (0..mlp.spec.input).map(|i| format!("x{i}")).collect();
            let channels = (0..mlp.spec.output).map(|o| format!("output{o}")).collect();
            (mlp, names, Background::new(b, bw)?, x, channels)
        } else {
            // the paper's protocol: record the team's observations under the model, sample background and rows
            let mut s = setup(a, a.seed)?;
            let policy = s.model.for_team(&s.env, s.team)?;
            let mut ctls = controllers(a, &s, a.seed)?;
            let d = s.env.obs_len();
            let mut rec = Vec::new();
            let mut obs = Vec::new();
            for _ in 0..a.record_steps {
                s.env.observe(s.team, &mut obs);
                policy.apply_mask(&mut obs);
                rec.extend_from_slice(&obs);
                step_env(&mut s.env, &mut ctls, None)?;
            }
            let n = rec.len() / d.max(1);
            let bg = Background::sample(&rec, d, a.background_rows.min(n), a.seed)?;
            let rows = if a.explain_rows == 0 || a.explain_rows >= n {
                rec
            } else {
                let sample = Background::sample(&rec, d, a.explain_rows, a.seed.wrapping_add(1))?;
                sample.data().to_vec()
            };
            let names = policy.obs_layout.names();
            let channels = policy
                .action_layout
                .channels
                .iter()
                .map(|c| c.name.clone())
                .collect();
            (policy.actor.clone(), names, bg, rows, channels)
        };
    if let (Some(pairs), Method::Permutation(c)) = (a.pairs, &method) {
        c.check(bg.rows())
            .map_err(|e| on_flag("pairs", &pairs.to_string(), e))?;
    }
    let ex = Explainer::new(&mlp, &bg)?.with_feature_names(names)?;
    let start = std::time::Instant::now();
    let att = ex.explain(&rows, &method)?;
    let secs = start.elapsed().as_secs_f64();
    att.write_csv(a.out.join("values.csv"))?;
    let mut tops = serde_json::Map::new();
    for (o, ch) in channels.iter().enumerate() {
        let top = att.top(o, 10);
        let chart = crate::plot::BarChart::new(
            format!("top 10 features by mean |SHAP| for {ch}"),
            "mean |SHAP value|",
            top.iter().map(|t| t.0.clone()).collect(),
            top.iter().map(|t| t.1).collect(),
        );
        crate::plot::bar_chart(a.out.join(format!("shap_top10_{ch}.png")), &chart)?;
        tops.insert(
            ch.clone(),
            top.iter()
                .map(|(n, v)| serde_json::json!({"feature": n, "mean_abs": v}))
                .collect::<Vec<_>>()
                .into(),
        );
    }
    let n_rows = rows.len() / mlp.spec.input.max(1);
    Ok(
        serde_json::json!({"what": "shap", "method": method.name(), "rows": n_rows, "background_rows": bg.data().len() / mlp.spec.input.max(1), "seconds": secs, "seconds_per_row": secs / n_rows.max(1) as f64, "additivity_error": att.additivity_error(), "top10": tops}),
    )
}

fn ablation(a: &ExplainArgs) -> Result<serde_json::Value> {
    let config = a.config.as_ref().ok_or_else(|| {
        Error::input(
            "--config",
            "command line",
            "config",
            "the ablation needs --config FILE",
        )
    })?;
    let exe = std::env::current_exe().map_err(|e| Error::io("current executable", e))?;
    let summary = crate::explain::ablation::run(config, &a.out, &exe)?;
    // the console gets the table of the final values, the files the rest
    Ok(serde_json::json!({
        "what": "ablation",
        "out": a.out.display().to_string(),
        "runs": summary["runs"],
        "conditions": summary["conditions"].as_array().map(|v| v.iter().map(|c| serde_json::json!({
            "name": c["name"],
            "over_seeds_final": c["over_seeds"]["final"],
            "episodes_final": c["episodes"]["final"],
        })).collect::<Vec<_>>()),
    }))
}
