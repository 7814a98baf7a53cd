//! Pseudo-realities and domain randomisation: the sensor models of `[[dynamics.sensor]]` (noise changes
//! observations and repeats with the seed, bias is constant within an episode and redrawn across
//! episodes, dropout makes a dropped neighbour look absent, no entry leaves the observations bit for
//! bit), the perturbation keys' world edits (nominal values change nothing), `robustness` (a zero-width
//! perturbation at the nominal values drops no metric, the same seed gives the same numbers, bad
//! `--perturb` values are refused naming the flag), and a training config's `[[randomise]]` list (a
//! different world every episode, the same for the same seed).
mod common;

use swarmlens::dynamics::perturb::{self, Key, PerturbRange, KEYS};
use swarmlens::error::Error;
use swarmlens::eval::robustness::{robustness, RobustnessOptions};
use swarmlens::eval::EvalOptions;
use swarmlens::policy::model::Model;
use swarmlens::task::Env;
use swarmlens::train::Trainer;
use swarmlens::world::World;

const SEED: u64 = 7;

/// The shipped pursuit world with `sets` (`--set` lines).
fn pursuit(sets: &[&str]) -> World {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    World::load_with(common::root().join("worlds/pursuit_open.toml"), &sets).unwrap()
}

/// Team 0's observations of `env`.
fn obs(env: &mut Env) -> Vec<f32> {
    let mut out = Vec::new();
    env.observe(0, &mut out);
    out
}

/// Step `env` with zero actions.
fn rest(env: &mut Env) {
    let acts: Vec<Vec<f32>> = (0..env.team_names().len())
        .map(|t| vec![0.0; env.action_layout(t).len() * env.members(t).len()])
        .collect();
    let refs: Vec<&[f32]> = acts.iter().map(|a| a.as_slice()).collect();
    env.step(&refs).unwrap();
}

#[test]
fn no_sensor_entry_leaves_observations_bit_for_bit() {
    // the controllers' observations are the observation function's (the probes' path), unchanged
    let mut env = Env::new(&pursuit(&[]), SEED).unwrap();
    rest(&mut env);
    let got = obs(&mut env);
    let d = env.obs_len();
    let mut scratch = Default::default();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    let scene = env.scene();
    for (row, &i) in env.members(0).iter().enumerate() {
        let mut want = vec![0.0f32; d];
        env.observe_with(
            &scene,
            &scene.view.observer(i),
            &mut rng,
            &mut scratch,
            &mut want,
        );
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&got[row * d..(row + 1) * d]), bits(&want));
    }
}

/// Every team's observations of `env`, one after the other.
fn all_obs(env: &mut Env) -> Vec<f32> {
    let mut all = Vec::new();
    for t in 0..env.team_names().len() {
        let mut out = Vec::new();
        env.observe(t, &mut out);
        all.extend(out);
    }
    all
}

#[test]
fn sensor_noise_changes_observations_and_repeats_with_the_seed() {
    let plain = all_obs(&mut Env::new(&pursuit(&[]), SEED).unwrap());
    let noisy_world = pursuit(&["dynamics.sensor.noise.std=0.05"]);
    let noisy = all_obs(&mut Env::new(&noisy_world, SEED).unwrap());
    let again = all_obs(&mut Env::new(&noisy_world, SEED).unwrap());
    let other = all_obs(&mut Env::new(&noisy_world, SEED + 1).unwrap());
    assert_eq!(noisy, again, "the same seed draws the same noise");
    let changed = plain.iter().zip(&noisy).filter(|(a, b)| a != b).count();
    assert!(
        changed > plain.len() * 9 / 10,
        "noise on every slot: {changed} of {}",
        plain.len()
    );
    let diff: Vec<f64> = plain
        .iter()
        .zip(&noisy)
        .map(|(a, b)| (b - a) as f64)
        .collect();
    let sd = (diff.iter().map(|x| x * x).sum::<f64>() / diff.len() as f64).sqrt();
    assert!(
        (sd - 0.05).abs() < 0.005,
        "the noise's standard deviation: {sd}"
    );
    assert_ne!(noisy, other, "another seed draws other noise");
}

