//! ROS 2 bags in MCAP: poses from `geometry_msgs/msg/PoseStamped` and `nav_msgs/msg/Odometry` topics,
//! commands from `geometry_msgs/msg/Twist` and `geometry_msgs/msg/TwistStamped` topics, CDR-encoded.
//!
//! A topic belongs to the robot its first name segment names (`/robot1/pose` and `/robot1/cmd_vel` to
//! `robot1`); a topic with one segment (`/pose`) to a robot named after the file. Each robot has at most
//! one pose topic and one command topic: [`LoadOptions::pose_topics`] and [`LoadOptions::cmd_topics`]
//! choose them where a bag has more (an `Odometry`'s twist is never read as a command). Times are the
//! header stamps of stamped messages (their log times where a topic's stamps are zero, never set by its
//! publisher; reported) and the log time of a `Twist`. The heading is the yaw of the
//! orientation quaternion (about +z). Units follow ROS REP 103 (m, rad, m/s, rad/s), reported as an issue.
//!
//! Commands are `Twist.linear.x` and `Twist.angular.z`, a unicycle's `v, omega`; if any command in the
//! bag has a non-zero `linear.y`, the whole log's commands are holonomic: each sample's body-frame
//! `(linear.x, linear.y)` rotated into the world frame by the sample's heading `theta`, `vx = cos(theta) x -
//! sin(theta) y`, `vy = sin(theta) x + cos(theta) y`, with `omega = angular.z`.

use super::clock::Tracks;
use super::{heading, Commands, LoadOptions, Sample, Trajectory};
use crate::error::{Context, Error, Result};
use serde::Deserialize;
use std::collections::HashMap;
use std::path::Path;

#[derive(Deserialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

#[derive(Deserialize)]
struct Header {
    stamp: Time,
    /// Not used (CDR is positional; the name says what the bytes are).
    _frame_id: String,
}

#[derive(Deserialize)]
struct Vector3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Deserialize)]
struct Quaternion {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Deserialize)]
struct Pose {
    position: Vector3,
    orientation: Quaternion,
}

#[derive(Deserialize)]
struct PoseStamped {
    header: Header,
    pose: Pose,
}

/// The start of `nav_msgs/msg/Odometry`: the pose's covariance and the twist after it are not read.
#[derive(Deserialize)]
struct OdometryStart {
    header: Header,
    /// Not used.
    _child_frame_id: String,
    pose: Pose,
}

#[derive(Deserialize)]
struct Twist {
    linear: Vector3,
    angular: Vector3,
}

#[derive(Deserialize)]
struct TwistStamped {
    header: Header,
    twist: Twist,
}

/// What a topic carries.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Pose,
    Command,
}

/// One command: time, body-frame linear x and y, angular z.
struct Command {
    t: f64,
    vx: f64,
    vy: f64,
    wz: f64,
}

fn stamp_seconds(t: &Time) -> f64 {
    f64::from(t.sec) + f64::from(t.nanosec) * 1e-9
}

/// A stamped message's time: its header stamp, or its log time where the stamp was never set (zero),
/// which is reported once per topic.
fn stamped_time(
    stamp: &Time,
    log_time: u64,
    topic: &str,
    unstamped: &mut Vec<String>,
    tracks: &mut Tracks,
) -> f64 {
    if stamp.sec != 0 || stamp.nanosec != 0 {
        return stamp_seconds(stamp);
    }
    if !unstamped.iter().any(|t| t == topic) {
        unstamped.push(topic.to_string());
        tracks.note(format!(
            "ROS 2: {topic} has zero header stamps; their log times used instead"
        ));
    }
    ns_seconds(log_time)
}

fn ns_seconds(ns: u64) -> f64 {
    (ns / 1_000_000_000) as f64 + (ns % 1_000_000_000) as f64 * 1e-9
}

