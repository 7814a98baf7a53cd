//! `swarmlens sweep` on a tiny sweep (`tests/data/sweep/tiny.toml`: 2 training seeds x 2 settings x the
//! walled tiny world, runs of 2 episodes of 10 steps): the grid's jobs, resumption by done markers, the
//! same table from the local pool and from jobs run one by one, and the refusal of bad sweep files.
mod common;

use common::{ok, swarmlens};
use std::path::{Path, PathBuf};
use swarmlens::study::sweep::{self, Sweep};

const TINY: &str = "tests/data/sweep/tiny.toml";
const TABLES: [&str; 3] = ["results.csv", "results.json", "results.md"];

fn tiny() -> Sweep {
    Sweep::load(&common::root().join(TINY)).unwrap()
}

/// The tiny sweep run into `out` by the local pool of `workers` workers.
fn run_pool(out: &Path, workers: usize) {
    let (o, w) = (out.to_str().unwrap(), workers.to_string());
    ok(&swarmlens(&[
        "sweep",
        "--config",
        TINY,
        "--out",
        o,
        "--workers",
        &w,
    ]));
}

/// Each table file's bytes.
fn tables(out: &Path) -> Vec<Vec<u8>> {
    TABLES
        .iter()
        .map(|f| std::fs::read(out.join(f)).unwrap())
        .collect()
}

/// Every job's `done.json`, bytes and modification time.
fn markers(out: &Path) -> Vec<(Vec<u8>, std::time::SystemTime)> {
    tiny()
        .jobs()
        .iter()
        .map(|j| {
            let p = out.join("jobs").join(&j.id).join("done.json");
            (
                std::fs::read(&p).unwrap(),
                std::fs::metadata(&p).unwrap().modified().unwrap(),
            )
        })
        .collect()
}

#[test]
fn the_grid_expands_to_every_world_setting_and_seed_in_one_order() {
    let jobs = tiny().jobs();
    let got: Vec<(i64, u64)> = jobs
        .iter()
        .map(|j| {
            (
                j.settings["population.1.count"].as_integer().unwrap(),
                j.seed,
            )
        })
        .collect();
    assert_eq!(got, [(4, 1), (4, 2), (6, 1), (6, 2)]);
    for j in &jobs {
        assert_eq!(j.world, "../train/tiny_walled.toml");
        assert_eq!(j.settings["learn.lr_actor"].as_float(), Some(1e-3));
        assert_eq!(
            j.world_set(),
            ["population.1.count=".to_string() + &j.settings["population.1.count"].to_string()]
        );
        assert!(j
            .id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "._-=".contains(c)));
    }
    let ids: std::collections::BTreeSet<&String> = jobs.iter().map(|j| &j.id).collect();
    assert_eq!(ids.len(), 4, "ids are unique");
    // the same ids from another load, and from the command line
    assert_eq!(tiny().jobs(), jobs);
    let dir = common::tempdir();
    let list = ok(&swarmlens(&[
        "sweep",
        "--config",
        TINY,
        "--out",
        dir.path().to_str().unwrap(),
        "--list",
    ]));
    let lines: Vec<serde_json::Value> = list
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 4);
    for (l, j) in lines.iter().zip(&jobs) {
        assert_eq!(l["id"], j.id.as_str());
        assert_eq!(l["seed"], j.seed);
        assert_eq!(l["done"], false);
        assert_eq!(
            l["settings"]["population.1.count"],
            j.settings["population.1.count"].as_integer().unwrap()
        );
    }
    // worlds x points x seeds: two worlds and no grid
    let file = dir.path().join("two_worlds.toml");
    let root = common::root();
    std::fs::write(
        &file,
        format!(
            "train = \"{}\"\nseeds = [5, 3, 4]\nworlds = [\"{}\", \"{}\"]\n",
            root.join("tests/data/sweep/train.toml").display(),
            root.join("tests/data/train/tiny_walled.toml").display(),
            root.join("worlds/pursuit_walled.toml").display()
        ),
    )
    .unwrap();
    let jobs = Sweep::load(&file).unwrap().jobs();
    let got: Vec<(bool, u64)> = jobs
        .iter()
        .map(|j| (j.world.ends_with("tiny_walled.toml"), j.seed))
        .collect();
    assert_eq!(
        got,
        [
            (true, 5),
            (true, 3),
            (true, 4),
            (false, 5),
            (false, 3),
            (false, 4)
        ]
    );
    assert!(jobs.iter().all(|j| j.settings.is_empty()));
}