#[test]
fn obs_bias_is_constant_within_an_episode_and_redrawn_across_episodes() {
    let mut plain = Env::new(&pursuit(&[]), SEED).unwrap();
    let mut biased = Env::new(&pursuit(&["dynamics.sensor.bias.std=0.1"]), SEED).unwrap();
    let offset = |p: &mut Env, b: &mut Env| -> Vec<f32> {
        obs(b).iter().zip(obs(p)).map(|(x, y)| x - y).collect()
    };
    let first = offset(&mut plain, &mut biased);
    assert!(first.iter().any(|x| x.abs() > 0.01));
    for _ in 0..5 {
        rest(&mut plain);
        rest(&mut biased);
        let now = offset(&mut plain, &mut biased);
        for (a, b) in first.iter().zip(&now) {
            assert!(
                (a - b).abs() < 1e-4,
                "the bias stays within an episode: {a} vs {b}"
            );
        }
    }
    plain.reset(SEED + 1).unwrap();
    biased.reset(SEED + 1).unwrap();
    let next = offset(&mut plain, &mut biased);
    let same = first
        .iter()
        .zip(&next)
        .filter(|(a, b)| (*a - *b).abs() < 1e-4)
        .count();
    assert!(
        same < first.len() / 10,
        "redrawn at the reset: {same} of {} kept",
        first.len()
    );
    biased.reset(SEED).unwrap();
    plain.reset(SEED).unwrap();
    assert_eq!(
        offset(&mut plain, &mut biased),
        first,
        "the episode's seed fixes the bias"
    );
}

#[test]
fn neighbour_dropout_makes_a_dropped_neighbour_look_absent() {
    let world = pursuit(&[]);
    let mut env = Env::new(&world, SEED).unwrap();
    let lists = env.obs_layout(0).neighbour_lists();
    assert_eq!(lists.len(), 2, "pursuit lists predators and prey");
    let plain = obs(&mut env);
    let d = env.obs_len();
    let all = obs(&mut Env::new(&pursuit(&["dynamics.sensor.dropout.p=1.0"]), SEED).unwrap());
    let some = obs(&mut Env::new(&pursuit(&["dynamics.sensor.dropout.p=0.5"]), SEED).unwrap());
    let mut dropped = 0;
    for row in 0..plain.len() / d {
        let (p, a, s) = (
            &plain[row * d..(row + 1) * d],
            &all[row * d..(row + 1) * d],
            &some[row * d..(row + 1) * d],
        );
        assert_eq!(&p[..6], &a[..6], "own state kept");
        assert_eq!(&p[..6], &s[..6]);
        for list in &lists {
            for b in list {
                assert!(
                    a[b.clone()].iter().all(|&x| x == 0.0),
                    "p = 1: every neighbour absent"
                );
            }
            // p = 0.5: the seen neighbours are the plain ones in their order, moved up, zeros after
            let blocks = |o: &[f32]| -> Vec<Vec<f32>> {
                list.iter()
                    .map(|b| o[b.clone()].to_vec())
                    .filter(|v| v.iter().any(|&x| x != 0.0))
                    .collect()
            };
            let (seen, had) = (blocks(s), blocks(p));
            let mut it = had.iter();
            for b in &seen {
                assert!(
                    it.any(|h| h == b),
                    "a seen neighbour is a plain one, in order"
                );
            }
            for (k, b) in list.iter().enumerate() {
                if k >= seen.len() {
                    assert!(
                        s[b.clone()].iter().all(|&x| x == 0.0),
                        "absent ones pad the end"
                    );
                }
            }
            dropped += had.len() - seen.len();
        }
    }
    assert!(dropped > 0, "p = 0.5 drops some neighbours");
}

#[test]
fn nominal_perturbations_leave_the_world_as_it_is() {
    let world = pursuit(&[]);
    let nominal: Vec<(Key, f64)> = KEYS.iter().map(|&k| (k, k.nominal(&world))).collect();
    assert_eq!(perturb::apply(&world, &nominal).unwrap(), world);
    let heavy = perturb::apply(&world, &[(Key::Mass, 1.5), (Key::ActionDelay, 2.4)]).unwrap();
    for (a, b) in heavy.populations.iter().zip(&world.populations) {
        assert_eq!(a.robot.mass, 1.5 * b.robot.mass);
    }
    assert_eq!(Key::ActionDelay.nominal(&heavy), 2.0, "delay steps rounded");
    let bad = perturb::apply(&world, &[(Key::Dt, 100.0)]).unwrap_err();
    assert!(bad.to_string().contains("dt"), "{bad}");
}

#[test]
fn perturb_flag_errors_name_the_flag_and_the_known_keys() {
    let flag = |s: &str| match PerturbRange::parse(s) {
        Err(Error::Flag { flag, message }) => {
            assert_eq!(flag, "--perturb");
            message
        }
        other => panic!("{s}: expected a --perturb error, got {other:?}"),
    };
    assert!(flag("mass").contains("KEY=LO:HI"));
    let unknown = flag("weight=1:2");
    for k in KEYS {
        assert!(unknown.contains(k.name()), "{unknown}");
    }
    assert!(flag("mass=1.2:0.8").contains("above"));
    assert!(flag("mass=a:2").contains("not a number"));
    assert!(flag("neighbour_dropout=0:1.5").contains("[0, 1]"));
    let ok = PerturbRange::parse("dt=0.9:1.1").unwrap();
    assert_eq!((ok.key, ok.range), (Key::Dt, [0.9, 1.1]));
}

