//! The trajectory log readers and writer (`swarmlens::log`): each reader on its fixture in
//! `tests/data/logs/` (see its README), the clock rules (gaps and repeated stamps reported, backwards time
//! refused with the line), units, the canonical CSV's exact round trip, and `swarmlens log` from the
//! command line.

use std::path::{Path, PathBuf};
use std::process::Command;
use swarmlens::log::{
    self, Commands, Format, LengthUnit, LoadOptions, LogIssue, Plane, Sample, Track, Trajectory,
};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/logs")
        .join(name)
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn gaps(t: &Trajectory) -> Vec<(&str, f64, f64, Option<usize>)> {
    t.issues
        .iter()
        .filter_map(|i| match i {
            LogIssue::Gap { id, from, to, line } => Some((id.as_str(), *from, *to, *line)),
            _ => None,
        })
        .collect()
}

fn duplicates(t: &Trajectory) -> Vec<(&str, f64, Option<usize>)> {
    t.issues
        .iter()
        .filter_map(|i| match i {
            LogIssue::Duplicate { id, t, line } => Some((id.as_str(), *t, *line)),
            _ => None,
        })
        .collect()
}

fn units(t: &Trajectory) -> Vec<&str> {
    t.issues
        .iter()
        .filter_map(|i| match i {
            LogIssue::Units { message } => Some(message.as_str()),
            _ => None,
        })
        .collect()
}

fn track<'a>(t: &'a Trajectory, id: &str) -> &'a Track {
    t.track(id)
        .unwrap_or_else(|| panic!("no track {id} in {:?}", t.tracks))
}

#[test]
fn canonical_csv_reports_the_duplicate_and_the_gap() {
    let t = log::read_csv(data("canonical.csv")).unwrap();
    assert_eq!(t.commands, Commands::Unicycle);
    assert_eq!(t.tracks.len(), 2);
    let a = track(&t, "a");
    assert_eq!(a.samples.len(), 5, "the repeated t = 0.2 is dropped");
    assert_eq!(a.samples[2].x, 0.02, "the first sample at t = 0.2 is kept");
    assert_eq!(a.samples[1].cmd, [0.1, 0.1, 0.0]);
    assert_eq!(track(&t, "b").samples.len(), 3);
    assert_eq!(duplicates(&t), vec![("a", 0.2, Some(7))]);
    assert_eq!(gaps(&t), vec![("a", 0.3, 1.0, Some(9))]);
}

#[test]
fn canonical_csv_round_trips_bit_for_bit() {
    let s = |t: f64, x: f64, theta: f64, cmd: [f64; 3]| Sample {
        t,
        x,
        y: -x / 3.0,
        theta,
        cmd,
    };
    for commands in [Commands::None, Commands::Unicycle, Commands::Holonomic] {
        let width = commands.columns().len();
        let cmd = |c: [f64; 3]| {
            let mut k = [0.0; 3];
            k[..width].copy_from_slice(&c[..width]);
            k
        };
        let traj = Trajectory {
            source: PathBuf::from("x.csv"),
            commands,
            tracks: vec![
                Track {
                    id: "robot 1".into(),
                    samples: vec![
                        s(
                            1.0e9 + 0.1,
                            0.1 + 0.2,
                            std::f64::consts::PI,
                            cmd([1e-300, -0.0, 7.0]),
                        ),
                        s(
                            1.0e9 + 0.2,
                            1.0 / 3.0,
                            -std::f64::consts::PI + 1e-15,
                            cmd([5e-324, 1e300, 2.0f64.sqrt()]),
                        ),
                        s(
                            1.0e9 + 0.3,
                            -0.0,
                            1e-17,
                            cmd([f64::MAX, f64::MIN_POSITIVE, -1.0 / 7.0]),
                        ),
                    ],
                },
                Track {
                    id: "b".into(),
                    samples: vec![s(0.0, 2.5, 0.0, [0.0; 3])],
                },
            ],
            issues: vec![],
        };
        let text = log::to_csv(&traj).unwrap();
        let back = log::csv::parse_csv(Path::new("x.csv"), &text).unwrap();
        assert_eq!(back.commands, commands);
        assert_eq!(back.tracks.len(), traj.tracks.len());
        for (a, b) in traj.tracks.iter().zip(&back.tracks) {
            assert_eq!(a.id, b.id);
            assert_eq!(a.samples.len(), b.samples.len());
            for (p, q) in a.samples.iter().zip(&b.samples) {
                let bits = |s: &Sample| {
                    [s.t, s.x, s.y, s.theta, s.cmd[0], s.cmd[1], s.cmd[2]].map(f64::to_bits)
                };
                assert_eq!(bits(p), bits(q), "{commands:?}: {text}");
            }
        }
        assert_eq!(log::to_csv(&back).unwrap(), text);
    }
}

