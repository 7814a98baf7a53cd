//! The plain forward pass (`Mlp::forward_rows`: blocked single-threaded GEMMs, trailing zero columns
//! skipped, blocks in parallel) against a plain f64 reference and against candle's graph forward pass (the
//! previous implementation of `forward_rows`), on random networks and on the shipped models; bit for bit the
//! same at any thread count.
mod common;

use candle_core::{Device, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swarmlens::explain::arm::{probe_observations, ArmOutput, ArmSpec, Map};
use swarmlens::explain::probe::{GhostWorld, ProbeState};
use swarmlens::policy::model::Model;
use swarmlens::policy::{Activation, Mlp, MlpSpec, FORWARD_BLOCK};
use swarmlens::task::Env;

/// The network computed in f64 with three nested loops.
fn reference(mlp: &Mlp, x: &[f32], rows: usize) -> Vec<f64> {
    let act = |a: Activation, v: f64| match a {
        Activation::Relu => v.max(0.0),
        Activation::LeakyRelu => {
            if v > 0.0 {
                v
            } else {
                0.01 * v
            }
        }
        Activation::Tanh => v.tanh(),
        Activation::None => v,
    };
    let params: Vec<(Vec<Vec<f32>>, Vec<f32>)> = mlp
        .layers
        .iter()
        .map(|(w, b)| {
            (
                w.as_tensor().to_vec2().unwrap(),
                b.as_tensor().to_vec1().unwrap(),
            )
        })
        .collect();
    let d = mlp.spec.input;
    let mut out = Vec::new();
    for r in 0..rows {
        let mut h: Vec<f64> = x[r * d..(r + 1) * d].iter().map(|&v| v as f64).collect();
        for (k, (w, b)) in params.iter().enumerate() {
            let a = if k + 1 == params.len() {
                mlp.spec.output_activation
            } else {
                mlp.spec.hidden_activation
            };
            h = w
                .iter()
                .zip(b)
                .map(|(wr, &bj)| {
                    let s: f64 = wr.iter().zip(&h).map(|(&wv, &hv)| wv as f64 * hv).sum();
                    act(a, s + bj as f64)
                })
                .collect();
        }
        out.extend(h);
    }
    out
}

/// candle's graph forward pass on the whole batch.
fn candle_forward(mlp: &Mlp, x: &[f32], rows: usize) -> Vec<f32> {
    let t = Tensor::from_slice(x, (rows, mlp.spec.input), &Device::Cpu).unwrap();
    mlp.forward(&t)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap()
}

/// Random rows in [-1, 1], one in three zero past a random column (padding, as in the observations).
fn rows_with_padding(rng: &mut ChaCha8Rng, rows: usize, d: usize) -> Vec<f32> {
    let mut x = Vec::with_capacity(rows * d);
    for _ in 0..rows {
        let used = if rng.random_bool(1.0 / 3.0) {
            rng.random_range(0..=d)
        } else {
            d
        };
        x.extend((0..d).map(|j| {
            if j < used {
                rng.random_range(-1.0f32..1.0)
            } else {
                0.0
            }
        }));
    }
    x
}

fn max_abs_diff(a: &[f32], b: impl IntoIterator<Item = f64>) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, y)| (x as f64 - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_fast_path_agrees_with_a_plain_reference_and_with_candle() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let shapes = [
        (7, vec![5], 3, Activation::Relu, Activation::None),
        (
            54,
            vec![64, 64, 64],
            2,
            Activation::LeakyRelu,
            Activation::Tanh,
        ),
        (
            194,
            vec![180, 180, 180],
            1,
            Activation::LeakyRelu,
            Activation::None,
        ),
        (12, vec![33, 17], 4, Activation::Tanh, Activation::Relu),
        (3, vec![], 2, Activation::None, Activation::Tanh),
    ];
    for (input, hidden, output, h, o) in shapes {
        let spec = MlpSpec {
            input,
            hidden,
            output,
            hidden_activation: h,
            output_activation: o,
        };
        let mlp = Mlp::new(spec.clone(), &mut rng).unwrap();
        for rows in [
            0,
            1,
            2,
            17,
            FORWARD_BLOCK - 1,
            FORWARD_BLOCK,
            FORWARD_BLOCK + 1,
            3 * FORWARD_BLOCK + 5,
        ] {
            let x = rows_with_padding(&mut rng, rows, input);
            let fast = mlp.forward_rows(&x, rows).unwrap();
            assert_eq!(fast.len(), rows * output);
            if rows == 0 {
                continue;
            }
            let e = max_abs_diff(&fast, reference(&mlp, &x, rows));
            assert!(
                e < 1e-5,
                "{spec:?}, {rows} rows: {e} from the f64 reference"
            );
            let c = candle_forward(&mlp, &x, rows);
            let e = max_abs_diff(&fast, c.iter().map(|&v| v as f64));
            assert!(e < 1e-5, "{spec:?}, {rows} rows: {e} from candle's forward");
        }
    }
}