#[test]
fn a_sweep_run_again_skips_every_job_and_writes_the_same_table() {
    let dir = common::tempdir();
    let out = dir.path().join("sweep");
    run_pool(&out, 2);
    let (first, done) = (tables(&out), markers(&out));
    let csv = String::from_utf8(first[0].clone()).unwrap();
    // 2 grid points x (8 metrics x 2 statistics + 3 derived), the seeds' values in columns
    assert_eq!(csv.lines().count(), 1 + 2 * 19, "{csv}");
    assert!(csv.starts_with(
        "world,learn.lr_actor,population.1.count,metric,statistic,n,mean,lo,hi,seed_1,seed_2\n"
    ));
    assert!(csv.contains("\n../train/tiny_walled.toml,0.001,6,polarisation,final,2,"));
    std::thread::sleep(std::time::Duration::from_millis(20));
    run_pool(&out, 1);
    assert_eq!(tables(&out), first, "the same table");
    assert_eq!(markers(&out), done, "no job ran again");
    let listed = ok(&swarmlens(&[
        "sweep",
        "--config",
        TINY,
        "--out",
        out.to_str().unwrap(),
        "--list",
    ]));
    assert_eq!(listed.matches("\"done\":true").count(), 4, "{listed}");
}

#[test]
fn jobs_run_one_by_one_then_gathered_give_the_pools_table_byte_for_byte() {
    let dir = common::tempdir();
    let pool = dir.path().join("pool");
    run_pool(&pool, 2);
    let one = dir.path().join("one");
    let o = one.to_str().unwrap();
    // in the reverse order, as another scheduler may run them
    for job in tiny().jobs().iter().rev() {
        ok(&swarmlens(&[
            "sweep", "--config", TINY, "--out", o, "--job", &job.id,
        ]));
    }
    let csv = ok(&swarmlens(&[
        "sweep", "--config", TINY, "--out", o, "--gather",
    ]));
    assert_eq!(PathBuf::from(csv.trim()), one.join("results.csv"));
    assert_eq!(tables(&one), tables(&pool));
    // a job's networks and evaluation are the same too (but for the model's path)
    for job in tiny().jobs() {
        let read = |d: &Path, f: &str| std::fs::read(d.join("jobs").join(&job.id).join(f)).unwrap();
        for f in [
            "run/model/actor_prey.safetensors",
            "run/model/critic_predator.safetensors",
        ] {
            assert!(read(&one, f) == read(&pool, f), "{} {f}", job.id);
        }
        let eval = |d: &Path| {
            let mut v: serde_json::Value = serde_json::from_slice(&read(d, "eval.json")).unwrap();
            v["model"].take();
            v
        };
        assert_eq!(eval(&one), eval(&pool), "{}", job.id);
    }
}

#[test]
fn a_job_without_its_done_marker_runs_again() {
    let dir = common::tempdir();
    let out = dir.path().join("sweep");
    run_pool(&out, 2);
    let (first, done) = (tables(&out), markers(&out));
    let jobs = tiny().jobs();
    // job 0 stopped after its training (model written, no evaluation kept); job 3 stopped in its first
    // episode (no checkpoint yet, a partial log)
    let j0 = out.join("jobs").join(&jobs[0].id);
    std::fs::remove_file(j0.join("done.json")).unwrap();
    std::fs::write(j0.join("eval.json"), "{\"final\": {}}").unwrap();
    let j3 = out.join("jobs").join(&jobs[3].id);
    std::fs::remove_file(j3.join("done.json")).unwrap();
    std::fs::remove_dir_all(j3.join("run")).unwrap();
    std::fs::create_dir_all(j3.join("run")).unwrap();
    std::fs::write(j3.join("run/log.csv"), "episode,epsilon\n0,0.3\n").unwrap();
    assert!(!sweep::job_done(&out, &jobs[0]) && sweep::job_done(&out, &jobs[1]));
    // the table waits for them, naming them
    let o = out.to_str().unwrap();
    let g = swarmlens(&["sweep", "--config", TINY, "--out", o, "--gather"]);
    assert_eq!(g.status.code(), Some(2));
    let err = String::from_utf8_lossy(&g.stderr);
    assert!(
        err.contains("2 of 4 jobs") && err.contains(&jobs[0].id) && err.contains(&jobs[3].id),
        "{err}"
    );
    run_pool(&out, 2);
    assert_eq!(tables(&out), first);
    let now = markers(&out);
    for k in [1, 2] {
        assert_eq!(now[k], done[k], "finished job {k} not run again");
    }
    let status = |k: usize| {
        let d: serde_json::Value = serde_json::from_slice(&now[k].0).unwrap();
        d["training"].as_str().unwrap().to_string()
    };
    assert_eq!(status(0), "finished before");
    assert_eq!(status(3), "trained");
}