#[test]
fn canonical_csv_columns_in_any_order_and_unknown_columns_refused() {
    let text = "# comment\nid,omega,vy,t,theta,y,x,vx\nr,0.5,0.25,1,0.1,2,3,1.5\n";
    let t = log::csv::parse_csv(Path::new("m.csv"), text).unwrap();
    assert_eq!(t.commands, Commands::Holonomic);
    let s = track(&t, "r").samples[0];
    assert_eq!((s.t, s.x, s.y, s.theta), (1.0, 3.0, 2.0, 0.1));
    assert_eq!(s.cmd, [1.5, 0.25, 0.5]);
    let e = log::csv::parse_csv(Path::new("m.csv"), "t,id,x,y,theta,omgea\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("m.csv:1") && e.contains("omgea"), "{e}");
    let e = log::csv::parse_csv(Path::new("m.csv"), "t,id,x,y,theta,v\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("m.csv:1") && e.contains("commands"), "{e}");
}

#[test]
fn nan_in_a_numeric_field_is_an_error_naming_line_and_column() {
    let text = "t,id,x,y,theta\n0,a,0,0,0\n0.1,a,0,NaN,0\n";
    let e = log::csv::parse_csv(Path::new("n.csv"), text)
        .unwrap_err()
        .to_string();
    assert!(e.contains("n.csv:3") && e.contains(": y:"), "{e}");
}

#[test]
fn backwards_time_is_an_error_naming_file_and_line() {
    let e = log::read_csv(data("backwards.csv"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("backwards.csv:5"), "{e}");
    assert!(e.contains("backwards") && e.contains("line 4"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let gt = dir.path().join("Robot9_Groundtruth.dat");
    std::fs::write(&gt, "1.0 0 0 0\n2.0 0 0 0\n1.5 0 0 0\n").unwrap();
    std::fs::write(dir.path().join("Robot9_Odometry.dat"), "1.0 0 0\n").unwrap();
    let e = log::read_mrclam(&gt).unwrap_err().to_string();
    assert!(e.contains("Robot9_Groundtruth.dat:3"), "{e}");
}

#[test]
fn missing_file_is_an_io_error_naming_the_path() {
    let p = data("no_such_log.csv");
    let e = log::load(&p, &LoadOptions::default()).unwrap_err();
    assert!(matches!(e, swarmlens::Error::Io { .. }), "{e:?}");
    assert!(e.to_string().contains("no_such_log.csv"), "{e}");
}

#[test]
fn mrclam_poses_carry_the_odometry_in_force() {
    let t = log::read_mrclam(data("mrclam/Robot1_Groundtruth.dat")).unwrap();
    assert_eq!(t.commands, Commands::Unicycle);
    let r = track(&t, "Robot1");
    let cmds: Vec<[f64; 3]> = r.samples.iter().map(|s| s.cmd).collect();
    assert_eq!(r.samples.len(), 7, "8 rows, one repeated stamp dropped");
    assert_eq!(cmds[0], [0.0; 3], "zero before the first odometry line");
    assert_eq!(cmds[1], [0.1, 0.1, 0.0]);
    assert_eq!(cmds[2], [0.1, 0.1, 0.0]);
    assert_eq!(cmds[3], [0.05, -0.2, 0.0], "in force from its own time on");
    assert_eq!(cmds[6], [0.05, -0.2, 0.0]);
    assert_eq!(duplicates(&t), vec![("Robot1", 10.02, Some(6))]);
    assert_eq!(gaps(&t), vec![("Robot1", 10.04, 10.2, Some(9))]);
    assert!(
        units(&t).iter().any(|m| m.contains("in m")),
        "{:?}",
        t.issues
    );
}

#[test]
fn mrclam_directory_reads_every_robot_in_order() {
    let t = log::load(data("mrclam"), &LoadOptions::default()).unwrap();
    let ids: Vec<&str> = t.tracks.iter().map(|t| t.id.as_str()).collect();
    assert_eq!(ids, ["Robot1", "Robot2"]);
    let r2 = track(&t, "Robot2");
    assert_eq!(r2.samples.len(), 3);
    assert!(close(
        r2.samples[0].theta,
        3.5 - 2.0 * std::f64::consts::PI,
        1e-12
    ));
    assert_eq!(
        r2.samples[2].theta, -3.09,
        "an in-range heading is kept as read"
    );
    assert!(r2.samples.iter().all(|s| s.cmd == [0.1, 0.0, 0.0]));
    let same = log::read_mrclam(data("mrclam/Robot2_Odometry.dat")).unwrap();
    assert_eq!(same.tracks[0], *r2, "found from the odometry file too");
}

#[test]
fn optitrack_mm_export_scaled_mapped_to_the_plane_and_occlusion_reported() {
    let t = log::load(data("optitrack_mm.csv"), &LoadOptions::default()).unwrap();
    assert_eq!(t.commands, Commands::None);
    let ids: Vec<&str> = t.tracks.iter().map(|t| t.id.as_str()).collect();
    assert_eq!(ids, ["rover", "box"], "rigid bodies only, in header order");
    let rover = track(&t, "rover");
    assert_eq!(rover.samples.len(), 8);
    for (k, s) in rover.samples.iter().enumerate() {
        // moves along +X (10 mm a frame) at Z = -100 mm, turns 0.1 rad a frame about +Y
        assert!(close(s.t, 0.01 * k as f64, 1e-12));
        assert!(close(s.x, 0.01 * k as f64, 1e-9), "{s:?}");
        assert!(close(s.y, 0.1, 1e-9), "plane y = -Z: {s:?}");
        assert!(
            close(s.theta, 0.1 * k as f64, 1e-5),
            "counter-clockwise: {s:?}"
        );
    }
    let b = track(&t, "box");
    assert_eq!(b.samples.len(), 6, "two occluded frames");
    assert!(close(b.samples[0].x, 0.5, 1e-12) && close(b.samples[0].y, -0.3, 1e-12));
    assert_eq!(gaps(&t), vec![("box", 0.02, 0.05, Some(13))]);
    assert!(
        units(&t)
            .iter()
            .any(|m| m.contains("Millimeters") && m.contains("scaled to m")),
        "{:?}",
        t.issues
    );
}

#[test]
fn optitrack_z_up_plane_and_caller_units() {
    let opts = LoadOptions {
        plane: Plane::XY,
        units: Some(LengthUnit::Meters),
        ..LoadOptions::default()
    };
    let t = log::read_optitrack(data("optitrack_mm.csv"), &opts).unwrap();
    let rover = track(&t, "rover");
    // Z up: plane (X, Y); the rotation about Y turns the body's +X out of the XY plane, not about Z
    assert!(close(rover.samples[3].x, 30.0, 1e-9) && close(rover.samples[3].y, 50.0, 1e-9));
    assert!(rover.samples.iter().all(|s| close(s.theta, 0.0, 1e-9)));
    assert!(
        units(&t).iter().any(|m| m.contains("caller")),
        "{:?}",
        t.issues
    );
}

#[test]
fn mcap_from_an_independent_writer_decodes_to_the_expected_poses_and_commands() {
    let t = log::load(data("ros2.mcap"), &LoadOptions::default()).unwrap();
    let want = log::read_csv(data("ros2_expected.csv")).unwrap();
    assert_eq!(
        t.commands,
        Commands::Holonomic,
        "robot2 commands a sideways velocity"
    );
    assert_eq!(want.commands, Commands::Holonomic);
    let ids: Vec<&str> = t.tracks.iter().map(|t| t.id.as_str()).collect();
    assert_eq!(ids, ["robot1", "robot2"]);
    for w in &want.tracks {
        let got = track(&t, &w.id);
        assert_eq!(got.samples.len(), w.samples.len(), "{}", w.id);
        for (g, e) in got.samples.iter().zip(&w.samples) {
            assert_eq!(g.t, e.t, "stamps: {g:?} {e:?}");
            assert_eq!((g.x, g.y), (e.x, e.y));
            assert!(close(g.theta, e.theta, 1e-12), "{g:?} {e:?}");
            for k in 0..3 {
                assert!(close(g.cmd[k], e.cmd[k], 1e-12), "{g:?} {e:?}");
            }
        }
    }
    assert_eq!(duplicates(&t).len(), 1);
    assert_eq!(duplicates(&t)[0].0, "robot1");
    assert!(close(duplicates(&t)[0].1, 100.4, 1e-9));
    let g = gaps(&t);
    assert_eq!(g.len(), 1, "{g:?}");
    assert_eq!(g[0].0, "robot2");
    assert!(
        close(g[0].1, 100.503, 1e-9) && close(g[0].2, 101.203, 1e-9),
        "{g:?}"
    );
    assert!(units(&t).iter().any(|m| m.contains("REP 103")));
}

#[test]
fn mcap_topic_options_choose_and_check_topics() {
    let opts = LoadOptions {
        pose_topics: vec!["/robot2/odom".into()],
        cmd_topics: vec!["/robot1/cmd_vel".into()],
        ..LoadOptions::default()
    };
    let t = log::read_mcap(data("ros2.mcap"), &opts).unwrap();
    assert_eq!(t.tracks.len(), 1);
    assert_eq!(
        t.commands,
        Commands::Unicycle,
        "robot2's sideways commands not read"
    );
    assert!(t.tracks[0].samples.iter().all(|s| s.cmd == [0.0; 3]));
    let opts = LoadOptions {
        pose_topics: vec!["/robot3/pose".into()],
        ..LoadOptions::default()
    };
    let e = log::read_mcap(data("ros2.mcap"), &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("/robot3/pose") && e.contains("not in the bag"),
        "{e}"
    );
}

#[test]
fn load_detects_each_format() {
    let d = |p: &str| log::detect(&data(p)).unwrap();
    assert_eq!(d("canonical.csv"), Format::Csv);
    assert_eq!(d("optitrack_mm.csv"), Format::Optitrack);
    assert_eq!(d("ros2.mcap"), Format::Mcap);
    assert_eq!(d("mrclam/Robot1_Groundtruth.dat"), Format::Mrclam);
    assert_eq!(d("mrclam"), Format::Mrclam);
}

#[test]
fn caller_units_scale_a_canonical_log() {
    let opts = LoadOptions {
        units: Some(LengthUnit::Millimeters),
        ..LoadOptions::default()
    };
    let t = log::load(data("canonical.csv"), &opts).unwrap();
    let b = track(&t, "b").samples[1];
    assert!(close(b.y, 0.00102, 1e-15) && close(b.cmd[0], 0.0002, 1e-15));
    assert_eq!(b.cmd[1], -0.5, "omega unscaled");
    assert!(units(&t).iter().any(|m| m.contains("mm")));
}

fn swarmlens(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_swarmlens"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn cli_malformed_log_exits_2_naming_file_and_line() {
    let bad = data("bad_row.csv");
    let out = swarmlens(&["log".as_ref(), "--in".as_ref(), bad.as_os_str()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad_row.csv:4") && err.contains(": x:"),
        "{err}"
    );
}

#[test]
fn cli_summarises_reports_and_writes_canonical_csv() {
    let dir = tempfile::tempdir().unwrap();
    let out_csv = dir.path().join("out.csv");
    let input = data("ros2.mcap");
    let out = swarmlens(&[
        "log".as_ref(),
        "--in".as_ref(),
        input.as_os_str(),
        "--out".as_ref(),
        out_csv.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("robot1: 10 samples") && stdout.contains("holonomic"),
        "{stdout}"
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("gap") && stderr.contains("repeated"),
        "{stderr}"
    );
    let written = log::read_csv(&out_csv).unwrap();
    let read = log::load(&input, &LoadOptions::default()).unwrap();
    assert_eq!(written.tracks, read.tracks);
}

#[test]
fn optitrack_without_length_units_or_with_euler_rotations_is_refused() {
    let text = std::fs::read_to_string(data("optitrack_mm.csv")).unwrap();
    let opts = LoadOptions::default();
    let p = Path::new("take.csv");
    let no_units = text.replace(",Length Units,Millimeters", "");
    let e = log::optitrack::parse_optitrack(p, &no_units, &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("take.csv:1") && e.contains("Length Units"),
        "{e}"
    );
    let mm = LoadOptions {
        units: Some(LengthUnit::Millimeters),
        ..LoadOptions::default()
    };
    let t = log::optitrack::parse_optitrack(p, &no_units, &mm).unwrap();
    assert!(close(track(&t, "rover").samples[1].x, 0.01, 1e-9));
    let euler = text.replace("Rotation Type,Quaternion", "Rotation Type,XYZ");
    let e = log::optitrack::parse_optitrack(p, &euler, &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("Rotation Type") && e.contains("Quaternion"),
        "{e}"
    );
}

/// A bag holding the fixture's first `/robot1/pose` message, its bytes changed by `edit`.
fn bag_with_edited_pose(dir: &Path, edit: impl Fn(&mut Vec<u8>)) -> PathBuf {
    let bytes = std::fs::read(data("ros2.mcap")).unwrap();
    let msg = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == "/robot1/pose")
        .unwrap();
    let schema = msg.channel.schema.clone().unwrap();
    let mut data = msg.data.to_vec();
    edit(&mut data);
    let path = dir.join("edited.mcap");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(&path).unwrap(),
    ))
    .unwrap();
    let sid = w
        .add_schema(&schema.name, &schema.encoding, &schema.data)
        .unwrap();
    let cid = w
        .add_channel(sid, "/robot1/pose", "cdr", &Default::default())
        .unwrap();
    let header = mcap::records::MessageHeader {
        channel_id: cid,
        sequence: 0,
        log_time: msg.log_time,
        publish_time: msg.log_time,
    };
    w.write_to_known_channel(&header, &data).unwrap();
    w.finish().unwrap();
    path
}

#[test]
fn mcap_corrupt_messages_are_errors_naming_the_message() {
    let dir = tempfile::tempdir().unwrap();
    let opts = LoadOptions::default();
    // CDR little endian: encapsulation (4), stamp (8), frame_id "map" (4 + 4), then position.x (8)
    let ok = bag_with_edited_pose(dir.path(), |_| {});
    assert_eq!(
        log::read_mcap(&ok, &opts).unwrap().tracks[0].samples.len(),
        1
    );
    let nan = bag_with_edited_pose(dir.path(), |d| {
        d[20..28].copy_from_slice(&f64::NAN.to_le_bytes())
    });
    let e = log::read_mcap(&nan, &opts).unwrap_err().to_string();
    assert!(
        e.contains("message 1 on /robot1/pose") && e.contains("pose.position.x"),
        "{e}"
    );
    let long = bag_with_edited_pose(dir.path(), |d| {
        d[12..16].copy_from_slice(&u32::MAX.to_le_bytes())
    });
    let e = log::read_mcap(&long, &opts).unwrap_err().to_string();
    assert!(
        e.contains("message 1 on /robot1/pose") && e.contains("cannot decode"),
        "{e}"
    );
    let cut = bag_with_edited_pose(dir.path(), |d| d.truncate(30));
    let e = log::read_mcap(&cut, &opts).unwrap_err().to_string();
    assert!(e.contains("cannot decode"), "{e}");
}
