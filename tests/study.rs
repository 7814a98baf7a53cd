//! `swarmlens study select` and `swarmlens study tune-meanshift` reproduce the tables of the Python
//! scripts they replace (`tests/data/study/README.md`) byte for byte, `select --install` replaces a
//! model's networks and keeps its other files, and the studies' first spellings (`tune-baselines`,
//! `explain ablation`) still run them.

mod common;

use common::{ok, swarmlens};
use std::path::Path;

fn data(name: &str) -> Vec<u8> {
    std::fs::read(common::root().join("tests/data/study").join(name)).unwrap()
}

/// `dir` holding the card and networks of the repository's model directory `path`.
fn copy_model(path: &str, dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    for e in std::fs::read_dir(common::root().join(path)).unwrap() {
        let p = e.unwrap().path();
        let f = p.file_name().unwrap().to_str().unwrap().to_string();
        if f == "model.json" || f.ends_with(".safetensors") {
            std::fs::copy(&p, dir.join(f)).unwrap();
        }
    }
}

#[test]
fn select_chooses_the_snapshot_the_script_chose_and_installs_it() {
    let dir = common::tempdir();
    let run = dir.path().join("run");
    copy_model(
        "tests/data/study/snapshot_turn0",
        &run.join("snapshots/ep00010"),
    );
    copy_model("models/pursuit_open", &run.join("snapshots/ep00020"));
    copy_model("models/pursuit_open_voronoi", &run.join("model"));
    // a repository whose worlds are the shipped ones and whose models/pursuit_open has a README
    let repo = dir.path().join("repo");
    std::fs::create_dir_all(repo.join("models/pursuit_open")).unwrap();
    std::fs::write(repo.join("models/pursuit_open/README.md"), "kept\n").unwrap();
    for d in ["worlds", "robots"] {
        std::os::unix::fs::symlink(common::root().join(d), repo.join(d)).unwrap();
    }
    let r = run.to_str().unwrap();
    let stdout = ok(&swarmlens(&[
        "study",
        "select",
        "pursuit_open",
        r,
        "--episodes",
        "2",
        "--install",
        "--repo",
        repo.to_str().unwrap(),
    ]));
    assert_eq!(
        std::fs::read(run.join("selection.csv")).unwrap(),
        data("select_pursuit_open.csv")
    );
    assert_eq!(
        std::fs::read(run.join("selection.json")).unwrap(),
        data("select_pursuit_open.json")
    );
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 5, "{stdout}");
    assert!(lines[3].starts_with("chosen: {\"chosen\": \"snapshots/ep00020\""));
    let installed = repo.join("models/pursuit_open");
    assert_eq!(
        std::fs::read(installed.join("actor_prey.safetensors")).unwrap(),
        std::fs::read(run.join("snapshots/ep00020/actor_prey.safetensors")).unwrap()
    );
    assert!(installed.join("selection.json").exists());
    assert_eq!(
        std::fs::read_to_string(installed.join("README.md")).unwrap(),
        "kept\n"
    );
    // --reuse reads the table back (every figure a number) and makes the same choice
    let again = ok(&swarmlens(&[
        "study",
        "select",
        "pursuit_open",
        r,
        "--reuse",
    ]));
    assert!(
        again.starts_with("chosen: {\"chosen\": \"snapshots/ep00020\""),
        "{again}"
    );
    assert!(again.contains("\"targets_met\": 4.0"), "{again}");
}

#[test]
fn tune_meanshift_writes_the_scripts_grid_and_best_setting() {
    let dir = common::tempdir();
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    ok(&swarmlens(&[
        "study",
        "tune-meanshift",
        "--out",
        &p("grid.csv"),
        "--out-config",
        &p("best.toml"),
        "--enter",
        "1,2",
        "--explore",
        "1",
        "--avoid",
        "0,2",
        "--speed",
        "1",
        "--episodes",
        "2",
    ]));
    assert_eq!(
        std::fs::read(p("grid.csv")).unwrap(),
        data("meanshift_grid.csv")
    );
    let best = std::fs::read_to_string(p("best.toml")).unwrap();
    let want = String::from_utf8(data("meanshift_best.toml")).unwrap();
    assert!(best.starts_with("# Mean-shift gains chosen by `swarmlens study tune-meanshift`"));
    assert_eq!(
        best.lines().skip(1).collect::<Vec<_>>(),
        want.lines().skip(1).collect::<Vec<_>>()
    );
    swarmlens::baseline::BaselineConfig::load(p("best.toml")).unwrap();
    let stdout = ok(&swarmlens(&[
        "study",
        "tune-meanshift",
        "--out",
        &p("meanshift_grid_area.csv"),
        "--score",
        "area_coverage",
        "--set",
        "dynamics.filter.shield.range=1.01",
        "--enter",
        "1",
        "--explore",
        "1,4",
        "--avoid",
        "4",
        "--speed",
        "0.5",
        "--episodes",
        "1",
        "--max-pairs",
        "0.5",
    ]));
    assert_eq!(
        std::fs::read(p("meanshift_grid_area.csv")).unwrap(),
        data("meanshift_grid_area.csv")
    );
    assert!(
        stdout.contains("\"star_assembly_coverage_lo\": null"),
        "{stdout}"
    );
}

#[test]
fn the_old_spellings_run_the_same_studies() {
    let dir = common::tempdir();
    let tuned = |head: &[&str], name: &str| -> String {
        let out = dir.path().join(name);
        let mut args = head.to_vec();
        args.extend_from_slice(&[
            "--model",
            "models/pursuit_open",
            "--world",
            "worlds/pursuit_open.toml",
            "--gains",
            "0,4",
            "--radii",
            "0.5",
            "--seeds",
            "1",
            "--steps",
            "5",
            "--extend",
            "0",
            "--out",
            out.to_str().unwrap(),
        ]);
        ok(&swarmlens(&args));
        // all but the wall time
        std::fs::read_to_string(out)
            .unwrap()
            .lines()
            .filter(|l| !l.ends_with(" s."))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(
        tuned(&["tune-baselines"], "old.toml"),
        tuned(&["study", "tune-baselines"], "new.toml")
    );
    // `explain ablation` is `study ablation`: the same refusal of a study file that is not there
    let refusal = |head: &[&str]| {
        let mut args = head.to_vec();
        let out = dir.path().join("ablation");
        args.extend_from_slice(&["--config", "nope.toml", "--out", out.to_str().unwrap()]);
        let o = swarmlens(&args);
        assert_eq!(o.status.code(), Some(2));
        assert!(!out.exists());
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    let e = refusal(&["study", "ablation"]);
    assert!(e.contains("nope.toml"), "{e}");
    assert_eq!(e, refusal(&["explain", "ablation"]));
}
