//! Replay and system identification on logs of simulated robots with planted actuator models: what a
//! roboticist relies on before trusting a fit of their own robots.

use swarmlens::control;
use swarmlens::log::{Recorder, Trajectory};
use swarmlens::registry::{self, ControllerSpec};
use swarmlens::robot::RobotSpec;
use swarmlens::sysid::{self, FitOptions, Params, Replay, ReplayOptions};
use swarmlens::task::Env;
use swarmlens::world::World;

const DATA: &str = "tests/data/sysid";

/// A log of `steps` steps of `world` (with `sets`) under random commands, recorded as `sim` records it.
fn record(world: &str, sets: &[&str], steps: usize) -> Trajectory {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let w = World::load_with(format!("{DATA}/{world}"), &sets).unwrap();
    let seed = w.spec.seed;
    let mut env = Env::new(&w, seed).unwrap();
    let spec = ControllerSpec::parse("random").unwrap();
    let mut ctls = registry::build(&spec, &env, seed, None, None).unwrap();
    let n = env.sim().len();
    let dt = env.sim().physics().dt;
    let mut rec = Recorder::new(
        (0..n).map(|i| format!("r{i}")).collect(),
        env.log_commands(),
    );
    let mut actions = vec![Vec::new(); env.team_names().len()];
    for s in 0..=steps {
        let sim = env.sim();
        let poses: Vec<[f64; 3]> = sim
            .positions()
            .iter()
            .zip(sim.headings())
            .map(|(p, th)| [p[0], p[1], *th])
            .collect();
        rec.poses(s as f64 * dt, poses);
        if s == steps {
            break;
        }
        control::act_all(&mut ctls, &mut env, &mut actions).unwrap();
        let refs: Vec<&[f32]> = actions.iter().map(|v| v.as_slice()).collect();
        env.step(&refs).unwrap();
        for i in 0..n {
            rec.command(i, env.requested_velocity(i));
        }
    }
    rec.finish(world)
}

fn create() -> (String, swarmlens::robot::Robot) {
    let spec = RobotSpec::from_urdf_file("robots/create.urdf").unwrap();
    let robot = spec.resolve("create").unwrap();
    (spec.name, robot)
}

/// `log` fitted at the horizons 1 and 5 s on the Create.
fn fit_short(log: &Trajectory) -> (Replay, sysid::FitReport) {
    let (name, robot) = create();
    let replay = Replay::new(log, &name, robot, None, 0.5).unwrap();
    let opts = FitOptions {
        replay: ReplayOptions {
            horizons: vec![1.0, 5.0],
            ..ReplayOptions::default()
        },
        ..FitOptions::default()
    };
    let fit = sysid::fit(&replay, &opts, |_| ()).unwrap();
    (replay, fit)
}

fn within(what: &str, got: f64, want: f64, rel: f64) {
    assert!(
        (got - want).abs() <= rel * want.abs(),
        "{what}: fitted {got}, planted {want} (more than {}% off)",
        rel * 100.0
    );
}

#[test]
fn replay_with_the_planted_actuator_model_reproduces_the_simulated_log() {
    let log = record("planted.toml", &["dynamics.actuator.noise=off"], 2000);
    let (name, robot) = create();
    let replay = Replay::new(&log, &name, robot, None, 0.5).unwrap();
    assert!(
        (replay.h - 0.05).abs() < 1e-12,
        "the log's step: {}",
        replay.h
    );
    let planted = Params {
        delay_s: 0.15,
        gain: [0.6, 0.7, 1.0],
        bias: [0.0, 0.02 * replay.robot.max_turn_rate, 0.0],
        lag_tau_s: 0.2,
        ..Params::NOMINAL
    };
    let opts = ReplayOptions {
        horizons: vec![1.0, 5.0, 30.0],
        ..ReplayOptions::default()
    };
    let exact = replay.report(&planted, &opts).unwrap();
    let nominal = replay.report(&Params::NOMINAL, &opts).unwrap();
    for (e, n) in exact.horizons.iter().zip(&nominal.horizons) {
        assert!(e.windows > 30, "{} windows at {} s", e.windows, e.seconds);
        // the simulation keeps positions in single precision (robots within 11 m of the origin)
        assert!(
            e.p90_position_error_m < 1e-4 && e.median_heading_error_rad < 1e-6,
            "{} s: error {} m, heading {} rad with the planted model",
            e.seconds,
            e.p90_position_error_m,
            e.median_heading_error_rad
        );
        assert!(
            n.median_position_error_m > 100.0 * e.p90_position_error_m.max(1e-6),
            "{} s: the nominal model's error {} m is not far above the planted one's",
            e.seconds,
            n.median_position_error_m
        );
    }
}

