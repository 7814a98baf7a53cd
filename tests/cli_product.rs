//! The command line as a user meets it: a training run directory is not overwritten without `--force`,
//! `--resume` checks the config and says when a run is finished, `--out` is checked before the work, a
//! closed stdout ends the program quietly, help texts are plain sentences, `eval` prints a table or JSON
//! with count intervals clipped at zero, and the examples run from any directory.
mod common;

use common::swarmlens;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// stderr of `o` as text.
fn err(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `o` failed with exit code 2 and one line on stderr that contains every needle, without a panic.
fn refused(o: &std::process::Output, needles: &[&str]) {
    let e = err(o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "not one line: {e}");
    assert!(!e.contains("panicked"), "{e}");
    for n in needles {
        assert!(e.contains(n), "{e:?} does not mention {n:?}");
    }
}

/// The tiny training config, its world given by absolute path, with `from` replaced by `to`, in `dir`.
fn tiny_config(dir: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    let root = common::root();
    let text = std::fs::read_to_string(root.join("tests/data/train/tiny.toml"))
        .unwrap()
        .replace(
            "world = \"tiny_walled.toml\"",
            &format!(
                "world = \"{}\"",
                root.join("tests/data/train/tiny_walled.toml").display()
            ),
        );
    assert!(text.contains(from), "{from}");
    let path = dir.join(name);
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path
}

fn train(config: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "train",
        "--config",
        config.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    swarmlens(&args)
}

#[test]
fn train_keeps_an_existing_run_without_force_and_resume_checks_the_config() {
    let dir = common::tempdir();
    let cfg = tiny_config(dir.path(), "train.toml", "seed = 7", "seed = 7");
    let out = dir.path().join("run");
    let o = train(&cfg, &out, &[]);
    assert!(o.status.success(), "{}", err(&o));
    // the closing line: episodes, time, final metrics, where the model is
    let e = err(&o);
    let last = e.lines().last().unwrap_or("");
    assert!(
        last.starts_with("trained 8 episodes in ")
            && last.contains("mean return per agent")
            && last.contains("polarisation ")
            && last.contains(&format!("model in {}", out.join("model").display())),
        "{e}"
    );
    assert!(out.join("model/model.json").exists() && out.join("run_config.json").exists());
    let log = std::fs::read(out.join("log.csv")).unwrap();

    // the same directory again: refused, naming --out, the run untouched
    let o = train(&cfg, &out, &[]);
    refused(&o, &["--out", "already holds a training run", "--force"]);
    assert_eq!(std::fs::read(out.join("log.csv")).unwrap(), log);

    // --force starts over: it says what it removes and keeps what is not the run's
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    std::fs::create_dir_all(out.join("snapshots/ep00001")).unwrap();
    let o = train(&cfg, &out, &["--force"]);
    assert!(o.status.success(), "{}", err(&o));
    let e = err(&o);
    assert!(
        e.lines().next().unwrap().starts_with("--force: removing")
            && e.contains("log.csv")
            && e.contains("snapshots"),
        "{e}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert!(!out.join("snapshots").exists());
    // the same seed, the same run
    assert_eq!(std::fs::read(out.join("log.csv")).unwrap().len(), log.len());

    // --resume of the finished run: one line saying so, exit 0, nothing trained
    let o = train(&cfg, &out, &["--resume"]);
    assert!(o.status.success(), "{}", err(&o));
    let e = err(&o);
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert!(
        e.contains("already finished") && e.contains("8 episodes"),
        "{e}"
    );
    assert!(o.stdout.is_empty());

    // --resume with a changed learning rate: refused, naming the key and both values
    let changed = tiny_config(dir.path(), "lr.toml", "lr_actor = 1e-3", "lr_actor = 5e-4");
    let o = train(&changed, &out, &["--resume"]);
    refused(
        &o,
        &["--resume", "learn.lr_actor: 0.001 in the run, 0.0005 now"],
    );
    let other = tiny_config(
        dir.path(),
        "net.toml",
        "hidden = [32, 32]",
        "hidden = [32, 16]",
    );
    refused(
        &train(&other, &out, &["--resume"]),
        &["net.hidden: [32,32] in the run, [32,16] now"],
    );

    // raising `episodes` continues the finished run from its checkpoint
    let longer = tiny_config(dir.path(), "longer.toml", "episodes = 8", "episodes = 10");
    let o = train(&longer, &out, &["--resume"]);
    assert!(o.status.success(), "{}", err(&o));
    assert!(
        err(&o).contains("trained 2 episodes (episodes 9-10 of 10)"),
        "{}",
        err(&o)
    );
    let rows = std::fs::read_to_string(out.join("log.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows, 11, "a header and 10 episodes");

    // --resume and --force together make no sense
    let o = train(&cfg, &out, &["--resume", "--force"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn out_that_cannot_be_written_is_refused_before_the_work_naming_the_flag_and_path() {
    let dir = common::tempdir();
    let file = dir.path().join("a_file");
    std::fs::write(&file, "").unwrap();
    let bad = file.join("out");
    let b = bad.to_str().unwrap();
    let cfg = tiny_config(dir.path(), "train.toml", "seed = 7", "seed = 7");
    let pursuit = [
        "--model",
        "models/pursuit_open",
        "--world",
        "worlds/pursuit_open.toml",
    ];
    let cases: Vec<Vec<&str>> = vec![
        vec!["sim", "--world", "worlds/pursuit_open.toml", "--out", b],
        [&["eval"][..], &pursuit, &["--episodes", "1", "--out", b]].concat(),
        [
            &["explain", "arm"][..],
            &pursuit,
            &["--grid", "4", "--out", b],
        ]
        .concat(),
        vec!["train", "--config", cfg.to_str().unwrap(), "--out", b],
        vec!["study", "ablation", "--config", "nope.toml", "--out", b],
    ];
    for args in cases {
        let start = std::time::Instant::now();
        let o = swarmlens(&args);
        refused(&o, &["--out", b]);
        assert!(
            start.elapsed().as_secs_f64() < 10.0,
            "{args:?}: the work ran first"
        );
    }
    // an --out that can be written but does not exist yet is left as it was by a refused command
    let fresh = dir.path().join("fresh/deeper");
    let o = swarmlens(&[
        "eval",
        "--model",
        "models/pursuit_open",
        "--world",
        "worlds/pursuit_open.toml",
        "--episodes",
        "0",
        "--out",
        fresh.to_str().unwrap(),
    ]);
    refused(&o, &["--episodes"]);
    assert!(!dir.path().join("fresh").exists());
}

/// Spawn the binary with `args`, read `lines` lines of its stdout, close it, and return the exit status
/// and stderr.
fn with_closed_stdout(args: &[&str], lines: usize) -> (std::process::ExitStatus, String) {
    use std::io::{BufRead, Read};
    let mut child = Command::new(env!("CARGO_BIN_EXE_swarmlens"))
        .args(args)
        .current_dir(common::root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let mut reader = std::io::BufReader::new(stdout);
    for _ in 0..lines {
        let mut line = String::new();
        reader.read_line(&mut line).unwrap();
        assert!(!line.is_empty(), "{args:?}: stdout ended early");
    }
    drop(reader);
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    (child.wait().unwrap(), stderr)
}

#[test]
fn a_closed_stdout_ends_the_program_quietly() {
    #[cfg(unix)]
    use std::os::unix::process::ExitStatusExt;
    // the bench writes line after line: the second write meets the closed pipe
    for (args, lines) in [
        (
            &[
                "bench",
                "--what",
                "sim",
                "--world",
                "worlds/pursuit_open.toml",
                "--steps",
                "20",
                "--threads",
                "1",
                "--envs-per-thread",
                "1",
                "--repeat",
                "200",
            ][..],
            1,
        ),
        (&["obs", "--world", "worlds/pursuit_open.toml"][..], 0),
        (&["robot", "robots/prey.urdf"][..], 0),
    ] {
        let (status, stderr) = with_closed_stdout(args, lines);
        assert!(stderr.is_empty(), "{args:?}: {stderr}");
        #[cfg(unix)]
        let quiet = status.success() || status.signal() == Some(libc_sigpipe());
        #[cfg(not(unix))]
        let quiet = status.success();
        assert!(quiet, "{args:?}: {status:?}");
        if lines > 0 {
            // 200 runs cannot have fit in the pipe before it closed: the program did meet it
            assert!(!status.success(), "{args:?}: {status:?}");
        }
    }
}

/// SIGPIPE's number (13 on every unix this runs on).
#[cfg(unix)]
fn libc_sigpipe() -> i32 {
    13
}

/// Every subcommand of `c` (itself included), with its path of names.
fn walk(c: &clap::Command, path: String, out: &mut Vec<(String, clap::Command)>) {
    out.push((path.clone(), c.clone()));
    for s in c.get_subcommands() {
        walk(s, format!("{path} {}", s.get_name()), out);
    }
}

#[test]
fn every_help_text_is_plain_sentences() {
    let mut all = Vec::new();
    walk(&swarmlens::cli::command(), "swarmlens".into(), &mut all);
    assert!(all.len() > 20, "{} commands", all.len());
    for (path, mut c) in all {
        for help in [
            c.render_help().to_string(),
            c.render_long_help().to_string(),
        ] {
            let lower = help.to_lowercase();
            for bad in ["[`", "session", "issue ", "::"] {
                assert!(!lower.contains(bad), "`{path} --help` has {bad:?}:\n{help}");
            }
        }
    }
    // the binary prints the same: `explain` lists its figures, each with its own options
    let o = swarmlens(&["explain", "--help"]);
    assert!(o.status.success());
    let help = String::from_utf8_lossy(&o.stdout);
    for f in [
        "arm", "sgm", "voronoi", "critic", "fig5f", "confined", "shap", "ablation",
    ] {
        assert!(help.contains(&format!("  {f} ")), "{help}");
    }
    let own = |f: &str| {
        String::from_utf8_lossy(&swarmlens(&["explain", f, "--help"]).stdout).into_owned()
    };
    assert!(own("arm").contains("--channel") && !own("arm").contains("--record-steps"));
    assert!(own("shap").contains("--record-steps") && !own("shap").contains("--band"));
    assert!(own("ablation").contains("--config") && !own("ablation").contains("--grid"));
    // `bench --what` lists every measurement with its help, `sim --controller` every controller even in -h
    let bench = String::from_utf8_lossy(&swarmlens(&["bench", "--help"]).stdout).into_owned();
    for m in swarmlens::bench::Measurement::ALL {
        assert!(
            bench.contains(&format!("{}:", m.name())),
            "{}: {bench}",
            m.name()
        );
    }
    let short = String::from_utf8_lossy(&swarmlens(&["sim", "-h"]).stdout).into_owned();
    for c in swarmlens::registry::CONTROLLERS {
        assert!(short.contains(c.name), "{}: {short}", c.name);
    }
    // an unknown measurement names the flag and the known values
    let o = swarmlens(&["bench", "--what", "nothing"]);
    refused(&o, &["--what", "nothing", "critic-arm"]);
}

#[test]
fn eval_prints_a_table_or_json_and_clips_count_intervals_at_zero() {
    let dir = common::tempdir();
    let eval = |out: &str, json: bool| {
        let out = dir.path().join(out);
        let mut args = vec![
            "eval",
            "--model",
            "models/pursuit_open",
            "--world",
            "worlds/pursuit_open.toml",
            "--episodes",
            "4",
            "--steps",
            "100",
            "--controller-config",
            "controllers/baselines_tuned.toml",
            "--out",
            out.to_str().unwrap(),
        ];
        if json {
            args.push("--json");
        }
        let o = swarmlens(&args);
        assert!(o.status.success(), "{}", err(&o));
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        (String::from_utf8_lossy(&o.stdout).into_owned(), s, out)
    };
    let (json, s, out) = eval("j", true);
    let printed: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(printed, s, "--json prints summary.json");
    assert_eq!(s["controller_config"], "controllers/baselines_tuned.toml");
    let (table, s2, _) = eval("t", false);
    assert_eq!(s2["final"], s["final"]);
    assert!(serde_json::from_str::<serde_json::Value>(&table).is_err());
    let lines: Vec<&str> = table.lines().collect();
    assert!(lines[0].contains("models/pursuit_open") && lines[0].contains("4 episodes"));
    assert_eq!(lines[1], "action filters: none");
    assert!(lines[2].contains("metric") && lines[2].contains("95% interval"));
    let fin = s["final"].as_object().unwrap();
    for (k, v) in fin {
        let row = lines
            .iter()
            .find(|l| l.split_whitespace().next() == Some(k.as_str()))
            .unwrap_or_else(|| panic!("{k} missing from {table}"));
        let mean = swarmlens::stats::sig(v["mean"].as_f64().unwrap(), 3);
        assert!(row.contains(&format!("{mean} [")), "{k}: {row}");
    }
    // the intervals against the episodes' final values in metrics.csv: counts clipped at zero, the
    // others the plain t-interval
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let mut rows = csv.lines();
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = rows
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let mut clipped = 0;
    for (k, v) in fin {
        let c = header.iter().position(|h| h == k).unwrap();
        let last: Vec<f64> = rows
            .iter()
            .filter(|r| r[1] == 100.0)
            .map(|r| r[c])
            .collect();
        assert_eq!(last.len(), 4);
        let (_, lo, _) = swarmlens::stats::mean_ci(&last);
        let got = v["lo"].as_f64().unwrap();
        if swarmlens::eval::summary::COUNTS.contains(&k.as_str()) {
            assert!((got - lo.max(0.0)).abs() < 1e-5, "{k}: {got} vs {lo}");
            clipped += usize::from(lo < 0.0);
        } else {
            assert!((got - lo).abs() < 1e-5, "{k}: {got} vs {lo}");
        }
    }
    assert!(clipped > 0, "no count interval reached below zero: {s}");
    let catches = lines
        .iter()
        .find(|l| l.trim_start().starts_with("catches"))
        .unwrap();
    assert!(catches.contains("[0, "), "{catches}");
}

/// The example binaries, built beside the test binary's `swarmlens` (`cargo build --examples` with this
/// profile when they are not there or older than the test).
fn example(name: &str) -> PathBuf {
    let bin = Path::new(env!("CARGO_BIN_EXE_swarmlens"));
    let dir = bin.parent().unwrap().join("examples");
    let path = dir.join(name);
    static BUILD: std::sync::Once = std::sync::Once::new();
    BUILD.call_once(|| {
        let mut cmd = Command::new(env!("CARGO"));
        cmd.args(["build", "--examples", "--quiet"])
            .current_dir(common::root());
        if bin.parent().unwrap().file_name() == Some("release".as_ref()) {
            cmd.arg("--release");
        }
        let status = cmd.status().expect("cargo build --examples");
        assert!(status.success(), "cargo build --examples: {status}");
    });
    assert!(path.exists(), "{} missing", path.display());
    path
}

#[test]
fn every_example_runs_from_another_directory_and_takes_help() {
    let dir = common::tempdir();
    let root = common::root();
    let run = |name: &str, args: &[&str]| {
        let o = Command::new(example(name))
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(o.status.success(), "{name} {args:?}: {}", err(&o));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    for name in [
        "star_assembly",
        "letter_b_assembly",
        "pursuit_open",
        "pursuit_walled",
        "critic_spacing",
        "packing_bound",
        "sim_to_real",
    ] {
        let help = run(name, &["--help"]);
        assert!(
            help.contains("Usage:") && help.contains("--help"),
            "{name}: {help}"
        );
        assert!(!dir.path().join("runs").exists(), "{name} --help ran");
    }
    // the scene examples: the repository's world and model, the output relative to the directory
    for name in [
        "star_assembly",
        "letter_b_assembly",
        "pursuit_open",
        "pursuit_walled",
    ] {
        let out = run(name, &["--steps", "12", "--out", name]);
        assert!(out.contains(&format!("wrote {name}")), "{name}: {out}");
        let s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join(name).join("summary.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(s["steps"], 12);
        assert!(dir.path().join(name).join("run.gif").exists());
    }
    // the default output folder is under the current directory
    run("pursuit_walled", &["--steps", "3"]);
    assert!(dir.path().join("runs/pursuit_walled/summary.json").exists());
    // a relative model path is the current directory's
    let e = Command::new(example("pursuit_open"))
        .args(["--steps", "3", "--model", "models/pursuit_open"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(e.status.code(), Some(2));
    assert!(err(&e).contains("models/pursuit_open"), "{}", err(&e));
    let model = root.join("models/assembly");
    let out = run(
        "critic_spacing",
        &["--steps", "20", model.to_str().unwrap()],
    );
    assert!(out.contains("Q(away) > Q(toward)"), "{out}");
    let out = run("packing_bound", &["--moves", "2000", "--drops", "2"]);
    assert_eq!(out.matches("random sequential drops").count(), 3, "{out}");
    // sim_to_real on a log that sim wrote of Creates under a planted actuator model
    let world = root.join("tests/data/sysid/planted.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_swarmlens"))
        .args([
            "sim",
            "--world",
            world.to_str().unwrap(),
            "--controller",
            "random",
        ])
        .args([
            "--set",
            "dynamics.actuator.noise=off",
            "--steps",
            "5000",
            "--out",
            "planted",
        ])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", err(&o));
    let out = run(
        "sim_to_real",
        &[
            "--logs",
            "planted/log.csv",
            "--episodes",
            "2",
            "--steps",
            "20",
            "--out",
            "s2r",
        ],
    );
    assert!(out.matches(" s ").count() >= 9, "{out}");
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("s2r/sim_to_real.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(report["held_out"].as_array().unwrap().len(), 3);
    let delay = report["fit"]["params"]["delay_s"].as_f64().unwrap();
    assert!(
        (delay - 0.15).abs() < 0.051,
        "delay {delay} s, planted 0.15 s"
    );
    assert!(
        report["metrics"]["coverage"]["change"].as_f64().is_some(),
        "{report}"
    );
    assert!(report["world_lines"]
        .as_str()
        .unwrap()
        .contains("kind = \"delay\""));
}
