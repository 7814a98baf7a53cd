//! `swarmlens explain ablation` on a tiny study: 1 predator and 6 prey in the walled tiny world
//! (`tests/data/train/tiny_walled.toml`), the prey retrained for a few short episodes against a frozen
//! predator, with and without a mask, two training seeds, five short test episodes.
mod common;

use std::path::Path;
use swarmlens::control::{Controller, Zero};
use swarmlens::policy::model::Model;
use swarmlens::study::ablation::FixedChannels;

use common::{ok, swarmlens};

/// The base training config: only the prey learn, the predator acts with `predator_model`; `extra` is
/// added to its top-level settings.
fn base_config(dir: &Path, predator_model: &Path, extra: &str) -> std::path::PathBuf {
    let world = common::root().join("tests/data/train/tiny_walled.toml");
    let text = format!(
        r#"world = "{}"
seed = 7
episodes = 4
teams = ["prey"]
frozen = {{ predator = "{}" }}
n_envs = 2
threads = 1
batch_size = 64
buffer_size = 400
warmup = 64
updates_per_episode = 25
checkpoint_every = 2
{}
[net]
hidden = [32, 32]
activation = "relu"
[learn]
lr_actor = 1e-3
lr_critic = 1e-3
gamma = 0.9
tau = 0.05
grad_clip = 1.0
action_reg = 0.001
[explore]
noise = 0.1
random_start = 0.3
random_end = 0.05
decay_episodes = 4
"#,
        world.display(),
        predator_model.display(),
        extra
    );
    let path = dir.join("base.toml");
    std::fs::write(&path, text).unwrap();
    path
}

const STUDY: &str = r#"base = "base.toml"
train_seeds = [1, 2]
test_episodes = 5
test_seed = 500
test_steps = 30
parallel = 2

[[variant]]
name = "full"

[[variant]]
name = "blind"
mask = { prey = ["nearest predator position", "other predator positions", "nearest prey position", "other prey positions"] }

[[reference]]
name = "frozen_model"
model = "predator/model"

[[reference]]
name = "frozen_model_aF_max"
model = "predator/model"
fix = { prey = { a_F = 1.0 } }
"#;

/// A directory with a trained tiny model (both teams, for the frozen predator and the references), the
/// base config and the study config.
fn setup() -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = common::tempdir();
    let pred = dir.path().join("predator");
    ok(&swarmlens(&[
        "train",
        "--config",
        "tests/data/train/tiny.toml",
        "--out",
        pred.to_str().unwrap(),
    ]));
    base_config(dir.path(), &pred.join("model"), "");
    let study = dir.path().join("study.toml");
    std::fs::write(&study, STUDY).unwrap();
    (dir, study)
}

