//! Speed and accuracy of the SHAP explainers at 100 background rows: the measurements behind the numbers
//! reported for `explain::shap`. Ignored by default (a minute or more each); run with
//! `cargo test --release --test shap_bench -- --ignored --nocapture --test-threads 1`.
//! One JSON line per explainer setting.
//!
//! - `on_the_stored_reference`: the shipped pursuit prey actor against `tests/data/shap_reference` (what
//!   `swarmlens bench --what shap` runs), with extra settings from `SHAP_BENCH_CASES`, a comma-separated
//!   list of `PAIRS[:plain][:blocks=N][:seed=N][:generic]` (e.g. `0.7,1.3:generic,4:plain:blocks=100`;
//!   `plain`: independent orderings, `generic`: the actor as a plain function, without the first-layer
//!   split); `SHAP_BENCH_ONLY_EXTRA=1` leaves out the default settings.
//! - `on_an_actor_sized_network`: a random MLP of the actor's shape on Gaussian inputs, against a
//!   reference of 64 pairs per background row computed on the spot (`SHAP_BENCH_ROWS` rows, default 16).

use rand::seq::index::sample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use swarmlens::bench::shap::{bench, default_cases, reference, reference_model, BenchCase};
use swarmlens::explain::shap::{
    Background, Explainer, Method, Model, PermutationConfig, StoredReference,
};
use swarmlens::policy::{Activation, Mlp, MlpSpec};

/// The settings of `SHAP_BENCH_CASES`, each with whether it runs on the model as a plain function
/// (`:generic`: no first-layer split).
fn extra_cases() -> Vec<(BenchCase, bool)> {
    let Ok(list) = std::env::var("SHAP_BENCH_CASES") else {
        return Vec::new();
    };
    list.split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|spec| {
            let mut parts = spec.trim().split(':');
            let pairs: f64 = parts.next().unwrap().parse().expect("PAIRS");
            let mut c = PermutationConfig::pairs(pairs);
            let mut generic = false;
            for p in parts {
                if p == "generic" {
                    generic = true;
                } else if p == "plain" {
                    c.stratified = false;
                } else if let Some(n) = p.strip_prefix("blocks=") {
                    c.block_rows = n.parse().expect("blocks=N");
                } else if let Some(n) = p.strip_prefix("seed=") {
                    c.seed = n.parse().expect("seed=N");
                } else {
                    panic!("unknown part {p:?} of {spec:?}");
                }
            }
            (
                BenchCase {
                    name: format!("permutation {spec}"),
                    method: Method::Permutation(c),
                },
                generic,
            )
        })
        .collect()
}

fn report<M: Model>(
    e: &Explainer<'_, M>,
    x: &[f32],
    reference: &swarmlens::explain::shap::Attribution,
    cases: &[BenchCase],
) {
    for r in bench(e, x, reference, cases).unwrap() {
        println!("{}", serde_json::to_string(&r).unwrap());
    }
}

#[test]
#[ignore]
fn on_the_stored_reference() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("tests/data/shap_reference");
    let stored = StoredReference::load(&dir).unwrap();
    let policy = reference_model(&root, &dir, &stored).unwrap();
    let e = Explainer::new(&policy.actor, &stored.background).unwrap();
    let actor = |x: &[f32], rows: usize| policy.actor.forward_rows(x, rows);
    let generic = Explainer::new(&actor, &stored.background).unwrap();
    for (case, plain_function) in extra_cases() {
        if plain_function {
            report(&generic, &stored.rows, &stored.attribution, &[case]);
        } else {
            report(&e, &stored.rows, &stored.attribution, &[case]);
        }
    }
    if std::env::var("SHAP_BENCH_ONLY_EXTRA").is_err() {
        let cases = default_cases(stored.background.inputs());
        report(&e, &stored.rows, &stored.attribution, &cases);
    }
}

#[test]
#[ignore]
fn on_an_actor_sized_network() {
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
    let rows: usize = std::env::var("SHAP_BENCH_ROWS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(16);
    let picked = sample(&mut ChaCha8Rng::seed_from_u64(3), 2000, 100 + rows).into_vec();
    let take = |idx: &[usize]| -> Vec<f32> {
        idx.iter()
            .flat_map(|&r| data[r * INPUTS..(r + 1) * INPUTS].iter().copied())
            .collect()
    };
    let bg = Background::new(take(&picked[..100]), INPUTS).unwrap();
    let x = take(&picked[100..]);
    let e = Explainer::new(&mlp, &bg).unwrap();
    let t = std::time::Instant::now();
    let reference = reference(&e, &x, 64).unwrap();
    println!(
        "reference ({rows} rows): 64 pairs per background row, {:.1} s, RMS value {:.4e}, RMS standard error {:.3e}",
        t.elapsed().as_secs_f64(),
        reference.rms(),
        reference.rms_std_err().unwrap()
    );
    let mut cases: Vec<BenchCase> = extra_cases().into_iter().map(|c| c.0).collect();
    cases.extend(default_cases(INPUTS));
    report(&e, &x, &reference, &cases);
}