#[test]
fn inputs_in_parts_equal_the_concatenated_rows() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let spec = MlpSpec {
        input: 194,
        hidden: vec![180, 180, 180],
        output: 1,
        hidden_activation: Activation::LeakyRelu,
        output_activation: Activation::None,
    };
    let mlp = Mlp::new(spec, &mut rng).unwrap();
    let rows = 2 * FORWARD_BLOCK + 3;
    let o = rows_with_padding(&mut rng, rows, 192);
    let a: Vec<f32> = (0..2 * rows).map(|_| rng.random_range(-1.0..1.0)).collect();
    let oa: Vec<f32> = (0..rows)
        .flat_map(|r| o[r * 192..(r + 1) * 192].iter().chain(&a[2 * r..2 * r + 2]))
        .copied()
        .collect();
    let parts = mlp
        .forward_rows_concat(&[(&o, 192), (&a, 2)], rows)
        .unwrap();
    let whole = mlp.forward_rows(&oa, rows).unwrap();
    let e = max_abs_diff(&parts, whole.iter().map(|&v| v as f64));
    assert!(e < 1e-5, "parts vs concatenated: {e}");
    // shapes are checked
    assert!(mlp.forward_rows_concat(&[(&o, 192)], rows).is_err());
    assert!(mlp
        .forward_rows_concat(&[(&o, 192), (&a[1..], 2)], rows)
        .is_err());
    assert!(mlp.forward_rows(&oa[1..], rows).is_err());
}

#[test]
fn skipping_zero_columns_changes_no_bit() {
    // the same padded rows in a block of their own (trailing zero columns skipped) and in a block whose
    // last row is dense (no column skipped): the same bits
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let spec = MlpSpec {
        input: 192,
        hidden: vec![180, 180],
        output: 2,
        hidden_activation: Activation::LeakyRelu,
        output_activation: Activation::Tanh,
    };
    let mlp = Mlp::new(spec, &mut rng).unwrap();
    let rows = FORWARD_BLOCK;
    let mut x = Vec::new();
    for _ in 0..rows {
        let used = rng.random_range(4..40);
        x.extend((0..192).map(|j| {
            if j < used {
                rng.random_range(-1.0f32..1.0)
            } else {
                0.0
            }
        }));
    }
    let mut dense = x.clone();
    for v in &mut dense[(rows - 1) * 192..] {
        *v = rng.random_range(-1.0..1.0);
    }
    let a = mlp.forward_rows(&x, rows).unwrap();
    let b = mlp.forward_rows(&dense, rows).unwrap();
    assert_eq!(a[..2 * (rows - 1)], b[..2 * (rows - 1)]);
}

#[test]
fn the_same_bits_at_any_thread_count() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let spec = MlpSpec {
        input: 192,
        hidden: vec![180, 180, 180],
        output: 2,
        hidden_activation: Activation::LeakyRelu,
        output_activation: Activation::Tanh,
    };
    let mlp = Mlp::new(spec, &mut rng).unwrap();
    let rows = 10 * FORWARD_BLOCK + 77;
    let x = rows_with_padding(&mut rng, rows, 192);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| mlp.forward_rows(&x, rows).unwrap())
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
    assert_eq!(one, mlp.forward_rows(&x, rows).unwrap());
}

