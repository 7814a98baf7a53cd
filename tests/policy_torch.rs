//! Networks and optimiser against PyTorch: safetensors written by PyTorch load unchanged and compute the same
//! outputs; Adam and gradient clipping reproduce torch.optim.Adam and clip_grad_norm_.
mod common;

use candle_core::{Device, Tensor, Var};
use swarmlens::policy::{Activation, Mlp, MlpSpec};
use swarmlens::train::adam::{clip_grad_norm, Adam};

fn reference() -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(common::root().join("tests/data/torch/reference.json")).unwrap(),
    )
    .unwrap()
}

fn rows(v: &serde_json::Value) -> Vec<Vec<f32>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap() as f32)
                .collect()
        })
        .collect()
}

fn check_outputs(file: &str, spec: MlpSpec, key: &str) {
    let r = reference();
    let mlp = Mlp::load(common::root().join("tests/data/torch").join(file), spec).unwrap();
    let x = rows(&r[key]["x"]);
    let y = rows(&r[key]["y"]);
    let out = mlp.forward_rows(&x.concat(), x.len()).unwrap();
    for (a, b) in out.iter().zip(y.concat()) {
        assert!((a - b).abs() < 1e-5, "{file}: {a} vs torch {b}");
    }
}

#[test]
fn safetensors_written_by_pytorch_load_and_agree_with_pytorch() {
    let actor = MlpSpec {
        input: 54,
        hidden: vec![64, 64, 64],
        output: 2,
        hidden_activation: Activation::Relu,
        output_activation: Activation::Tanh,
    };
    check_outputs("actor54.safetensors", actor, "actor54");
    let spec = Mlp::spec_from_file(
        common::root().join("tests/data/shap/mlp10.safetensors"),
        Activation::Relu,
        Activation::Tanh,
    )
    .unwrap();
    assert_eq!(
        (spec.input, spec.hidden.clone(), spec.output),
        (10, vec![32, 32], 2)
    );
    check_outputs("../shap/mlp10.safetensors", spec, "mlp10");
}

#[test]
fn a_network_of_another_shape_is_a_clear_error() {
    let wrong = MlpSpec {
        input: 54,
        hidden: vec![64, 32, 64],
        output: 2,
        hidden_activation: Activation::Relu,
        output_activation: Activation::Tanh,
    };
    let e = Mlp::load(
        common::root().join("tests/data/torch/actor54.safetensors"),
        wrong,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("actor54.safetensors")
            && e.contains("2.weight")
            && e.contains("[64, 64]")
            && e.contains("[32, 64]"),
        "{e}"
    );
    let fewer = MlpSpec {
        input: 54,
        hidden: vec![64, 64],
        output: 2,
        hidden_activation: Activation::Relu,
        output_activation: Activation::Tanh,
    };
    let e = Mlp::load(
        common::root().join("tests/data/torch/actor54.safetensors"),
        fewer,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("4.weight") || e.contains("6.weight"), "{e}");
    let e = Mlp::load(
        common::root().join("tests/data/torch/missing.safetensors"),
        MlpSpec {
            input: 1,
            hidden: vec![],
            output: 1,
            hidden_activation: Activation::Relu,
            output_activation: Activation::None,
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("missing.safetensors"), "{e}");
}

#[test]
fn a_saved_network_loads_back_bit_for_bit() {
    use rand::SeedableRng;
    let spec = MlpSpec {
        input: 7,
        hidden: vec![5, 4],
        output: 3,
        hidden_activation: Activation::LeakyRelu,
        output_activation: Activation::None,
    };
    let mlp = Mlp::new(spec.clone(), &mut rand_chacha::ChaCha8Rng::seed_from_u64(3)).unwrap();
    let dir = common::tempdir();
    let p = dir.path().join("m.safetensors");
    mlp.save(&p).unwrap();
    let back = Mlp::load(&p, spec).unwrap();
    let x: Vec<f32> = (0..21).map(|i| (i as f32 * 0.37).sin()).collect();
    assert_eq!(
        mlp.forward_rows(&x, 3).unwrap(),
        back.forward_rows(&x, 3).unwrap()
    );
}

#[test]
fn adam_reproduces_torch_optim_adam() {
    let r = reference();
    for run in r["adam"].as_array().unwrap() {
        let p0 = rows(&run["p0"]);
        let var = Var::from_tensor(
            &Tensor::new(p0.concat().as_slice(), &Device::Cpu)
                .unwrap()
                .reshape((2, 3))
                .unwrap(),
        )
        .unwrap();
        let mut adam = Adam::new(
            &[&var],
            run["lr"].as_f64().unwrap(),
            run["weight_decay"].as_f64().unwrap(),
        )
        .unwrap();
        for (g, want) in run["grads"]
            .as_array()
            .unwrap()
            .iter()
            .zip(run["params_after_each_step"].as_array().unwrap())
        {
            let g = Tensor::new(rows(g).concat().as_slice(), &Device::Cpu)
                .unwrap()
                .reshape((2, 3))
                .unwrap();
            adam.step(&[&var], &[g]).unwrap();
            let got: Vec<f32> = var.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
            for (a, b) in got.iter().zip(rows(want).concat()) {
                assert!(
                    (a - b).abs() < 1e-6,
                    "step {}: {a} vs torch {b} (wd {})",
                    adam.t,
                    run["weight_decay"]
                );
            }
        }
    }
}

#[test]
fn gradient_clipping_reproduces_clip_grad_norm() {
    let r = reference();
    let mut g = vec![
        Tensor::new(&[[3.0f32, 0.0, 4.0], [0.0, 0.0, 0.0]], &Device::Cpu).unwrap(),
        Tensor::new(&[12.0f32, 0.0, 0.0, 0.0], &Device::Cpu).unwrap(),
    ];
    let norm = clip_grad_norm(&mut g, 1.0).unwrap();
    assert!((norm - r["clip"]["norm"].as_f64().unwrap()).abs() < 1e-6);
    let want = rows(&r["clip"]["clipped"][0]).concat();
    let got: Vec<f32> = g[0].flatten_all().unwrap().to_vec1().unwrap();
    for (a, b) in got.iter().zip(want) {
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }
}

#[test]
fn a_shipped_network_saved_again_is_the_same_file_byte_for_byte() {
    // the committed models were written by an earlier version of the saver: the format must not drift
    let model =
        swarmlens::policy::model::Model::load(common::root().join("models/assembly")).unwrap();
    let dir = common::tempdir();
    for (net, file) in [
        (&model.teams[0].actor, "actor.safetensors"),
        (&model.teams[0].critic, "critic.safetensors"),
    ] {
        let p = dir.path().join(file);
        net.save(&p).unwrap();
        assert_eq!(
            std::fs::read(&p).unwrap(),
            std::fs::read(common::root().join("models/assembly").join(file)).unwrap(),
            "{file}"
        );
    }
}