#[test]
fn sysid_recovers_planted_delay_gains_bias_lag_and_noise() {
    let log = record("planted.toml", &[], 12000);
    let (replay, fit) = fit_short(&log);
    let turn = replay.robot.max_turn_rate;
    let p = fit.params;
    assert_eq!(fit.chosen, "delay+gain+lag+bias", "{fit:#?}");
    assert!(
        (p.delay_s - 0.15).abs() <= replay.h + 1e-9,
        "delay {} s, planted 0.15 s",
        p.delay_s
    );
    within("gain v", p.gain[0], 0.6, 0.05);
    within("gain omega", p.gain[1], 0.7, 0.05);
    within("bias omega (rad/s)", p.bias[1], 0.02 * turn, 0.05);
    within("lag tau (s)", p.lag_tau_s, 0.2, 0.05);
    within(
        "noise v (m/s)",
        p.noise_std[0],
        0.02 * replay.robot.max_speed,
        0.05,
    );
    within("noise omega (rad/s)", p.noise_std[1], 0.03 * turn, 0.05);
}

#[test]
fn sysid_finds_planted_zeros_where_only_gains_were_planted() {
    let log = record("planted_zeros.toml", &[], 6000);
    let (replay, fit) = fit_short(&log);
    let p = fit.params;
    assert!(
        p.delay_s.abs() < 1e-12,
        "delay {} s, planted none",
        p.delay_s
    );
    assert!(p.lag_tau_s < 0.01, "lag {} s, planted none", p.lag_tau_s);
    assert!(
        p.bias[1].abs() < 0.01,
        "bias {} rad/s, planted none",
        p.bias[1]
    );
    within("gain v", p.gain[0], 0.8, 0.05);
    within("gain omega", p.gain[1], 0.9, 0.05);
    assert!(
        p.noise_std[0] < 0.01 && p.noise_std[1] < 0.01,
        "noise {:?}, planted none",
        p.noise_std
    );
    // the fitted model's entries put into the world's step reproduce the planted ones
    let lines = p.world_lines(&replay.robot, 0.05).unwrap();
    assert!(lines.contains("kind = \"gain\""), "{lines}");
    assert!(
        !lines.contains("delay") && !lines.contains("lag"),
        "{lines}"
    );
}

fn swarmlens(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_swarmlens"))
        .args(args)
        .output()
        .unwrap()
}

fn json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn a_log_written_by_sim_is_fitted_by_sysid_and_replayed_with_the_fit() {
    let dir = tempfile::tempdir().unwrap();
    let d = |p: &str| dir.path().join(p).display().to_string();
    let out = swarmlens(&[
        "sim",
        "--world",
        &format!("{DATA}/planted.toml"),
        "--set",
        "dynamics.actuator.noise=off",
        "--controller",
        "random",
        "--steps",
        "2400",
        "--out",
        &d("sim"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let log = std::fs::read_to_string(d("sim/log.csv")).unwrap();
    let header = log.lines().find(|l| !l.starts_with('#')).unwrap();
    assert_eq!(header, "t,id,x,y,theta,v,omega");
    assert_eq!(
        log.lines().filter(|l| !l.starts_with('#')).count(),
        1 + 3 * 2401
    );
    let out = swarmlens(&[
        "sysid",
        "--log",
        &d("sim/log.csv"),
        "--robot",
        "robots/create.urdf",
        "--horizons",
        "1,5",
        "--out",
        &d("fit"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let fit = json(&dir.path().join("fit/fit.json"));
    let delay = fit["params"]["delay_s"].as_f64().unwrap();
    assert!(
        (delay - 0.15).abs() < 0.051,
        "delay {delay} s, planted 0.15 s"
    );
    let lines = std::fs::read_to_string(d("fit/actuator.toml")).unwrap();
    assert!(lines.contains("[[dynamics.actuator]]") && lines.contains("kind = \"lag\""));
    let out = swarmlens(&[
        "replay",
        "--log",
        &d("sim/log.csv"),
        "--robot",
        "robots/create.urdf",
        "--params",
        &d("fit/fit.json"),
        "--out",
        &d("replay"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = json(&dir.path().join("replay/replay.json"));
    let horizons = r["horizons"].as_array().unwrap();
    let seconds: Vec<f64> = horizons
        .iter()
        .map(|h| h["seconds"].as_f64().unwrap())
        .collect();
    assert_eq!(seconds, [1.0, 5.0, 30.0]);
    for h in horizons {
        for key in [
            "windows",
            "median_position_error_m",
            "p90_position_error_m",
            "median_heading_error_rad",
        ] {
            assert!(h[key].as_f64().is_some(), "{key} missing: {h}");
        }
        let e = h["median_position_error_m"].as_f64().unwrap();
        assert!(
            e < 0.01,
            "the fitted model's error {e} m at {} s",
            h["seconds"]
        );
    }
    assert!(dir.path().join("replay/paths.png").is_file());
}

#[test]
fn a_malformed_log_fails_replay_with_exit_2_naming_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(
        &bad,
        "t,id,x,y,theta,v,omega\n0,a,0,0,0,0,0\n0.1,a,NaN,0,0,0,0\n",
    )
    .unwrap();
    let out = swarmlens(&[
        "replay",
        "--log",
        bad.to_str().unwrap(),
        "--robot",
        "robots/create.urdf",
        "--out",
        dir.path().join("out").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.csv:3") && err.contains('x'), "{err}");
    let out = swarmlens(&[
        "replay",
        "--log",
        "tests/data/sysid/planted.toml",
        "--robot",
        "robots/prey.urdf",
        "--out",
        dir.path().join("out").to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
