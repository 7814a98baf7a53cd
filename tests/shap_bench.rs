//! Speed and accuracy of the SHAP explainers on a network of the pursuit prey actor's shape
//! (54-64-64-64-2, ReLU, tanh), 100 background rows: the measurement behind the numbers in the README.
//! Ignored by default (it takes minutes); run with
//! `cargo test --release --test shap_bench -- --ignored --nocapture`.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use swarmlens::explain::shap::{
    bench, default_cases, reference, Background, BenchCase, Explainer, Method, PermutationConfig,
};
use swarmlens::policy::{Activation, Mlp, MlpSpec};

const INPUTS: usize = 54;

#[test]
#[ignore]
fn shap_speed_and_error_on_an_actor_sized_network() {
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
    let bg = Background::sample(&data, INPUTS, 100, 3).unwrap();
    let rows: usize = std::env::var("SHAP_BENCH_ROWS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(16);
    let x = &data[..rows * INPUTS];
    let e = Explainer::new(&mlp, &bg).unwrap();
    let t = std::time::Instant::now();
    let reference = reference(&e, x, 64).unwrap();
    println!(
        "reference: 64 pairs per background row, {:.1} s, RMS value {:.4e}, RMS standard error {:.3e}",
        t.elapsed().as_secs_f64(),
        reference.rms(),
        reference.rms_std_err().unwrap()
    );
    let mut cases = default_cases(INPUTS);
    cases.push(BenchCase {
        name: "permutation pairs=4 block_rows=all (shap max_evals=500)".into(),
        method: Method::Permutation(PermutationConfig {
            pairs: 4.0,
            block_rows: usize::MAX,
            seed: 0,
        }),
    });
    for r in bench(&e, x, &reference, &cases).unwrap() {
        println!("{}", serde_json::to_string(&r).unwrap());
    }
}