/// Whether the `count` strings that follow a message's leading header stamp (the header's `frame_id`, then
/// e.g. an `Odometry`'s `child_frame_id`) fit in the message. The CDR decoder allocates a string's stated
/// length before reading it, so a corrupt length is refused here rather than allocated.
fn strings_fit(data: &[u8], count: usize) -> bool {
    let little = data.get(1).is_some_and(|&b| b & 1 == 1);
    let mut pos: usize = 4 + 8; // the encapsulation header, then the stamp's sec and nanosec
    for _ in 0..count {
        pos = 4 + (pos - 4).div_ceil(4) * 4;
        let Some(bytes) = data.get(pos..pos + 4) else {
            return false;
        };
        let b = [bytes[0], bytes[1], bytes[2], bytes[3]];
        let len = if little {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        } as usize;
        pos += 4;
        if len > data.len() - pos {
            return false;
        }
        pos += len;
    }
    true
}

/// The robot a topic belongs to: its first segment, or `fallback` for a one-segment topic.
fn robot_of(topic: &str, fallback: &str) -> String {
    let parts: Vec<&str> = topic.split('/').filter(|p| !p.is_empty()).collect();
    if parts.len() >= 2 {
        parts[0].to_string()
    } else {
        fallback.to_string()
    }
}

/// Read a ROS 2 bag in MCAP; `opts.pose_topics` and `opts.cmd_topics` choose its topics (empty: all of
/// the known types).
pub fn read_mcap(path: impl AsRef<Path>, opts: &LoadOptions) -> Result<Trajectory> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).at(path)?;
    let fallback = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "robot".into());
    let stream = ::mcap::MessageStream::new(&bytes)
        .map_err(|e| Error::input(path, "MCAP", "file", e.to_string()))?;
    let mut tracks = Tracks::default();
    tracks.note(
        "ROS 2 (REP 103): positions in m, headings in rad (yaw about +z), commands in m/s and rad/s; \
         header stamps for stamped messages, log time for Twist"
            .to_string(),
    );
    // robot -> its pose topic, its command topic
    let mut chosen: HashMap<(String, bool), String> = HashMap::new();
    let mut cmds: HashMap<String, Vec<Command>> = HashMap::new();
    let mut seen_topics: Vec<String> = Vec::new();
    let mut unstamped: Vec<String> = Vec::new();
    for (i, msg) in stream.enumerate() {
        let record = i + 1;
        let msg = msg.map_err(|e| {
            Error::input(path, format!("message {record}"), "record", e.to_string())
        })?;
        let topic = msg.channel.topic.as_str();
        if !seen_topics.iter().any(|t| t == topic) {
            seen_topics.push(topic.to_string());
        }
        let schema = msg
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.as_str())
            .unwrap_or("");
        let kind = match schema {
            "geometry_msgs/msg/PoseStamped" | "nav_msgs/msg/Odometry" => Kind::Pose,
            "geometry_msgs/msg/Twist" | "geometry_msgs/msg/TwistStamped" => Kind::Command,
            _ => continue,
        };
        let wanted = match kind {
            Kind::Pose => &opts.pose_topics,
            Kind::Command => &opts.cmd_topics,
        };
        if !wanted.is_empty() && !wanted.iter().any(|t| t == topic) {
            continue;
        }
        let context = format!("message {record} on {topic}");
        if msg.channel.message_encoding != "cdr" {
            return Err(Error::input(
                path,
                &context,
                "encoding",
                format!(
                    "message encoding {:?}, expected cdr",
                    msg.channel.message_encoding
                ),
            ));
        }
        let robot = robot_of(topic, &fallback);
        let key = (robot.clone(), kind == Kind::Pose);
        match chosen.get(&key) {
            Some(t) if t != topic => {
                let (what, flag) = match kind {
                    Kind::Pose => ("pose", "--pose-topic"),
                    Kind::Command => ("command", "--cmd-topic"),
                };
                return Err(Error::input(
                    path,
                    format!("robot {robot}"),
                    "topics",
                    format!("two {what} topics, {t} and {topic}: choose one ({flag})"),
                ));
            }
            Some(_) => {}
            None => {
                chosen.insert(key, topic.to_string());
            }
        }
        let bad =
            |e: cdr::Error| Error::input(path, &context, schema, format!("cannot decode: {e}"));
        let strings = match schema {
            "nav_msgs/msg/Odometry" => 2,
            "geometry_msgs/msg/Twist" => 0,
            _ => 1,
        };
        if !strings_fit(&msg.data, strings) {
            return Err(Error::input(
                path,
                &context,
                schema,
                "cannot decode: a string longer than the message",
            ));
        }
        let num = |field: &str, v: f64| {
            if v.is_finite() {
                Ok(v)
            } else {
                Err(Error::input(
                    path,
                    &context,
                    field,
                    format!("{v} is not a finite number"),
                ))
            }
        };
        match schema {
            "geometry_msgs/msg/PoseStamped" | "nav_msgs/msg/Odometry" => {
                let (header, pose) = if schema == "nav_msgs/msg/Odometry" {
                    let m: OdometryStart = cdr::deserialize(&msg.data).map_err(bad)?;
                    (m.header, m.pose)
                } else {
                    let m: PoseStamped = cdr::deserialize(&msg.data).map_err(bad)?;
                    (m.header, m.pose)
                };
                let t = stamped_time(
                    &header.stamp,
                    msg.log_time,
                    topic,
                    &mut unstamped,
                    &mut tracks,
                );
                let q = &pose.orientation;
                let x = num("pose.position.x", pose.position.x)?;
                let y = num("pose.position.y", pose.position.y)?;
                let _ = num("pose.position.z", pose.position.z)?;
                for (f, v) in [("x", q.x), ("y", q.y), ("z", q.z), ("w", q.w)] {
                    num(&format!("pose.orientation.{f}"), v)?;
                }
                if q.x == 0.0 && q.y == 0.0 && q.z == 0.0 && q.w == 0.0 {
                    return Err(Error::input(
                        path,
                        &context,
                        "pose.orientation",
                        "zero quaternion",
                    ));
                }
                let yaw =
                    (2.0 * (q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z));
                let s = Sample {
                    t,
                    x,
                    y,
                    theta: heading(yaw),
                    cmd: [0.0; 3],
                };
                tracks.push(&robot, record, s).map_err(|b| {
                    Error::input(
                        path,
                        &context,
                        "header.stamp",
                        format!(
                            "time goes backwards: {t} s after {} s (message {})",
                            b.prev_t, b.prev_at
                        ),
                    )
                })?;
            }
            _ => {
                let (t, tw) = if schema == "geometry_msgs/msg/TwistStamped" {
                    let m: TwistStamped = cdr::deserialize(&msg.data).map_err(bad)?;
                    let t = stamped_time(
                        &m.header.stamp,
                        msg.log_time,
                        topic,
                        &mut unstamped,
                        &mut tracks,
                    );
                    (t, m.twist)
                } else {
                    let m: Twist = cdr::deserialize(&msg.data).map_err(bad)?;
                    (ns_seconds(msg.log_time), m)
                };
                let c = Command {
                    t,
                    vx: num("linear.x", tw.linear.x)?,
                    vy: num("linear.y", tw.linear.y)?,
                    wz: num("angular.z", tw.angular.z)?,
                };
                let list = cmds.entry(robot).or_default();
                if let Some(last) = list.last().filter(|l| l.t > t) {
                    return Err(Error::input(
                        path,
                        &context,
                        "time",
                        format!("time goes backwards: {t} s after {} s", last.t),
                    ));
                }
                list.push(c);
            }
        }
    }
    for t in opts.pose_topics.iter().chain(&opts.cmd_topics) {
        if !seen_topics.contains(t) {
            return Err(Error::input(
                path,
                "topics",
                t,
                format!("not in the bag (topics: {})", seen_topics.join(", ")),
            ));
        }
    }
    let commands = if cmds.values().flatten().any(|c| c.vy != 0.0) {
        Commands::Holonomic
    } else if cmds.values().any(|c| !c.is_empty()) {
        Commands::Unicycle
    } else {
        Commands::None
    };
    let mut traj = tracks.finish(path.to_path_buf(), commands);
    for track in &mut traj.tracks {
        let Some(list) = cmds.get(&track.id) else {
            continue;
        };
        for s in &mut track.samples {
            let k = list.partition_point(|c| c.t <= s.t);
            let Some(c) = k.checked_sub(1).and_then(|k| list.get(k)) else {
                continue;
            };
            s.cmd = match commands {
                Commands::Holonomic => {
                    let (sin, cos) = s.theta.sin_cos();
                    [cos * c.vx - sin * c.vy, sin * c.vx + cos * c.vy, c.wz]
                }
                _ => [c.vx, c.wz, 0.0],
            };
        }
    }
    Ok(traj)
}
