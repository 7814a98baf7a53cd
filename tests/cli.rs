//! The command line: outputs as documented, bad input as one line on stderr and exit code 2.
mod common;

use common::swarmlens;

/// The rows of a numeric CSV file, header skipped.
fn numeric_csv(path: &std::path::Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

#[test]
fn robot_prints_the_derived_spec_as_json() {
    let out = swarmlens(&["robot", "robots/prey.urdf"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "radius",
        "mass",
        "drive",
        "max_force",
        "max_speed",
        "max_turn_rate",
        "radius_source",
    ] {
        assert!(v.get(k).is_some(), "missing key {k} in {v}");
    }
    assert_eq!(v["radius"], 0.035);
    assert_eq!(v["drive"], "unicycle");
}

#[test]
fn sim_writes_a_trajectory_inside_the_arena_and_a_summary() {
    let dir = common::tempdir();
    let out = dir.path().join("run");
    let o = swarmlens(&[
        "sim",
        "--world",
        "worlds/pursuit_open.toml",
        "--steps",
        "40",
        "--seed",
        "3",
        "--controller",
        "random",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("step,t,agent,team,x,y,theta,vx,vy"));
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 41 * 53);
    for r in &rows {
        let x: f64 = r[4].parse().unwrap();
        let y: f64 = r[5].parse().unwrap();
        assert!(
            (-1.0..1.0).contains(&x) && (-1.0..1.0).contains(&y),
            "{r:?}"
        );
    }
    assert_eq!(rows.iter().filter(|r| r[3] == "predator").count(), 41 * 3);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["steps"], 40);
    let metrics = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let header = metrics.lines().next().unwrap();
    assert!(
        header.starts_with("step,t,polarisation,")
            && header.ends_with("reward_predator,reward_prey"),
        "{header}"
    );
    assert_eq!(metrics.lines().count(), 42);
    assert_eq!(s["agents"], 53);
    // the same command again gives the same trajectory, byte for byte
    let out2 = dir.path().join("run2");
    let o = swarmlens(&[
        "sim",
        "--world",
        "worlds/pursuit_open.toml",
        "--steps",
        "40",
        "--seed",
        "3",
        "--controller",
        "random",
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert_eq!(
        csv,
        std::fs::read_to_string(out2.join("trajectory.csv")).unwrap()
    );
}

fn assert_bad_input(args: &[&str], needle: &str) {
    let o = swarmlens(args);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: not one line: {err}"
    );
    assert!(
        err.contains(needle),
        "{args:?}: {err:?} does not mention {needle:?}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_input_is_one_line_on_stderr_and_exit_code_2_without_partial_output() {
    let dir = common::tempdir();
    let out = dir.path().join("o");
    let o = out.to_str().unwrap();
    assert_bad_input(
        &["sim", "--world", "worlds/nope.toml", "--out", o],
        "worlds/nope.toml",
    );
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "[arena]\nkind = \"walled\"\nhalf_width = 1.0\nwobble = 3\n",
    )
    .unwrap();
    assert_bad_input(
        &["sim", "--world", bad.to_str().unwrap(), "--out", o],
        "wobble",
    );
    std::fs::write(&bad, "[arena]\nkind = \"walled\"\nhalf_width = nan\n").unwrap();
    assert_bad_input(
        &["sim", "--world", bad.to_str().unwrap(), "--out", o],
        "half_width",
    );
    std::fs::write(&bad, format!("[arena]\nkind = \"torus\"\nsize = 2.0\n[[population]]\nteam = \"a\"\nrobot = \"{}\"\ncount = 2\n", common::root().join("tests/data/robots-real/ROBOTIS-GIT__turtlebot3__turtlebot3_burger.urdf").display())).unwrap();
    assert_bad_input(
        &["sim", "--world", bad.to_str().unwrap(), "--out", o],
        "drive",
    );
    assert_bad_input(
        &[
            "sim",
            "--world",
            "worlds/pursuit_open.toml",
            "--controller",
            "telepathy",
            "--out",
            o,
        ],
        "telepathy",
    );
    assert_bad_input(
        &[
            "explain",
            "sgm",
            "--model",
            "models/pursuit_open",
            "--world",
            "worlds/pursuit_open.toml",
            "--band",
            "0",
            "--out",
            o,
        ],
        "band",
    );
    assert_bad_input(&["robot", "tests/data/nope.urdf"], "nope.urdf");
    assert_bad_input(&["bench", "--what", "nothing"], "nothing");
    assert!(!out.join("trajectory.csv").exists() && !out.join("summary.json").exists());
    if out.exists() {
        assert_eq!(
            std::fs::read_dir(&out).unwrap().count(),
            0,
            "partial output left behind"
        );
    }
}

#[test]
fn a_bad_value_in_a_tagged_table_names_its_table_line_and_key() {
    // `[task]` and `[arena]` are read through their `kind`, which hides the key from the TOML parser's
    // own error: the message must still name the table, the entry's line and the key.
    let dir = common::tempdir();
    let o = dir.path().join("o");
    // the star world with its robot and shape paths absolute, so that the copy reads them
    let worlds = common::root().join("worlds");
    let star = std::fs::read_to_string(worlds.join("star_assembly.toml"))
        .unwrap()
        .replace(
            "\"../robots/",
            &format!("\"{}/../robots/", worlds.display()),
        )
        .replace("\"shapes/", &format!("\"{}/shapes/", worlds.display()));
    let line_of =
        |text: &str, start: &str| text.lines().position(|l| l.starts_with(start)).unwrap() + 1;
    // `sim` of the world file `world` must fail with `want` in its one line
    let sim = |world: &std::path::Path, want: &str| {
        assert_bad_input(
            &[
                "sim",
                "--world",
                world.to_str().unwrap(),
                "--out",
                o.to_str().unwrap(),
            ],
            want,
        )
    };
    for (from, to, key) in [
        ("r_sense = 0.4", "r_sense = \"far\"", "r_sense"),
        ("n_cells = 80", "n_cells = 8.5", "n_cells"),
        ("half_width = 2.4", "half_width = [2.4]", "half_width"),
    ] {
        assert!(star.contains(from), "{from}");
        let text = star.replacen(from, to, 1);
        let bad = dir.path().join("bad.toml");
        std::fs::write(&bad, &text).unwrap();
        let table = if key == "half_width" {
            "[arena]"
        } else {
            "[task]"
        };
        sim(
            &bad,
            &format!("{table} line {}: {key}:", line_of(&text, to)),
        );
    }
    let text: String = star
        .lines()
        .filter(|l| !l.starts_with("shape ="))
        .map(|l| format!("{l}\n"))
        .collect();
    let bad = dir.path().join("missing.toml");
    std::fs::write(&bad, &text).unwrap();
    sim(
        &bad,
        &format!(
            "[task] line {}: shape: missing field",
            line_of(&text, "[task]")
        ),
    );
}

#[test]
fn obs_prints_the_layout_as_a_list_of_index_name_group() {
    let out = swarmlens(&[
        "obs",
        "--world",
        "worlds/pursuit_open.toml",
        "--team",
        "prey",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let list = v.as_array().unwrap();
    assert_eq!(list.len(), 54);
    assert_eq!(list[6]["name"], "pred0.dx");
    assert_eq!(list[6]["group"], "nearest predator position");
    assert_eq!(list[6]["index"], 6);
    assert_bad_input(
        &[
            "obs",
            "--world",
            "worlds/pursuit_open.toml",
            "--team",
            "wolves",
        ],
        "wolves",
    );
}

#[test]
fn sim_takes_one_controller_per_team() {
    let dir = common::tempdir();
    let out = dir.path().join("r");
    let o = swarmlens(&[
        "sim",
        "--world",
        "worlds/pursuit_walled.toml",
        "--steps",
        "20",
        "--controller",
        "prey=random,predator=zero",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    // zero controller on a unicycle: a_R = 0 keeps every predator's heading
    let theta = |step: &str| -> Vec<String> {
        csv.lines()
            .filter(|l| l.starts_with(&format!("{step},")) && l.contains(",predator,"))
            .map(|l| l.split(',').nth(6).unwrap().to_string())
            .collect()
    };
    assert_eq!(theta("0"), theta("20"));
    assert_bad_input(
        &[
            "sim",
            "--world",
            "worlds/pursuit_walled.toml",
            "--controller",
            "wolves=random",
            "--out",
            out.to_str().unwrap(),
        ],
        "wolves",
    );
}

#[test]
fn explain_shap_on_a_pytorch_mlp_writes_exact_values() {
    let r: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(common::root().join("tests/data/shap/reference.json")).unwrap(),
    )
    .unwrap();
    let dir = common::tempdir();
    let csv = |v: &serde_json::Value| -> String {
        v.as_array()
            .unwrap()
            .iter()
            .map(|row| {
                row.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| format!("{}", x.as_f64().unwrap()))
                    .collect::<Vec<_>>()
                    .join(",")
                    + "\n"
            })
            .collect()
    };
    std::fs::write(dir.path().join("b.csv"), csv(&r["background"])).unwrap();
    std::fs::write(dir.path().join("x.csv"), csv(&r["x"])).unwrap();
    let out = dir.path().join("out");
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let o = swarmlens(&[
        "explain",
        "shap",
        "--mlp",
        "tests/data/shap/mlp10.safetensors",
        "--background",
        &p("b.csv"),
        "--rows",
        &p("x.csv"),
        "--method",
        "exact",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let values = std::fs::read_to_string(out.join("values.csv")).unwrap();
    let mut lines = values.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 1 + 2 * 10);
    assert_eq!(
        (header[0], header[1], header[11]),
        ("row", "output0:x0", "output1:x0")
    );
    let exact = &r["exact"];
    let mut n = 0;
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let row: usize = f[0].parse().unwrap();
        for (c, name) in header.iter().enumerate().skip(1) {
            let (output, feature) = name.split_once(':').unwrap();
            let o: usize = output.trim_start_matches("output").parse().unwrap();
            let feat: usize = feature.trim_start_matches('x').parse().unwrap();
            let v: f64 = f[c].parse().unwrap();
            let want = exact[row][feat][o].as_f64().unwrap();
            assert!(
                (v - want).abs() < 1e-5,
                "row {row} x{feat} output{o}: {v} vs {want}"
            );
        }
        n += 1;
    }
    assert_eq!(n, 8);
    let features = std::fs::read_to_string(out.join("features.csv")).unwrap();
    assert_eq!(features.lines().count(), 1 + 8);
    assert!(features.starts_with("row,x0,x1,"));
    assert!(out.join("shap_summary_output0.png").exists());
    assert!(out.join("shap_top10_output0.png").exists());
    assert_bad_input(
        &[
            "explain",
            "shap",
            "--mlp",
            "tests/data/shap/mlp10.safetensors",
            "--background",
            &p("x.csv"),
            "--out",
            out.to_str().unwrap(),
        ],
        "--rows",
    );
}

#[test]
fn explain_commands_write_their_figures_from_the_shipped_models() {
    let dir = common::tempdir();
    let run = |args: &[&str], files: &[&str]| -> serde_json::Value {
        let out = dir.path().join(args[0]);
        let mut all = vec!["explain"];
        all.extend_from_slice(args);
        all.extend_from_slice(&["--out", out.to_str().unwrap()]);
        let o = swarmlens(&all);
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        for f in files {
            assert!(out.join(f).exists(), "{args:?}: {f} missing");
        }
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
    };
    // the SGM figures of the shipped pursuit model on a small grid, with a gradient and a probe state
    let sgm_args = |gradient: &'static str, state: &'static str| {
        [
            "sgm",
            "--model",
            "models/pursuit_open",
            "--world",
            "worlds/pursuit_open.toml",
            "--step",
            "20",
            "--grid",
            "40",
            "--seeds",
            "3",
            "--gradient",
            gradient,
            "--state",
            state,
        ]
    };
    // first with the defaults (the flags left off): the probes' state is fixed, the same in every cell
    let s = run(
        &sgm_args("map", "fixed")[..11],
        &[
            "arm.png",
            "arm.csv",
            "sgm.png",
            "sgm.csv",
            "sgm_seeds.csv",
            "sgm_profile.csv",
            "sgm_profile.png",
        ],
    );
    assert!(
        s["sgm_near_boundary"].as_f64().unwrap() > 0.0
            && s["sgm_elsewhere"].as_f64().unwrap() > 0.0
    );
    assert_eq!(s["state"], "fixed");
    // the statistics over seeds: one row per seed, the first the figure's own, the mean their mean
    let over = &s["over_seeds"];
    assert_eq!(over["seeds"].as_u64(), Some(3));
    let rows = numeric_csv(&dir.path().join("sgm/sgm_seeds.csv"));
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[0][0], 1.0);
    assert_eq!(rows[0][3], s["sgm_ratio"].as_f64().unwrap());
    let mean_ratio = rows.iter().map(|r| r[3]).sum::<f64>() / 3.0;
    assert!((over["sgm_ratio"]["mean"].as_f64().unwrap() - mean_ratio).abs() < 1e-12);
    assert!(
        rows.iter().any(|r| r[3] != rows[0][3]),
        "every seed gave the same map"
    );
    // the profile: 30 bins of 0.01 m from the boundary, each the mean over the seeds whose map has a cell
    // there; the summary lists the bins that have one
    let profile = numeric_csv(&dir.path().join("sgm/sgm_profile.csv"));
    assert_eq!(profile.len(), 30);
    for (b, r) in profile.iter().enumerate() {
        assert!((r[0] - 0.01 * b as f64).abs() < 1e-9 && (r[1] - r[0] - 0.01).abs() < 1e-9);
        assert!(
            r[5] <= 3.0 && (r[5] == 0.0 || r[2] >= 0.0),
            "bin {b}: {r:?}"
        );
    }
    let filled: Vec<f64> = profile
        .iter()
        .filter(|r| r[5] > 0.0)
        .map(|r| r[2])
        .collect();
    let listed: Vec<f64> = s["profile"]["mean"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(filled.len() > 10);
    assert_eq!(filled, listed);
    // probes that copy their nearest prey's state: with that state held the copied robots' seams drop
    // out, less SGM than the map's, on the same maps, and the summary says which gradient it took
    let near = run(&sgm_args("map", "nearest"), &["sgm.csv"]);
    let held = run(&sgm_args("state-held", "nearest"), &["sgm.csv"]);
    assert_eq!(
        (&near["state"], &held["state"]),
        (&"nearest".into(), &"nearest".into())
    );
    assert_eq!(held["gradient"], "state-held");
    assert_eq!(near["gradient"], "map");
    assert_eq!(held["min"], near["min"]);
    assert!(
        held["sgm_elsewhere"].as_f64().unwrap() < near["sgm_elsewhere"].as_f64().unwrap(),
        "{held} {near}"
    );
    // a state that is the same everywhere has no seams: both gradients agree, and the default is it
    let fixed = run(&sgm_args("map", "fixed"), &["sgm.csv"]);
    let fixed_held = run(&sgm_args("state-held", "fixed"), &["sgm.csv"]);
    assert_eq!(fixed["over_seeds"], fixed_held["over_seeds"]);
    assert_eq!(fixed["over_seeds"], s["over_seeds"]);
    assert_ne!(fixed["over_seeds"], near["over_seeds"]);
    let s = run(
        &[
            "voronoi",
            "--model",
            "models/pursuit_open",
            "--world",
            "worlds/pursuit_open.toml",
            "--condition",
            "move",
            "--seeds",
            "2",
            "--steps",
            "170",
        ],
        &["voronoi.png", "voronoi.csv"],
    );
    assert!(s["steady_80_120"]["mean"].as_f64().unwrap() > 0.0);
    // condition (e): the excursion while the predators act is the largest mean of steps 100-149
    let means: Vec<f64> = std::fs::read_to_string(dir.path().join("voronoi/voronoi.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    assert_eq!(means.len(), 171, "steps 0..=170");
    let peak = means[100..150].iter().copied().fold(f64::MIN, f64::max);
    assert!((s["peak_100_150"].as_f64().unwrap() - peak).abs() < 1e-6);
    assert!(s.get("steps_after_150_back_below_0.07").is_some());
    // the shipped assembly model, under the shield it is deployed with: the summary says what it ran
    let s = run(
        &[
            "critic",
            "--model",
            "models/assembly",
            "--world",
            "worlds/star_assembly.toml",
            "--set",
            "dynamics.filter.shield.range=1.01",
            "--seeds",
            "2",
            "--steps",
            "20",
            "--step",
            "10,20",
            "--grid",
            "30",
        ],
        &[
            "critic_in_out.png",
            "critic_step10.png",
            "critic_step20.png",
        ],
    );
    assert_eq!(s["set"][0], "dynamics.filter.shield.range=1.01");
    assert_eq!(s["world"], "worlds/star_assembly.toml");
    assert_eq!(s["model"], "models/assembly");
    assert_eq!(
        s["state"], "fixed",
        "the probe state the figures were made with"
    );
    let s = run(
        &[
            "fig5f",
            "--model",
            "models/pursuit_open",
            "--world",
            "worlds/pursuit_open.toml",
            "--controller-config",
            "controllers/baselines_tuned.toml",
            "--seeds",
            "2",
            "--steps",
            "140",
        ],
        &["fig5f.png", "fig5f.csv"],
    );
    for ctl in ["policy", "vicsek", "reynolds", "couzin"] {
        let c = &s["controllers"][ctl];
        assert!(c["steady_80_120"]["mean"].as_f64().unwrap() > 0.0, "{ctl}");
        assert!(c["max_after_impulse"].as_f64().unwrap() > 0.0, "{ctl}");
        assert!(c.get("steps_back_below_0.07").is_some(), "{ctl}");
    }
    let s = run(
        &[
            "confined",
            "--model",
            "models/pursuit_walled",
            "--world",
            "worlds/pursuit_walled.toml",
            "--steps",
            "12",
            "--step",
            "10",
            "--grid",
            "30",
        ],
        &["confined_critic.png", "confined_values.csv"],
    );
    let f = s["fraction_critic_above_wall_value"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&f));
    // a model of one task in a world of another is refused
    assert_bad_input(
        &[
            "explain",
            "arm",
            "--model",
            "models/assembly",
            "--world",
            "worlds/pursuit_open.toml",
            "--out",
            dir.path().join("x").to_str().unwrap(),
        ],
        "model.json",
    );
}

#[test]
fn a_bad_flag_value_names_the_flag_on_one_line_and_writes_nothing() {
    let dir = common::tempdir();
    let out = dir.path().join("o");
    let o = out.to_str().unwrap();
    let pursuit = ["--world", "worlds/pursuit_open.toml"];
    let with = |head: &[&'static str], tail: &[&str]| -> Vec<String> {
        head.iter()
            .chain(tail)
            .map(|s| s.to_string())
            .chain(["--out".to_string(), o.to_string()])
            .collect()
    };
    // `explain WHAT` of the shipped open-field model in its world, then `tail`
    let explain = |what: &'static str, tail: &[&str]| {
        with(
            &["explain", what, "--model", "models/pursuit_open"],
            &[&pursuit[..], tail].concat(),
        )
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        // a team count of 0, an unknown team and too few SHAP pairs name their flag
        (
            explain("arm", &["--grid", "4", "--count", "prey=0"]),
            "--count",
        ),
        (
            explain("arm", &["--grid", "4", "--count", "wolf=3"]),
            "--count",
        ),
        (
            explain("shap", &["--record-steps", "5", "--pairs", "0.001"]),
            "--pairs",
        ),
        // clap's own errors: one line, a negative number a bad value rather than an unknown flag
        (
            with(&["sim"], &[pursuit[0], pursuit[1], "--steps", "-5"]),
            "'--steps <STEPS>'",
        ),
        (
            vec![
                "sim".into(),
                "--world".into(),
                "worlds/pursuit_open.toml".into(),
            ],
            "--out <OUT>",
        ),
        (
            with(
                &["eval", "--model", "models/pursuit_open"],
                &[pursuit[0], pursuit[1], "--episodes", "1", "--steps", "0"],
            ),
            "--steps",
        ),
        (explain("arm", &["--step", "2", "--grid", "0"]), "--grid"),
        (
            explain("arm", &["--step", "2", "--grid", "4", "--channel", "a_X"]),
            "--channel",
        ),
        (
            explain("arm", &["--step", "2", "--grid", "4", "--noise", "nan"]),
            "--noise",
        ),
        (
            explain(
                "arm",
                &["--step", "2", "--grid", "4", "--override", "pred*.d*=nan"],
            ),
            "--override",
        ),
        (
            explain(
                "arm",
                &["--step", "2", "--grid", "4", "--without-team", "wolves"],
            ),
            "--without-team",
        ),
        (
            with(
                &[
                    "explain",
                    "shap",
                    "--mlp",
                    "tests/data/shap/mlp10.safetensors",
                ],
                &["--method", "magic"],
            ),
            "--method",
        ),
        (
            vec![
                "bench".into(),
                "--world".into(),
                "worlds/pursuit_open.toml".into(),
                "--steps".into(),
                "5".into(),
                "--threads".into(),
                "0".into(),
            ],
            "--threads",
        ),
        (
            vec![
                "tune-baselines".into(),
                "--model".into(),
                "models/pursuit_open".into(),
                pursuit[0].into(),
                pursuit[1].into(),
                "--out".into(),
                dir.path().join("t.toml").to_str().unwrap().into(),
                "--gains=-1".into(),
                "--seeds".into(),
                "1".into(),
                "--steps".into(),
                "2".into(),
            ],
            "--gains",
        ),
    ];
    for (args, needle) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_bad_input(&args, needle);
        assert!(!out.exists(), "{args:?}: left {out:?} behind");
    }
    assert!(!dir.path().join("t.toml").exists());
}

#[test]
fn explain_refuses_what_its_figure_cannot_use_before_writing_and_without_a_panic() {
    let dir = common::tempdir();
    let out = dir.path().join("o");
    let o = out.to_str().unwrap();
    let pursuit = [
        "--model",
        "models/pursuit_open",
        "--world",
        "worlds/pursuit_open.toml",
    ];
    let assembly = [
        "--model",
        "models/assembly",
        "--world",
        "worlds/star_assembly.toml",
    ];
    for (what, world, flags, needle) in [
        // these panicked (an empty list of seeds, a window past the run's end)
        (
            "voronoi",
            pursuit,
            &["--seeds", "0", "--steps", "5"][..],
            "--seeds",
        ),
        (
            "voronoi",
            pursuit,
            &["--seeds", "1", "--steps", "5"][..],
            "--steps",
        ),
        (
            "fig5f",
            pursuit,
            &["--seeds", "1", "--steps", "5"][..],
            "--steps",
        ),
        (
            "critic",
            assembly,
            &["--seeds", "0", "--steps", "5", "--grid", "4"][..],
            "--seeds",
        ),
        // these wrote some files, then failed on a figure with nothing to draw
        (
            "critic",
            assembly,
            &[
                "--seeds", "1", "--steps", "5", "--step", "2,4", "--grid", "4",
            ][..],
            "finer grid",
        ),
        (
            "critic",
            pursuit,
            &[
                "--seeds", "1", "--steps", "5", "--step", "2,4", "--grid", "30",
            ][..],
            "assembly world",
        ),
        (
            "sgm",
            assembly,
            &[
                "--seeds",
                "1",
                "--step",
                "2",
                "--grid",
                "4",
                "--channel",
                "f_x",
            ][..],
            "two predators",
        ),
    ] {
        let mut args = vec!["explain", what];
        args.extend_from_slice(&world);
        args.extend_from_slice(flags);
        args.extend_from_slice(&["--out", o]);
        assert_bad_input(&args, needle);
        assert!(!out.exists(), "{args:?}: left {out:?} behind");
    }
}

#[test]
fn bad_values_in_worlds_training_configs_and_logs_name_the_file_and_the_key() {
    let dir = common::tempdir();
    let out = dir.path().join("o");
    let o = out.to_str().unwrap();
    let root = common::root();
    let absolute = |text: &str| {
        text.replace("\"../robots/", &format!("\"{}/robots/", root.display()))
            .replace("\"shapes/", &format!("\"{}/worlds/shapes/", root.display()))
    };
    let pursuit =
        absolute(&std::fs::read_to_string(root.join("worlds/pursuit_open.toml")).unwrap());
    let star = absolute(&std::fs::read_to_string(root.join("worlds/star_assembly.toml")).unwrap());
    for (k, (text, from, to, needle)) in [
        (
            &pursuit,
            "count = 50",
            "count = 0",
            "population 1 (prey): count",
        ),
        (
            &pursuit,
            "fov_radius = 5.0",
            "fov_radius = nan",
            "task: fov_radius",
        ),
        (
            &pursuit,
            "catch_reward = 1.0",
            "catch_reward = inf",
            "task: catch_reward",
        ),
        (
            &pursuit,
            "episode_steps = 500",
            "episode_steps = 0",
            "task: episode_steps",
        ),
        (
            &star,
            "episode_steps = 300",
            "episode_steps = 0",
            "task: episode_steps",
        ),
        (&star, "dt = 0.1", "dt = 5.0", "physics: dt"),
        (&star, "substeps = 1", "substeps = 100", "physics: substeps"),
        (
            &pursuit,
            "substeps = 1",
            "substeps = 1\nrestitution = 1.5",
            "physics: restitution",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        assert!(text.contains(from), "{from}");
        let bad = dir.path().join(format!("world{k}.toml"));
        std::fs::write(&bad, text.replacen(from, to, 1)).unwrap();
        let w = bad.to_str().unwrap();
        assert_bad_input(&["sim", "--world", w, "--steps", "2", "--out", o], needle);
        assert!(!out.exists(), "{to}: left output behind");
    }
    // a training config: a NaN rate, a layer of width 0 (a panic before)
    let train = std::fs::read_to_string(root.join("models/pursuit_open/train.toml"))
        .unwrap()
        .replace(
            "\"../../worlds/pursuit_open.toml\"",
            &format!("\"{}/worlds/pursuit_open.toml\"", root.display()),
        )
        .replace("episodes = 2000", "episodes = 1")
        .replace("episode_steps = 500", "episode_steps = 2");
    for (from, to, needle) in [
        ("lr_actor = 1e-4", "lr_actor = nan", "[learn]: lr_actor"),
        ("hidden = [64, 64, 64]", "hidden = [64, 0]", "[net]: hidden"),
    ] {
        assert!(train.contains(from), "{from}");
        let cfg = dir.path().join("train.toml");
        std::fs::write(&cfg, train.replacen(from, to, 1)).unwrap();
        let c = cfg.to_str().unwrap();
        assert_bad_input(&["train", "--config", c, "--out", o], needle);
        assert!(!out.exists(), "{to}: left output behind");
    }
    // a learning curve from a log with a word where a number belongs
    let log = dir.path().join("log.csv");
    std::fs::write(
        &log,
        "episode,epsilon,updates,seconds,return_prey\n0,0.1,0,1.0,0.5\n1,abc,0,2.0,0.4\n",
    )
    .unwrap();
    let png = dir.path().join("curve.png");
    assert_bad_input(
        &[
            "curve",
            "--log",
            log.to_str().unwrap(),
            "--out",
            png.to_str().unwrap(),
        ],
        "line 3: epsilon",
    );
    assert!(!png.exists());
}

#[test]
fn a_bad_value_in_a_model_card_names_its_line_and_key_path() {
    let dir = common::tempdir();
    let model = dir.path().join("model");
    std::fs::create_dir(&model).unwrap();
    let src = common::root().join("models/pursuit_open");
    for f in std::fs::read_dir(&src).unwrap() {
        let p = f.unwrap().path();
        if p.is_file() {
            std::fs::copy(&p, model.join(p.file_name().unwrap())).unwrap();
        }
    }
    let card = std::fs::read_to_string(model.join("model.json")).unwrap();
    // the first "hidden" list is the predators' actor's (teams are in name order)
    let at = card.find("\"hidden\": [").unwrap() + "\"hidden\": [".len();
    let bad = format!("{}\"x\", {}", &card[..at], &card[at..]);
    std::fs::write(model.join("model.json"), &bad).unwrap();
    let line = bad[..at].matches('\n').count() + 1;
    let out = dir.path().join("o");
    assert_bad_input(
        &[
            "eval",
            "--model",
            model.to_str().unwrap(),
            "--world",
            "worlds/pursuit_open.toml",
            "--episodes",
            "2",
            "--out",
            out.to_str().unwrap(),
        ],
        &format!("model.json: line {line}: teams.predator.actor_net.hidden[0]: invalid type"),
    );
}

#[test]
fn set_overrides_a_world_setting_and_names_a_bad_key() {
    use swarmlens::world::World;
    let root = common::root();
    let file = root.join("worlds/star_assembly.toml");
    let plain = World::load(&file).unwrap();
    let set =
        |s: &[&str]| World::load_with(&file, &s.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    // no overrides: the file as it is, hash included
    assert_eq!(set(&[]).unwrap(), plain);
    // a filter the file does not list, a physics value and a population's count
    let w = set(&[
        "dynamics.filter.shield.range=1.01",
        "physics.dt = 0.05",
        "population.1.count=4",
    ])
    .unwrap();
    let filters = swarmlens::dynamics::DynamicsSpec::of(&w).unwrap().filter;
    assert_eq!(
        filters,
        [swarmlens::dynamics::FilterSpec::Shield(
            swarmlens::dynamics::ShieldSpec { range: 1.01 }
        )]
    );
    assert_eq!(w.spec.physics.dt, 0.05);
    // an entry changed and removed by its kind; a reward term added and changed
    let changed = set(&[
        "dynamics.filter.shield.range=1.01",
        "dynamics.filter.shield.range=1.2",
        "task.reward.difference.weight=0.5",
    ])
    .unwrap();
    assert_eq!(
        swarmlens::dynamics::DynamicsSpec::of(&changed)
            .unwrap()
            .filter,
        [swarmlens::dynamics::FilterSpec::Shield(
            swarmlens::dynamics::ShieldSpec { range: 1.2 }
        )]
    );
    let spec = swarmlens::task::TaskSpec::of(&changed).unwrap().unwrap();
    assert_eq!(
        spec.reward(),
        [swarmlens::task::reward::TermSpec::Difference(
            swarmlens::task::reward::Weight { weight: 0.5 }
        )]
    );
    let removed = set(&[
        "dynamics.filter.shield.range=1.01",
        "dynamics.filter.shield=off",
    ])
    .unwrap();
    assert!(swarmlens::dynamics::DynamicsSpec::of(&removed)
        .unwrap()
        .filter
        .is_empty());
    // a table the file leaves to its defaults is created
    let dir = common::tempdir();
    let bare = dir.path().join("bare.toml");
    let robot = root.join("robots/omni_disc.urdf");
    let text = format!(
        "[arena]\nkind = \"walled\"\nhalf_width = 1.0\n[[population]]\nname = \"a\"\nteam = \"a\"\nrobot = {:?}\ncount = 2\n",
        robot.display().to_string()
    );
    std::fs::write(&bare, text).unwrap();
    let defaults = World::load_with(&bare, &["physics.dt=0.02".to_string()]).unwrap();
    assert_eq!(defaults.spec.physics.dt, 0.02);
    assert_eq!(w.agent_count(), 15 + 4);
    assert_ne!(w.hash, plain.hash);
    // everything else as in the file
    assert_eq!(w.spec.arena, plain.spec.arena);
    assert_eq!(w.populations[0], plain.populations[0]);
    // bad keys and values: named, never a panic
    for (bad, needle) in [
        ("dynamics.filter.shield.range", "KEY=VALUE"),
        ("task.sheild_range=1.0", "sheild_range"),
        ("dynamics.filter.shield.range=3.0", "range"),
        ("dynamics.filter.shield.range=\"wide\"", "range"),
        ("dynamics.filter.sheild.range=1.0", "sheild"),
        ("dynamics.filter.shield=off", "no entry"),
        // an old flat key: refused, the new form named
        (
            "task.shield_range=1.01",
            "dynamics.filter.shield.range=1.01",
        ),
        ("nothing.here=1", "nothing"),
        ("population.7.count=1", "no index 7"),
        ("population.count=1", "give an index"),
        ("task..x=1", "dotted"),
    ] {
        let e = set(&[bad])
            .and_then(|w| swarmlens::task::Env::new(&w, 0).map(|_| ()))
            .unwrap_err()
            .to_string();
        assert!(e.contains(needle), "{bad}: {e}");
        assert!(e.contains("star_assembly.toml"), "{bad}: {e}");
    }
    // on the command line: the run uses it, records it, and a bad one is exit code 2
    let dir = common::tempdir();
    let out = dir.path().join("s");
    let o = swarmlens(&[
        "sim",
        "--world",
        "worlds/star_assembly.toml",
        "--controller",
        "zero",
        "--steps",
        "2",
        "--set",
        "population.0.count=2",
        "--set",
        "population.1.count=3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["agents"], 5);
    assert_eq!(s["set"][1], "population.1.count=3");
    // bench measures the edited world, and says so
    let o = swarmlens(&[
        "bench",
        "--what",
        "env",
        "--world",
        "worlds/star_assembly.toml",
        "--steps",
        "5",
        "--threads",
        "1",
        "--envs-per-thread",
        "1",
        "--set",
        "population.0.count=2",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let line: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).lines().next().unwrap()).unwrap();
    assert_eq!(
        (line["agents"].as_u64(), line["set"][0].as_str()),
        (Some(17), Some("population.0.count=2"))
    );
    assert_bad_input(
        &[
            "eval",
            "--world",
            "worlds/star_assembly.toml",
            "--controller",
            "zero",
            "--set",
            "task.nope=1",
            "--out",
            dir.path().join("e").to_str().unwrap(),
        ],
        "nope",
    );
}

#[test]
fn bench_rapier_measures_the_bare_engine_and_sim_and_env_their_ratio_to_it() {
    let lines = |what: &str| {
        let o = swarmlens(&[
            "bench",
            "--what",
            what,
            "--world",
            "worlds/pursuit_open.toml",
            "--world",
            "worlds/star_assembly.toml",
            "--steps",
            "4",
            "--threads",
            "1",
            "--envs-per-thread",
            "2",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
            .collect::<Vec<_>>()
    };
    let positive = |line: &serde_json::Value, key: &str| {
        let x = line[key].as_f64();
        assert!(x.is_some_and(|x| x.is_finite() && x > 0.0), "{key}: {line}");
    };
    // the torus and the walled arena, one environment and a batch of two each
    let bare = lines("rapier");
    assert_eq!(bare.len(), 4);
    for (line, (agents, envs)) in bare.iter().zip([(53, 1), (53, 2), (30, 1), (30, 2)]) {
        assert_eq!(line["what"], "rapier");
        assert_eq!(
            (line["agents"].as_u64(), line["envs"].as_u64()),
            (Some(agents), Some(envs))
        );
        assert_eq!(line["steps"], 4);
        positive(line, "agent_steps_per_s");
        positive(line, "ms_per_step");
        assert!(line["world_hash"].as_str().is_some_and(|h| h.len() == 64));
    }
    for what in ["sim", "env"] {
        let measured = lines(what);
        assert_eq!(measured.len(), 4);
        for (line, b) in measured.iter().zip(&bare) {
            assert_eq!(line["what"], what);
            assert_eq!(line["world_hash"], b["world_hash"]);
            for key in [
                "agent_steps_per_s",
                "rapier_agent_steps_per_s",
                "ratio_to_rapier",
            ] {
                positive(line, key);
            }
            let ratio = line["agent_steps_per_s"].as_f64().unwrap()
                / line["rapier_agent_steps_per_s"].as_f64().unwrap();
            assert!((line["ratio_to_rapier"].as_f64().unwrap() / ratio - 1.0).abs() < 1e-9);
        }
    }
}

#[test]
fn bench_repeat_runs_the_measurement_again_with_the_same_keys() {
    let run = |repeat: &str| {
        let o = swarmlens(&[
            "bench",
            "--what",
            "sim",
            "--world",
            "worlds/pursuit_open.toml",
            "--steps",
            "3",
            "--threads",
            "1",
            "--envs-per-thread",
            "1",
            "--repeat",
            repeat,
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
            .collect::<Vec<_>>()
    };
    let keys = |v: &serde_json::Value| v.as_object().unwrap().keys().cloned().collect::<Vec<_>>();
    let once = run("1");
    let twice = run("2");
    assert_eq!((once.len(), twice.len()), (2, 4));
    assert_eq!(
        keys(&once[0]),
        [
            "agent_steps_per_s",
            "agents",
            "envs",
            "rapier_agent_steps_per_s",
            "ratio_to_rapier",
            "set",
            "steps",
            "threads",
            "what",
            "world",
            "world_hash",
            "worst_overlap"
        ]
    );
    for (k, line) in twice.iter().enumerate() {
        assert_eq!(keys(line), keys(&once[k % 2]));
        assert_eq!(line["world_hash"], once[0]["world_hash"]);
    }
    assert_bad_input(&["bench", "--repeat", "0"], "--repeat: must be > 0");
    assert_bad_input(&["bench", "--what", "nothing"], "'--what <WHAT>'");
}

#[test]
fn sim_help_lists_every_controller_and_an_unknown_one_names_the_flag() {
    let o = swarmlens(&["sim", "--help"]);
    assert!(o.status.success());
    let help = String::from_utf8_lossy(&o.stdout);
    for c in swarmlens::registry::CONTROLLERS {
        assert!(
            help.contains(c.name) && help.contains(c.description),
            "{help}"
        );
    }
    let dir = common::tempdir();
    assert_bad_input(
        &[
            "sim",
            "--world",
            "worlds/pursuit_open.toml",
            "--controller",
            "boids",
            "--out",
            dir.path().join("o").to_str().unwrap(),
        ],
        "--controller: unknown controller \"boids\" (known: zero, random, policy",
    );
    assert_bad_input(
        &[
            "obs",
            "--world",
            "worlds/pursuit_open.toml",
            "--team",
            "wolves",
        ],
        "--team: unknown team \"wolves\"",
    );
}
