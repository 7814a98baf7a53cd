//! The stored high-precision reference of the shipped pursuit prey actor (`tests/data/shap_reference`,
//! made by `swarmlens bench --what shap --write-reference tests/data/shap_reference`): it belongs to the
//! shipped model, it is precise, the default permutation explainer meets the error goal on it, and a
//! stale reference is a clear error.
//!
//! When `models/pursuit_open` is replaced, the first two tests fail until the reference is remade with
//! the command above (the failure message gives it).
mod common;

use swarmlens::bench::shap::reference_model;
use swarmlens::explain::shap::{Explainer, Method, PermutationConfig, StoredReference};

fn dir() -> std::path::PathBuf {
    common::root().join("tests/data/shap_reference")
}

#[test]
fn the_stored_reference_belongs_to_the_shipped_model_and_is_precise() {
    let stored = StoredReference::load(dir()).unwrap();
    // the actor file's SHA-256 and its outputs on the stored rows
    reference_model(&common::root(), &dir(), &stored).unwrap_or_else(|e| panic!("{e}"));
    let m = &stored.meta;
    assert_eq!(m.model, "models/pursuit_open");
    assert_eq!(stored.background.rows(), 100);
    let a = &stored.attribution;
    assert!(a.rows >= 20 && a.players == 54 && a.outputs == 2, "{a:?}");
    // thousands of antithetic pairs per explained row: the reference's own error is a small fraction of
    // the errors it measures
    assert!(m.pairs_per_background_row * stored.background.rows() >= 10_000);
    let rel = a.rms_std_err().unwrap() / a.rms();
    assert!(rel < 0.01, "relative standard error of the reference {rel}");
    assert!(a.additivity_error() < 1e-6);
}

#[test]
fn the_default_permutation_explainer_meets_the_error_goal_on_the_stored_rows() {
    let stored = StoredReference::load(dir()).unwrap();
    let policy = reference_model(&common::root(), &dir(), &stored).unwrap();
    let e = Explainer::new(&policy.actor, &stored.background).unwrap();
    let reference = &stored.attribution;
    let ref_se = reference.std_err.as_ref().unwrap();
    let scale = reference.rms();
    for (method, goal) in [
        // the bar: the shap library's permutation explainer, about 11%
        (Method::Permutation(PermutationConfig::default()), 0.09),
        (Method::Permutation(PermutationConfig::pairs(0.7)), 0.125),
    ] {
        let a = e.explain(&stored.rows, &method).unwrap();
        assert!(a.additivity_error() < 1e-6);
        let rel = a.rmse(reference).unwrap() / scale;
        let se = a.std_err.as_ref().unwrap();
        let within = a
            .values
            .iter()
            .zip(&reference.values)
            .zip(se.iter().zip(ref_se))
            .filter(|((v, r), (s, t))| (*v - *r).abs() <= 2.0 * (*s * *s + *t * *t).sqrt())
            .count() as f64
            / a.values.len() as f64;
        println!("{method:?}: relative RMSE {rel:.4}, {within:.3} within 2 SE");
        assert!(rel < goal, "{method:?}: relative RMSE {rel}");
        assert!(within >= 0.85, "{method:?}: {within} within 2 SE");
    }
}

#[test]
fn a_stale_reference_is_an_error_that_says_how_to_remake_it() {
    let tmp = common::tempdir();
    for f in ["reference.json", "background.csv", "rows.csv"] {
        std::fs::copy(dir().join(f), tmp.path().join(f)).unwrap();
    }
    let json = tmp.path().join("reference.json");
    let text = std::fs::read_to_string(&json).unwrap();
    let stored = StoredReference::load(tmp.path()).unwrap();
    let stale = text.replace(&stored.meta.actor_sha256, &"0".repeat(64));
    assert_ne!(stale, text);
    std::fs::write(&json, stale).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlens"))
        .args(["bench", "--what", "shap", "--reference"])
        .arg(tmp.path())
        .current_dir(common::root())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    for part in [
        "reference.json",
        "actor_sha256",
        "no longer applies",
        "swarmlens bench --what shap --write-reference",
    ] {
        assert!(err.contains(part), "{part:?} not in {err}");
    }
}

#[test]
fn a_reference_survives_saving_and_loading() {
    let stored = StoredReference::load(dir()).unwrap();
    let tmp = common::tempdir();
    stored.save(tmp.path()).unwrap();
    let again = StoredReference::load(tmp.path()).unwrap();
    assert_eq!(again, stored);
    // a mismatch between the files is an error naming the file and the field
    std::fs::write(tmp.path().join("rows.csv"), "1,2,3\n").unwrap();
    let e = StoredReference::load(tmp.path()).unwrap_err().to_string();
    assert!(e.contains("reference.json") && e.contains("players"), "{e}");
}