/// `swarmlens explain ablation --config STUDY --out OUT`.
fn run_study(study: &Path, out: &Path) -> std::process::Output {
    swarmlens(&[
        "explain",
        "ablation",
        "--config",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

fn ablation(study: &Path, out: &Path) -> serde_json::Value {
    let o = run_study(study, out);
    ok(&o);
    serde_json::from_str(&std::fs::read_to_string(out.join("ablation.json")).unwrap()).unwrap()
}

#[test]
fn a_tiny_study_trains_every_run_tests_every_model_and_resumes() {
    let (dir, study) = setup();
    let out = dir.path().join("out");
    let v = ablation(&study, &out);

    // every variant x seed trained, with the mask in its model card and its config
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4);
    assert!(runs.iter().all(|r| r["status"] == "trained"), "{runs:?}");
    let blind = Model::load(out.join("runs/blind/seed1/model")).unwrap();
    let full = Model::load(out.join("runs/full/seed1/model")).unwrap();
    let prey_blind = blind.team("prey").unwrap();
    let prey_full = full.team("prey").unwrap();
    assert_eq!(prey_blind.mask.len(), 24, "{:?}", prey_blind.mask);
    assert!(prey_full.mask.is_empty());
    let card = std::fs::read_to_string(out.join("runs/blind/seed2/train.toml")).unwrap();
    assert!(card.contains("seed = 2") && card.contains("nearest predator position"));
    // the frozen predator's policy is the given model's, in every run
    let given = Model::load(dir.path().join("predator/model")).unwrap();
    let probe: Vec<f32> = (0..54).map(|i| (i as f32 * 0.37).sin()).collect();
    let p_given = given.team("predator").unwrap().act(&probe, 1).unwrap();
    assert_eq!(
        blind.team("predator").unwrap().act(&probe, 1).unwrap(),
        p_given
    );

    // the mask changes what the trained prey do: the blind actor ignores the masked slots, the full one
    // does not, and their test episodes differ
    let mut moved = probe.clone();
    let layout = &prey_blind.obs_layout;
    for p in ["pred0.dx", "pred0.dy", "prey0.dx", "prey1.dy"] {
        moved[layout.index(p).unwrap()] += 0.5;
    }
    assert_eq!(
        prey_blind.act(&probe, 1).unwrap(),
        prey_blind.act(&moved, 1).unwrap()
    );
    assert_ne!(
        prey_full.act(&probe, 1).unwrap(),
        prey_full.act(&moved, 1).unwrap()
    );
    let episodes = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    let lines: Vec<&str> = episodes.lines().collect();
    assert_eq!(
        lines[0],
        "condition,train_seed,test_seed,polarisation_final,polarisation_mean_over_steps,nearest_prey_distance_final,nearest_prey_distance_mean_over_steps,dispersion_final,dispersion_mean_over_steps"
    );
    // (2 variants x 2 seeds + 2 references) x 5 episodes
    assert_eq!(lines.len(), 1 + 6 * 5);
    let values = |cond: &str, seed: &str| -> Vec<String> {
        lines
            .iter()
            .filter(|l| l.starts_with(&format!("{cond},{seed},")))
            .map(|l| l.split_once(',').unwrap().1.to_string())
            .collect()
    };
    assert_eq!(values("full", "1").len(), 5);
    assert_ne!(values("full", "1"), values("blind", "1"));
    // the same test seeds for every model
    assert!(values("blind", "2")[0].starts_with("2,500,"));
    // a_F at its maximum changes the reference's behaviour
    assert_ne!(
        values("frozen_model", ""),
        values("frozen_model_aF_max", "")
    );

    // intervals per seed and over the seeds, in the JSON and the CSV
    let conds = v["conditions"].as_array().unwrap();
    assert_eq!(conds.len(), 4);
    let f = &conds[0];
    assert_eq!(f["name"], "full");
    assert_eq!(f["seeds"].as_array().unwrap().len(), 2);
    for m in ["polarisation", "nearest_prey_distance", "dispersion"] {
        let i = &f["over_seeds"]["final"][m];
        assert_eq!(i["n"], 2);
        let (mean, lo, hi) = (
            i["mean"].as_f64().unwrap(),
            i["lo"].as_f64().unwrap(),
            i["hi"].as_f64().unwrap(),
        );
        assert!(lo <= mean && mean <= hi, "{m}: {i}");
        assert_eq!(f["seeds"][0]["episodes"]["final"][m]["n"], 5);
        assert_eq!(conds[3]["episodes"]["mean_over_steps"][m]["n"], 5);
        assert!(out.join(format!("ablation_{m}.png")).exists());
        assert!(out.join(format!("ablation_{m}_over_time.png")).exists());
    }
    let csv = std::fs::read_to_string(out.join("ablation.csv")).unwrap();
    assert_eq!(
        csv.lines().next(),
        Some("condition,kind,train_seed,statistic,metric,mean,lo,hi,n")
    );
    // per variant: 2 seeds + the pooled line; per reference one; x 2 statistics x 3 metrics
    assert_eq!(csv.lines().count(), 1 + (2 * 3 + 2) * 6);
    assert!(csv.contains("full,trained,all,final,polarisation,"));

    // a second invocation trains nothing and gives the same numbers
    let model_file = out.join("runs/blind/seed1/model/actor_prey.safetensors");
    let before = std::fs::metadata(&model_file).unwrap().modified().unwrap();
    let again = ablation(&study, &out);
    assert!(again["runs"]
        .as_array()
        .unwrap()
        .iter()
        .all(|r| r["status"] == "existing"));
    assert_eq!(
        std::fs::metadata(&model_file).unwrap().modified().unwrap(),
        before
    );
    assert_eq!(again["conditions"], v["conditions"]);
}

#[test]
fn fixed_channels_overwrite_the_inner_controllers_actions() {
    let world = common::world(
        "[arena]\nkind = \"walled\"\nhalf_width = 1.0\n[[population]]\nteam = \"prey\"\nrobot = \"../robots/prey.urdf\"\ncount = 3\n",
    );
    let mut env = swarmlens::task::Env::new(&world, 1).unwrap();
    let mut c = FixedChannels::new(Box::new(Zero), 2, vec![(1, 1.0)]);
    let mut out = vec![0.5f32; 6];
    c.act(&mut env, 0, &mut out).unwrap();
    assert_eq!(out, vec![0.0, 1.0, 0.0, 1.0, 0.0, 1.0]);
}

#[test]
fn bad_studies_are_one_line_errors_naming_the_file_and_the_field() {
    let dir = common::tempdir();
    let pred = dir.path().join("frozen");
    let cases = [
        (
            STUDY.replace("test_episodes = 5", "test_episods = 5"),
            "test_episods",
        ),
        (
            STUDY.replace("test_episodes = 5", "test_episodes = \"five\""),
            "test_episodes",
        ),
        (
            STUDY.replace("\"nearest prey position\"", "\"nearest cat position\""),
            "variant blind: mask.prey",
        ),
        (STUDY.replace("a_F = 1.0", "a_X = 1.0"), "fix.prey"),
        (
            STUDY.replace("train_seeds = [1, 2]", "train_seeds = []"),
            "train_seeds",
        ),
        (STUDY.replace("name = \"blind\"", "name = \"full\""), "name"),
        (
            STUDY.replace("model = \"predator/model\"", "model = \"predator/nothing\""),
            "reference frozen_model: model",
        ),
        // validation seeds 498..501 overlap the test seeds 500..505
        (
            format!("{STUDY}[select]\nseed = 498\nepisodes = 3\n"),
            "select.seed",
        ),
        (
            format!("{STUDY}[select]\nmetric = \"happiness\"\n"),
            "select.metric",
        ),
        // choosing among snapshots needs a base config that writes them
        (format!("{STUDY}[select]\n"), "snapshot_every"),
    ];
    // the references' model must exist for the checks after it: make one where they point
    let model_dir = dir.path().join("predator");
    ok(&swarmlens(&[
        "train",
        "--config",
        "tests/data/train/tiny.toml",
        "--out",
        model_dir.to_str().unwrap(),
    ]));
    std::fs::rename(model_dir.join("model"), &pred).unwrap();
    base_config(dir.path(), &pred, "");
    let study_text_model = |s: &str| s.replace("predator/model", pred.to_str().unwrap());
    for (text, field) in cases {
        let study = dir.path().join("bad.toml");
        std::fs::write(&study, study_text_model(&text)).unwrap();
        let o = run_study(&study, &dir.path().join("out"));
        assert_eq!(o.status.code(), Some(2), "{field}: {o:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(
            err.contains("bad.toml") && err.contains(field),
            "{field}: {err}"
        );
    }
    assert!(!dir.path().join("out/runs").exists());
}

#[test]
fn a_study_that_selects_tests_each_runs_best_snapshot_on_validation_seeds() {
    let (dir, _) = setup();
    base_config(
        dir.path(),
        &dir.path().join("predator/model"),
        "snapshot_every = 2",
    );
    let study = dir.path().join("select.toml");
    std::fs::write(
        &study,
        r#"base = "base.toml"
train_seeds = [1]
test_episodes = 4
test_seed = 500
test_steps = 30
[[variant]]
name = "full"
[select]
metric = "nearest_prey_distance"
goal = "max"
episodes = 3
seed = 900
"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    let v = ablation(&study, &out);
    let run = out.join("runs/full/seed1");
    let sel: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("selection.json")).unwrap())
            .unwrap();
    // the snapshots of episodes 2 and 4; the final model is the snapshot of episode 4, scored once
    let cands = sel["candidates"].as_array().unwrap();
    let episodes: Vec<Option<u64>> = cands.iter().map(|c| c["episode"].as_u64()).collect();
    assert_eq!(episodes, vec![Some(2), Some(4)]);
    let scores: Vec<f64> = cands.iter().map(|c| c["score"].as_f64().unwrap()).collect();
    let chosen = sel["chosen"].as_u64().unwrap() as usize;
    assert!(scores.iter().all(|s| *s <= scores[chosen]), "{scores:?}");
    // a score is the statistic of `swarmlens eval` on the validation seeds
    let model = cands[chosen]["model"].as_str().unwrap();
    let e = dir.path().join("eval");
    let o = swarmlens(&[
        "eval",
        "--model",
        model,
        "--world",
        "tests/data/train/tiny_walled.toml",
        "--episodes",
        "3",
        "--seed",
        "900",
        "--steps",
        "30",
        "--json",
        "--out",
        e.to_str().unwrap(),
    ]);
    ok(&o);
    let ev: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let want = ev["mean_over_steps"]["nearest_prey_distance"]["mean"]
        .as_f64()
        .unwrap();
    assert!(
        (scores[chosen] - want).abs() < 1e-9,
        "{} vs {want}",
        scores[chosen]
    );
    // the chosen model is the one tested, and the summary and the plot say so
    assert_eq!(v["conditions"][0]["seeds"][0]["model"], model);
    assert_eq!(v["selections"][0]["chosen"]["model"], model);
    assert!(out.join("selection.png").exists());
    // a second invocation reuses the choice
    let before = std::fs::metadata(run.join("selection.json"))
        .unwrap()
        .modified()
        .unwrap();
    let again = ablation(&study, &out);
    assert_eq!(
        std::fs::metadata(run.join("selection.json"))
            .unwrap()
            .modified()
            .unwrap(),
        before
    );
    assert_eq!(again["conditions"], v["conditions"]);
}
