//! Speed and accuracy of the SHAP explainers at 100 background rows: the measurement behind the numbers
//! reported for `explain::shap`. Ignored by default (minutes each); run with
//! `cargo test --release --test shap_bench -- --ignored --nocapture`
//! (`SHAP_BENCH_ROWS` explained rows, default 16). One JSON line per explainer setting.

use rand::seq::index::sample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use swarmlens::explain::shap::{
    bench, default_cases, reference, Background, BenchCase, Explainer, Method, Model,
    PermutationConfig,
};
use swarmlens::policy::model::Model as Trained;
use swarmlens::policy::{Activation, Mlp, MlpSpec};
use swarmlens::task::Env;
use swarmlens::world::World;

/// Background (100 rows) and explained rows drawn from `data`, a reference of 64 antithetic pairs per
/// background row, then every default case and the `shap` library's permutation budget; returns the
/// reference for a look at its values.
fn measure<M: Model>(
    model: &M,
    data: &[f32],
    inputs: usize,
    names: Vec<String>,
) -> swarmlens::explain::shap::Attribution {
    let rows: usize = std::env::var("SHAP_BENCH_ROWS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(16);
    let n = data.len() / inputs;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let picked = sample(&mut rng, n, 100 + rows).into_vec();
    let take = |idx: &[usize]| -> Vec<f32> {
        idx.iter()
            .flat_map(|&r| data[r * inputs..(r + 1) * inputs].iter().copied())
            .collect()
    };
    let bg = Background::new(take(&picked[..100]), inputs).unwrap();
    let x = take(&picked[100..]);
    let e = Explainer::new(model, &bg)
        .unwrap()
        .with_feature_names(names)
        .unwrap();
    let t = std::time::Instant::now();
    let reference = reference(&e, &x, 64).unwrap();
    println!(
        "reference ({rows} rows): 64 pairs per background row, {:.1} s, RMS value {:.4e}, RMS standard error {:.3e}",
        t.elapsed().as_secs_f64(),
        reference.rms(),
        reference.rms_std_err().unwrap()
    );
    let mut cases = default_cases(inputs);
    // shap's PermutationExplainer(max_evals=500): 500 // (2 M + 1) antithetic pairs, each on the whole
    // background.
    cases.push(BenchCase {
        name: format!(
            "permutation pairs={} block_rows=all (shap max_evals=500)",
            500 / (2 * inputs + 1)
        ),
        method: Method::Permutation(PermutationConfig {
            pairs: (500 / (2 * inputs + 1)) as f64,
            block_rows: usize::MAX,
            seed: 0,
        }),
    });
    for r in bench(&e, &x, &reference, &cases).unwrap() {
        println!("{}", serde_json::to_string(&r).unwrap());
    }
    reference
}

#[test]
#[ignore]
fn shap_speed_and_error_on_an_actor_sized_network() {
    const INPUTS: usize = 54;
    let spec = MlpSpec {
        input: INPUTS,
        hidden: vec![64, 64, 64],
        output: 2,
        hidden_activation: Activation::Relu,
        output_activation: Activation::Tanh,
    };
    let mlp = Mlp::new(spec, &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let data: Vec<f32> = (0..2000 * INPUTS)
        .map(|_| StandardNormal.sample(&mut rng))
        .collect();
    let names = (0..INPUTS).map(|i| format!("x{i}")).collect();
    measure(&mlp, &data, INPUTS, names);
}

#[test]
#[ignore]
fn shap_speed_and_error_on_the_shipped_pursuit_prey_actor() {
    let root = env!("CARGO_MANIFEST_DIR");
    let world = World::load(format!("{root}/worlds/pursuit_open.toml")).unwrap();
    let trained = Trained::load(format!("{root}/models/pursuit_open")).unwrap();
    let mut env = Env::new(&world, 11).unwrap();
    let teams = env.team_names().len();
    let policies: Vec<_> = (0..teams)
        .map(|t| trained.for_team(&env, t).unwrap())
        .collect();
    let prey = world.team_index("prey").unwrap();
    let mut recorded = Vec::new();
    let mut obs = Vec::new();
    for _ in 0..300 {
        let mut actions = Vec::new();
        for (t, policy) in policies.iter().enumerate() {
            env.observe(t, &mut obs);
            if t == prey {
                recorded.extend_from_slice(&obs);
            }
            actions.push(policy.act(&obs, env.members(t).len()).unwrap());
        }
        let refs: Vec<&[f32]> = actions.iter().map(|a| a.as_slice()).collect();
        env.step(&refs).unwrap();
    }
    let policy = &policies[prey];
    let layout = &policy.obs_layout;
    let actor = |x: &[f32], rows: usize| policy.act(x, rows);
    let names = layout.slots.iter().map(|s| s.name.clone()).collect();
    let reference = measure(&actor, &recorded, layout.len(), names);
    for (o, channel) in policy.action_layout.channels.iter().enumerate() {
        println!(
            "top features for {} by mean |SHAP|: {:?}",
            channel.name,
            reference.top(o, 5)
        );
    }
}
