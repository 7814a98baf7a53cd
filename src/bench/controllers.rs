//! `--what controllers`: controller cost per agent-step, next to the physics.
//!
//! Every team of the world is driven by the controller measured (for the pursuit worlds: 50 prey and 3
//! predators), one environment on one thread; only the controllers' `act` calls are timed, and `env.step`
//! separately, so the two can be compared directly. Episodes restart when done.

use super::{record, root, BenchOptions};
use crate::baseline::capt::{Capt, CaptParams};
use crate::baseline::meanshift::{LloydTerm, MeanShift, MeanShiftParams, MeanShiftTerm};
use crate::control::{act_all, Controller};
use crate::error::Result;
use crate::registry::builtin;
use crate::task::Env;
use crate::world::World;
use serde::Serialize;
use std::time::{Duration, Instant};

/// One record of `controllers`: one controller in one world.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerRecord {
    /// Always `controllers`.
    pub what: &'static str,
    /// The world file as given.
    pub world: String,
    /// Its SHA-256.
    pub world_hash: String,
    /// The controller's name (see [`bench_controllers`]), or `env.step`.
    pub controller: String,
    /// Nanoseconds per agent-step.
    pub ns_per_agent_step: f64,
}

/// Measure [`bench_controllers`] on every world of `opts` (default: the pursuit baselines and the
/// assembly rules, each in its shipped world: `worlds/pursuit_open.toml`, `worlds/star_assembly.toml`),
/// `opts.steps` steps each.
pub fn run(opts: &BenchOptions, emit: &mut dyn FnMut(serde_json::Value)) -> Result<()> {
    let paths = if opts.worlds.is_empty() {
        let root = root("worlds");
        vec![
            root.join("worlds/pursuit_open.toml"),
            root.join("worlds/star_assembly.toml"),
        ]
    } else {
        opts.worlds.clone()
    };
    for path in paths {
        let w = World::load_with(&path, &opts.set)?;
        for (name, ns) in bench_controllers(&w, opts.steps)? {
            emit(record(&ControllerRecord {
                what: "controllers",
                world: path.display().to_string(),
                world_hash: w.hash.clone(),
                controller: name,
                ns_per_agent_step: ns,
            })?);
        }
    }
    Ok(())
}

/// Nanoseconds per agent-step of each controller on `world` over `steps` steps: `zero`, `random`, and with
/// default parameters `vicsek`, `reynolds`, `couzin`, or in an assembly world `meanshift`,
/// `meanshift+lloyd` (the Lloyd term on, gain 2), `capt` and `d-capt` (its decentralised form, goals
/// exchanged within the task's `r_sense`); then `env.step` (physics, contacts and rewards; no
/// observations) as the last entry. `capt` and `d-capt` plan at the first step of each episode (packing
/// search, and for `capt` the assignment), so their figures are that plan spread over the episode's steps
/// plus the tracking, and for `d-capt` the goal exchanges.
pub fn bench_controllers(world: &World, steps: u64) -> Result<Vec<(String, f64)>> {
    let r_sense = match crate::task::TaskSpec::of(world)? {
        Some(crate::task::TaskSpec::Assembly(a)) => Some(a.r_sense),
        _ => None,
    };
    let names: &[&str] = if r_sense.is_some() {
        &[
            "zero",
            "random",
            "meanshift",
            "meanshift+lloyd",
            "capt",
            "d-capt",
        ]
    } else {
        &["zero", "random", "vicsek", "reynolds", "couzin"]
    };
    let seed = world.spec.seed;
    let agents = world.agent_count().max(1) as f64;
    let mut out = Vec::new();
    let mut step_time = Duration::ZERO;
    let mut step_count = 0u64;
    for &name in names {
        let mut env = Env::new(world, seed)?;
        let teams = env.team_names().len();
        let mut ctls: Vec<Box<dyn Controller>> = (0..teams)
            .map(|t| match name {
                "meanshift+lloyd" => Ok(Box::new(MeanShift::new(MeanShiftParams {
                    term: vec![MeanShiftTerm::Lloyd(LloydTerm { gain: 2.0 })],
                    ..MeanShiftParams::default()
                })) as Box<dyn Controller>),
                "d-capt" => Ok(Box::new(Capt::new(CaptParams {
                    swap_range: r_sense.unwrap_or(0.0),
                    ..CaptParams::default()
                })) as Box<dyn Controller>),
                _ => builtin(name, t, seed, None),
            })
            .collect::<Result<_>>()?;
        let mut actions: Vec<Vec<f32>> = vec![Vec::new(); teams];
        let mut act_time = Duration::ZERO;
        for _ in 0..steps {
            let t0 = Instant::now();
            act_all(&mut ctls, &mut env, &mut actions)?;
            act_time += t0.elapsed();
            let refs: Vec<&[f32]> = actions.iter().map(|v| v.as_slice()).collect();
            let t1 = Instant::now();
            let info = env.step(&refs)?;
            step_time += t1.elapsed();
            step_count += 1;
            if info.done {
                env.reset(seed + env.sim().step_count())?;
            }
        }
        out.push((
            name.to_string(),
            act_time.as_secs_f64() * 1e9 / (agents * steps.max(1) as f64),
        ));
    }
    out.push((
        "env.step".to_string(),
        step_time.as_secs_f64() * 1e9 / (agents * step_count.max(1) as f64),
    ));
    Ok(out)
}