/// A small robustness run of the shipped pursuit model.
fn study(perturb: &[&str], seed: u64) -> swarmlens::eval::robustness::Robustness {
    let dir = common::root().join("models/pursuit_open");
    let model = Model::load(&dir).unwrap();
    let d = swarmlens::policy::deploy::load_world(Some(&model), None, &[], false).unwrap();
    let mut eval = EvalOptions::new(&d.path);
    eval.model = Some(dir);
    eval.episodes = 2;
    eval.seed = seed;
    eval.steps = Some(15);
    let o = RobustnessOptions {
        eval,
        perturb: perturb
            .iter()
            .map(|s| PerturbRange::parse(s).unwrap())
            .collect(),
        samples: 2,
        sweep_points: 2,
    };
    robustness(&d.world, &model, &o).unwrap()
}

#[test]
fn zero_width_perturbation_at_nominal_gives_zero_drop() {
    let r = study(&["mass=1:1", "obs_noise=0:0", "action_delay=0:0"], 1000);
    for m in &r.metrics {
        assert_eq!(m.drop.mean, Some(0.0), "{}: {:?}", m.metric, m.drop);
        assert_eq!(m.defined, 2);
    }
    for s in &r.samples {
        for (name, x) in &s.metrics {
            assert_eq!(x.drop, Some(0.0), "{name}");
        }
    }
    for s in &r.sweeps {
        for m in &s.metrics {
            assert!(
                m.drop.iter().all(|d| d.mean == Some(0.0)),
                "{} {}",
                s.key,
                m.metric
            );
        }
    }
}

#[test]
fn robustness_repeats_with_the_seed() {
    let a = study(&["mass=0.5:1.5", "obs_noise=0:0.2"], 1000);
    let b = study(&["mass=0.5:1.5", "obs_noise=0:0.2"], 1000);
    assert_eq!(a, b);
    assert_ne!(a.samples[0].values, a.samples[1].values);
    assert!(a
        .metrics
        .iter()
        .any(|m| m.drop.mean.is_some_and(|d| d != 0.0)));
}

/// A tiny training config of the shipped pursuit world in `dir`, with `extra` appended.
fn config(dir: &std::path::Path, extra: &str) -> std::path::PathBuf {
    let world = common::root().join("worlds/pursuit_open.toml");
    let text = format!(
        "world = {world:?}\nseed = 3\nepisodes = 2\nepisode_steps = 3\nn_envs = 2\nthreads = 1\n\
         batch_size = 8\nbuffer_size = 1000\nwarmup = 100000\nupdates_per_episode = 1\n\
         checkpoint_every = 10\n[net]\nhidden = [8]\nactivation = \"relu\"\n\
         [learn]\nlr_actor = 1e-4\nlr_critic = 1e-3\ngamma = 0.95\ntau = 0.01\ngrad_clip = 0.5\n\
         [explore]\nnoise = 0.1\nrandom_start = 0.1\nrandom_end = 0.05\ndecay_episodes = 10\n{extra}"
    );
    let path = dir.join("train.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn randomise_draws_another_world_every_episode_reproducibly() {
    let tmp = common::tempdir();
    let path = config(
        tmp.path(),
        "[[randomise]]\nkey = \"mass\"\nrange = [0.5, 1.5]\n\
         [[randomise]]\nkey = \"obs_noise\"\nrange = [0.0, 0.1]\n",
    );
    let mut t = Trainer::new(&path).unwrap();
    let mass = |t: &Trainer, k: u64, e: usize| {
        let (w, values) = t.episode_world(k, e).unwrap().unwrap();
        assert_eq!(values[0].0, Key::Mass);
        (w.populations[0].robot.mass, values)
    };
    let nominal = t.world.populations[0].robot.mass;
    let (m0, v0) = mass(&t, 0, 0);
    let (m1, _) = mass(&t, 1, 0);
    let (m0e1, _) = mass(&t, 0, 1);
    assert_ne!(m0, m1, "another episode, another mass");
    assert_ne!(m0, m0e1, "another environment, another mass");
    assert_eq!(m0, nominal * v0[0].1);
    let again = Trainer::new(&path).unwrap();
    assert_eq!(
        mass(&again, 0, 0),
        mass(&t, 0, 0),
        "the training seed fixes the draws"
    );
    // the episodes run in the drawn worlds
    t.episode().unwrap();
    t.episode().unwrap();

    let plain = Trainer::new(&config(tmp.path(), "")).unwrap();
    assert!(plain.episode_world(0, 0).unwrap().is_none());
    let bad = Trainer::new(&config(
        tmp.path(),
        "[[randomise]]\nkey = \"weight\"\nrange = [0.5, 1.5]\n",
    ));
    let msg = bad.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(msg.contains("mass") && msg.contains("weight"), "{msg}");
}