#[test]
fn the_shipped_models_give_the_previous_values_on_probe_observations() {
    // the critic ARM's inputs: probe observations of the star at step 80 of the shipped policy's run
    let root = common::root();
    let w = swarmlens::world::World::load(root.join("worlds/star_assembly.toml")).unwrap();
    let m = Model::load(root.join("models/assembly")).unwrap();
    let mut env = Env::new(&w, 1).unwrap();
    let spec = swarmlens::registry::ControllerSpec::parse("policy").unwrap();
    let mut ctls = swarmlens::registry::build(&spec, &env, 1, Some(&m), None).unwrap();
    let mut acts = vec![Vec::new(); w.teams.len()];
    for _ in 0..80 {
        swarmlens::control::act_all(&mut ctls, &mut env, &mut acts).unwrap();
        let refs: Vec<&[f32]> = acts.iter().map(|v| v.as_slice()).collect();
        env.step(&refs).unwrap();
    }
    let policy = m.for_team(&env, 0).unwrap();
    let snap = env.snapshot();
    let ghost = GhostWorld::new(&env, &snap, 0).unwrap();
    let hw = env.sim().arena().half_width();
    let map = Map {
        values: Vec::new(),
        nx: 60,
        ny: 60,
        extent: [-hw, hw, -hw, hw],
    };
    let arm = ArmSpec {
        grid: (60, 60),
        extent: None,
        team: 0,
        output: ArmOutput::Critic,
        state: ProbeState::Nearest,
        seed: 1,
    };
    let obs = probe_observations(&env, &ghost, &map, &arm);
    let rows = 3600;
    let d = env.obs_len();
    // the actor
    let a = policy.act(&obs, rows).unwrap();
    let a_ref = candle_forward(&policy.actor, &obs, rows);
    let e = max_abs_diff(&a, a_ref.iter().map(|&v| v as f64));
    assert!(e < 1e-5, "assembly actor: {e}");
    // Q(o, pi(o)) against candle on the concatenated rows
    let q = policy.value(&obs, rows).unwrap();
    let oa: Vec<f32> = (0..rows)
        .flat_map(|r| {
            obs[r * d..(r + 1) * d]
                .iter()
                .chain(&a_ref[2 * r..2 * r + 2])
        })
        .copied()
        .collect();
    let q_ref = candle_forward(&policy.critic, &oa, rows);
    let e = max_abs_diff(&q, q_ref.iter().map(|&v| v as f64));
    assert!(e < 1e-5, "assembly critic: {e}");
    // the pursuit prey actor on random rows of its input width
    let m = Model::load(root.join("models/pursuit_open")).unwrap();
    let prey = m.team("prey").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let x = rows_with_padding(&mut rng, rows, prey.actor.spec.input);
    let e = max_abs_diff(
        &prey.actor.forward_rows(&x, rows).unwrap(),
        candle_forward(&prey.actor, &x, rows)
            .iter()
            .map(|&v| v as f64),
    );
    assert!(e < 1e-5, "pursuit prey actor: {e}");
}

#[test]
fn the_critic_of_any_action_is_the_critic_value_at_the_actors_action_and_depends_on_it() {
    let root = common::root();
    let w = swarmlens::world::World::load(root.join("worlds/star_assembly.toml")).unwrap();
    let m = Model::load(root.join("models/assembly")).unwrap();
    let mut env = Env::new(&w, 3).unwrap();
    let policy = m.for_team(&env, 0).unwrap();
    let mut obs = Vec::new();
    env.observe(0, &mut obs);
    let rows = env.members(0).len();
    let pi = policy.act(&obs, rows).unwrap();
    // Q(o, pi(o)) through q is the value, bit for bit
    assert_eq!(
        policy.q(&obs, &pi, rows).unwrap(),
        policy.value(&obs, rows).unwrap()
    );
    // another action, another value
    let flipped: Vec<f32> = pi.iter().map(|a| -a).collect();
    assert_ne!(
        policy.q(&obs, &flipped, rows).unwrap(),
        policy.value(&obs, rows).unwrap()
    );
    // a wrong number of action values is an error, not a panic
    assert!(policy.q(&obs, &pi[1..], rows).is_err());
}
