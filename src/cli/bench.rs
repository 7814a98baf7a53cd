//! `swarmlens bench`: throughput figures, one JSON line per measurement.
//!
//! `--what sim`: the shipped world files run unchanged with the random controller (bodies never sleep), one
//! environment on one thread, and a batch of environments on every core.

use crate::control::Random;
use crate::error::{Error, Result};
use crate::sim::random_actions;
use crate::sim::Sim;
use crate::task::Env;
use crate::world::World;
use clap::Args;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `swarmlens bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// World files (default: every shipped world in `worlds/`).
    #[arg(long)]
    pub world: Vec<PathBuf>,
    /// Override a setting of every world measured, `KEY=VALUE` (repeatable, as `swarmlens sim --set`;
    /// e.g. `task.shield_range=1.01` to time the safety shield).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Steps per environment.
    #[arg(long, default_value_t = 2000)]
    pub steps: u64,
    /// What to measure: sim (the bare simulation) or env (with observations and rewards).
    #[arg(long, default_value = "sim")]
    pub what: String,
    /// Threads for the batched measurement (default: every core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Environments per thread in the batched measurement.
    #[arg(long, default_value_t = 4)]
    pub envs_per_thread: usize,
    /// SHAP: the stored reference to measure against (default: `tests/data/shap_reference`).
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// SHAP: instead of measuring, record new rows with the shipped pursuit model and write a new
    /// reference into this directory (once per model; minutes).
    #[arg(long)]
    pub write_reference: Option<PathBuf>,
    /// SHAP with `--write-reference`: antithetic permutation pairs per background row and explained row.
    #[arg(long, default_value_t = 500)]
    pub reference_pairs: usize,
    /// SHAP with `--write-reference`: explained rows.
    #[arg(long, default_value_t = 32)]
    pub reference_rows: usize,
}

/// The shipped world files (`worlds/*.toml`), from the current directory or the source tree.
pub fn shipped_worlds() -> Result<Vec<PathBuf>> {
    let dir = if Path::new("worlds").is_dir() {
        PathBuf::from("worlds")
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("worlds")
    };
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| Error::io(&dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    Ok(v)
}

/// Run `swarmlens bench`.
pub fn run(a: &BenchArgs) -> Result<()> {
    for (name, v) in [
        ("steps", a.steps as usize),
        ("threads", a.threads.unwrap_or(1)),
        ("envs_per_thread", a.envs_per_thread),
    ] {
        if v == 0 {
            return Err(Error::input(
                format!("--{}", name.replace('_', "-")),
                "command line",
                name,
                "must be > 0",
            ));
        }
    }
    let worlds = if a.world.is_empty() {
        shipped_worlds()?
    } else {
        a.world.clone()
    };
    let threads = a.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let what = a.what.as_str();
    if what == "train" {
        return bench_train(a);
    }
    if what == "arm" || what == "critic-arm" {
        return bench_arm(what, &a.set);
    }
    if what == "shap" {
        return bench_shap(a);
    }
    if what == "controllers" {
        let root = if Path::new("worlds").is_dir() {
            PathBuf::new()
        } else {
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        };
        // the pursuit baselines and the assembly rule, each in its world, unless --world names one
        let paths = if a.world.is_empty() {
            vec![
                root.join("worlds/pursuit_open.toml"),
                root.join("worlds/star_assembly.toml"),
            ]
        } else {
            a.world.clone()
        };
        for path in paths {
            let w = World::load_with(&path, &a.set)?;
            for (name, ns) in crate::baseline::bench_controllers(&w, a.steps)? {
                println!(
                    "{}",
                    serde_json::json!({"what": "controllers", "world": path.display().to_string(), "world_hash": w.hash, "controller": name, "ns_per_agent_step": ns})
                );
            }
        }
        return Ok(());
    }
    if !matches!(what, "sim" | "env") {
        return Err(Error::input(
            "--what",
            "command line",
            "what",
            format!("unknown measurement {what:?} (known: sim, env, train, arm, critic-arm, controllers, shap)"),
        ));
    }
    for w in &worlds {
        let world = World::load_with(w, &a.set)?;
        for (t, envs) in [(1, 1), (threads, threads * a.envs_per_thread.max(1))] {
            let (rate, worst) = match what {
                "sim" => bench_sim(&world, a.steps, t, envs)?,
                _ => bench_env(&world, a.steps, t, envs)?,
            };
            println!(
                "{}",
                serde_json::json!({
                    "what": what,
                    "world": w.display().to_string(),
                    "world_hash": world.hash,
                    "set": a.set,
                    "agents": world.agent_count(),
                    "threads": t,
                    "envs": envs,
                    "steps": a.steps,
                    "agent_steps_per_s": rate,
                    "worst_overlap": worst,
                })
            );
        }
    }
    Ok(())
}

/// Run `f(index, item)` over `items` split into `threads` chunks on scoped threads; the maximum of the
/// results.
fn par_max<T: Send>(
    items: &mut [T],
    threads: usize,
    f: impl Fn(usize, &mut T) -> Result<f64> + Sync,
) -> Result<f64> {
    let chunk = items.len().div_ceil(threads.max(1)).max(1);
    let f = &f;
    std::thread::scope(|s| {
        let handles: Vec<_> = items
            .chunks_mut(chunk)
            .enumerate()
            .map(|(k, part)| {
                s.spawn(move || -> Result<f64> {
                    let mut m: f64 = 0.0;
                    for (e, item) in part.iter_mut().enumerate() {
                        m = m.max(f(k * chunk + e, item)?);
                    }
                    Ok(m)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(Error::Invalid("bench thread panicked".into())))
            })
            .try_fold(0.0f64, |m, r| r.map(|w| m.max(w)))
    })
}

/// Agent-steps per second and the worst overlap: the bare simulation (random actions, no observations).
pub fn bench_sim(world: &World, steps: u64, threads: usize, envs: usize) -> Result<(f64, f64)> {
    let mut sims = (0..envs)
        .map(|e| Sim::new(world, world.spec.seed + e as u64))
        .collect::<Result<Vec<_>>>()?;
    let start = Instant::now();
    let worst = par_max(&mut sims, threads, |e, sim| {
        let mut rng = ChaCha8Rng::seed_from_u64(e as u64);
        let mut act = vec![[0.0; 2]; sim.len()];
        let mut worst: f64 = 0.0;
        for _ in 0..steps {
            random_actions(&mut rng, &mut act);
            worst = worst.max(sim.step(&act)?.worst_overlap);
        }
        Ok(worst)
    })?;
    let agent_steps = (envs * world.agent_count()) as f64 * steps as f64;
    Ok((agent_steps / start.elapsed().as_secs_f64(), worst))
}

/// Agent-steps per second and the worst overlap: the task environment with every team's observations and
/// rewards (random actions), episodes reset when done.
pub fn bench_env(world: &World, steps: u64, threads: usize, envs: usize) -> Result<(f64, f64)> {
    let mut all = (0..envs)
        .map(|e| Env::new(world, world.spec.seed + e as u64))
        .collect::<Result<Vec<_>>>()?;
    let start = Instant::now();
    let worst = par_max(&mut all, threads, |e, env| {
        let mut ctl = Random::new(e as u64, 0);
        let teams = env.team_names().len();
        let mut obs = Vec::new();
        let mut acts: Vec<Vec<f32>> = (0..teams)
            .map(|t| vec![0.0; 2 * env.members(t).len()])
            .collect();
        let mut worst: f64 = 0.0;
        for _ in 0..steps {
            for (t, a) in acts.iter_mut().enumerate() {
                env.observe(t, &mut obs);
                ctl.fill(a);
            }
            let refs: Vec<&[f32]> = acts.iter().map(|v| v.as_slice()).collect();
            let info = env.step(&refs)?;
            worst = worst.max(info.contacts.worst_overlap);
            if info.done {
                env.reset(e as u64 + env.sim().step_count())?;
            }
        }
        Ok(worst)
    })?;
    let agent_steps = (envs * world.agent_count()) as f64 * steps as f64;
    Ok((agent_steps / start.elapsed().as_secs_f64(), worst))
}

/// Training throughput of every shipped config (`models/*/train.toml`): environment steps per second of the
/// exploring rollouts (all environments of the batch) and gradient updates per second (one team).
fn bench_train(a: &BenchArgs) -> Result<()> {
    let dir = if Path::new("models").is_dir() {
        PathBuf::from("models")
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("models")
    };
    let mut configs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| Error::io(&dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path().join("train.toml")))
        .filter(|p| p.exists())
        .collect();
    configs.sort();
    for c in configs {
        let mut tr = crate::train::Trainer::new(&c)?;
        let updates = tr.cfg.updates_per_episode;
        tr.cfg.updates_per_episode = 0;
        let start = Instant::now();
        tr.episode()?;
        let secs = start.elapsed().as_secs_f64();
        let env_steps = tr.counters.env_steps as f64 * tr.cfg.n_envs as f64;
        let agents = tr.world.agent_count() as f64;
        // enough transitions for the updates: one more rollout where the first is too short
        while !tr.learn(0)?.1 && tr.counters.episode < 20 {
            tr.episode()?;
        }
        let n = a.steps.clamp(1, updates.max(1) as u64 * 2) as usize;
        let start = Instant::now();
        let (_, did) = tr.learn(n)?;
        let usecs = start.elapsed().as_secs_f64();
        let teams = tr.learners.iter().filter(|l| l.is_some()).count().max(1) as f64;
        println!(
            "{}",
            serde_json::json!({
                "what": "train",
                "config": c.display().to_string(),
                "world_hash": tr.world.hash,
                "threads": tr.cfg.threads,
                "n_envs": tr.cfg.n_envs,
                "env_steps_per_s": env_steps / secs,
                "agent_steps_per_s": env_steps * agents / secs,
                "updates_per_s": if did { n as f64 * teams / usecs } else { f64::NAN },
                "batch_size": tr.cfg.batch_size,
                "hidden": tr.cfg.net.hidden,
            })
        );
    }
    Ok(())
}

/// Time a 200 x 200 ARM (probe observations and the batched forward pass): `arm` is the prey's a_R in the
/// 53-robot pursuit world with `models/pursuit_open`, `critic-arm` the critic in the 30-robot star world with
/// `models/assembly`, each at step 80 of a policy run.
fn bench_arm(what: &str, sets: &[String]) -> Result<()> {
    use crate::explain::arm::{arm, ArmOutput, ArmSpec};
    use crate::explain::probe::ProbeState;
    let root = if Path::new("models").is_dir() {
        PathBuf::new()
    } else {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    };
    let (world, model, team, output) = if what == "arm" {
        (
            "worlds/pursuit_open.toml",
            "models/pursuit_open",
            "prey",
            ArmOutput::Channel(0),
        )
    } else {
        (
            "worlds/star_assembly.toml",
            "models/assembly",
            "robot",
            ArmOutput::Critic,
        )
    };
    let w = World::load_with(root.join(world), sets)?;
    let m = crate::policy::model::Model::load(root.join(model))?;
    let mut env = Env::new(&w, 1)?;
    let spec = crate::control::ControllerSpec::parse("policy")?;
    let mut ctls = crate::control::build(&spec, &env, 1, Some(&m), None)?;
    let mut acts = vec![Vec::new(); w.teams.len()];
    for _ in 0..80 {
        crate::control::act_all(&mut ctls, &mut env, &mut acts)?;
        let refs: Vec<&[f32]> = acts.iter().map(|v| v.as_slice()).collect();
        env.step(&refs)?;
    }
    let t = w
        .team_index(team)
        .ok_or_else(|| Error::Invalid(format!("no team {team}")))?;
    let policy = m.for_team(&env, t)?;
    let snap = env.snapshot();
    let spec = ArmSpec {
        grid: (200, 200),
        extent: None,
        team: t,
        output,
        state: ProbeState::default(),
        seed: 1,
    };
    arm(&env, &snap, &policy, &spec)?;
    let reps = 5;
    let start = Instant::now();
    for _ in 0..reps {
        arm(&env, &snap, &policy, &spec)?;
    }
    let ms = start.elapsed().as_secs_f64() * 1000.0 / reps as f64;
    // the two parts on their own: the probes' observations and the batched forward pass
    let ghost = crate::explain::probe::GhostWorld::new(&env, &snap, t)?;
    let hw = env.sim().arena().half_width();
    let grid = crate::explain::arm::Map {
        values: Vec::new(),
        nx: 200,
        ny: 200,
        extent: [-hw, hw, -hw, hw],
    };
    let start = Instant::now();
    let mut obs = Vec::new();
    for _ in 0..reps {
        obs = crate::explain::arm::probe_observations(&env, &ghost, &grid, &spec);
    }
    let obs_ms = start.elapsed().as_secs_f64() * 1000.0 / reps as f64;
    let start = Instant::now();
    for _ in 0..reps {
        match output {
            ArmOutput::Channel(_) => policy.act(&obs, 200 * 200)?,
            ArmOutput::Critic => policy.value(&obs, 200 * 200)?,
        };
    }
    let forward_ms = start.elapsed().as_secs_f64() * 1000.0 / reps as f64;
    println!(
        "{}",
        serde_json::json!({"what": what, "world": world, "world_hash": w.hash, "model": model, "grid": [200, 200], "threads": rayon::current_num_threads(), "ms_per_map": ms, "observations_ms": obs_ms, "forward_ms": forward_ms})
    );
    Ok(())
}

/// SHAP on the shipped pursuit prey actor against the stored reference (`--reference DIR`, default
/// `tests/data/shap_reference`: 100 background rows and 32 explained rows recorded under the model, their
/// values from 500 antithetic pairs per background row): every estimator's seconds per row and its error,
/// one JSON line each. The reference is checked against the model first (SHA-256 of the actor file and
/// the outputs on the stored rows); a stale one is an error that gives the command to remake it.
/// `--write-reference DIR` remakes it instead.
fn bench_shap(a: &BenchArgs) -> Result<()> {
    use crate::explain::shap::{
        bench, default_cases, make_reference, reference_model, Explainer, ReferenceSpec,
        StoredReference,
    };
    let root = if Path::new("models").is_dir() {
        PathBuf::new()
    } else {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    };
    if let Some(dir) = &a.write_reference {
        let spec = ReferenceSpec {
            pairs: a.reference_pairs,
            rows: a.reference_rows,
            ..ReferenceSpec::default()
        };
        let command = format!(
            "swarmlens bench --what shap --write-reference {} --reference-pairs {} --reference-rows {}",
            dir.display(),
            spec.pairs,
            spec.rows
        );
        let stored = make_reference(&root, &spec, command)?;
        stored.save(dir)?;
        println!(
            "{}",
            serde_json::json!({"what": "shap-reference", "dir": dir.display().to_string(), "meta": stored.meta, "rows": stored.attribution.rows, "rms_value": stored.attribution.rms(), "rms_std_err": stored.attribution.rms_std_err()})
        );
        return Ok(());
    }
    let dir = a
        .reference
        .clone()
        .unwrap_or_else(|| root.join("tests/data/shap_reference"));
    let stored = StoredReference::load(&dir)?;
    let policy = reference_model(&root, &dir, &stored)?;
    let names = policy.obs_layout.names();
    let ex = Explainer::new(&policy.actor, &stored.background)?.with_feature_names(names)?;
    let d = stored.background.inputs();
    for r in bench(&ex, &stored.rows, &stored.attribution, &default_cases(d))? {
        println!(
            "{}",
            serde_json::json!({"what": "shap", "model": stored.meta.model, "actor_sha256": stored.meta.actor_sha256, "team": stored.meta.team, "reference": dir.display().to_string(), "reference_pairs_per_background_row": stored.meta.pairs_per_background_row, "result": r})
        );
    }
    Ok(())
}