#[test]
fn bad_sweep_files_are_refused_naming_the_file_and_the_key() {
    let dir = common::tempdir();
    let root = common::root();
    let train = root.join("tests/data/sweep/train.toml");
    let world = root.join("tests/data/train/tiny_walled.toml");
    let head = format!(
        "train = \"{}\"\nworlds = [\"{}\"]\n",
        train.display(),
        world.display()
    );
    let cases: [(&str, String, &str); 11] = [
        (
            "missing_train",
            "train = \"nope.toml\"\nseeds = [1]\n".into(),
            "train",
        ),
        (
            "unknown_key",
            format!("{head}seeds = [1]\nrepeats = 3\n"),
            "repeats",
        ),
        ("no_seeds", format!("{head}seeds = []\n"), "seeds"),
        ("twice", format!("{head}seeds = [1, 1]\n"), "seeds"),
        ("empty_grid", format!("{head}seeds = [1]\n[grid]\n"), "grid"),
        (
            "no_values",
            format!("{head}seeds = [1]\n[grid]\nepisodes = []\n"),
            "episodes",
        ),
        (
            "nan",
            format!("{head}seeds = [1]\n[grid]\n\"learn.lr_actor\" = [1e-3, nan]\n"),
            "learn.lr_actor",
        ),
        (
            "bad_train_value",
            format!("{head}seeds = [1]\n[grid]\n\"learn.gamma\" = [2.0]\n"),
            "learn.gamma",
        ),
        (
            "unknown_world_key",
            format!("{head}seeds = [1]\n[grid]\n\"arena.radius\" = [1.0]\n"),
            "arena.radius",
        ),
        (
            "unknown_task_key",
            format!("{head}seeds = [1]\n[grid]\n\"task.speed\" = [1.0]\n"),
            "task.speed",
        ),
        (
            "no_eval_episodes",
            format!("{head}seeds = [1]\n[eval]\nepisodes = 0\n"),
            "episodes",
        ),
    ];
    for (name, text, key) in cases {
        let file = dir.path().join(format!("{name}.toml"));
        std::fs::write(&file, text).unwrap();
        assert!(Sweep::load(&file).is_err(), "{name}");
        let out = swarmlens(&[
            "sweep",
            "--config",
            file.to_str().unwrap(),
            "--out",
            dir.path().join("out").to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(2), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.starts_with("error: ")
                && err.lines().count() == 1
                && err.contains(file.to_str().unwrap())
                && err.contains(key),
            "{name}: {err}"
        );
    }
    assert!(!dir.path().join("out").exists(), "nothing written");
    // an unknown job
    let out = swarmlens(&[
        "sweep",
        "--config",
        TINY,
        "--out",
        dir.path().join("out").to_str().unwrap(),
        "--job",
        "nope",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--job"));
}

#[test]
fn the_shipped_sweeps_load() {
    let dir = common::root().join("sweeps");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        let sweep = Sweep::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(!sweep.jobs().is_empty());
        n += 1;
    }
    assert!(n >= 1);
    let seeds = Sweep::load(&dir.join("pursuit_seeds.toml")).unwrap();
    assert_eq!(seeds.jobs().len(), 10);
}

#[test]
fn the_library_pool_in_one_process_gives_the_command_lines_table() {
    // jobs side by side in this process, each on its own thread pool, with the tensor kernels' threads
    // left to their default (the command line runs them on one)
    let dir = common::tempdir();
    let (lib, cli) = (dir.path().join("lib"), dir.path().join("cli"));
    let csv = sweep::run_local(&tiny(), &lib, 2, 2).unwrap();
    assert_eq!(csv, lib.join("results.csv"));
    let o = cli.to_str().unwrap();
    ok(&swarmlens(&[
        "sweep",
        "--config",
        TINY,
        "--out",
        o,
        "--workers",
        "1",
        "--threads-per-job",
        "2",
    ]));
    assert_eq!(tables(&lib), tables(&cli));
    // and a job run alone gives its files again
    let job = &tiny().jobs()[1];
    let alone = dir.path().join("alone");
    sweep::run_job(&tiny(), job, &alone, 2).unwrap();
    assert!(sweep::job_done(&alone, job));
    let read = |d: &Path| {
        std::fs::read(
            d.join("jobs")
                .join(&job.id)
                .join("run/model/actor_prey.safetensors"),
        )
        .unwrap()
    };
    assert!(read(&alone) == read(&lib));
}
