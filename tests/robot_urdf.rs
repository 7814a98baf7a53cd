//! The URDF loader on the shipped robots, on four real robot files, and on small files that pin each
//! derivation rule (base link, footprint radius, mass sum, wheel joints, precedence).

use std::path::{Path, PathBuf};
use swarmlens::robot::{urdf, Drive, RobotOverrides, RobotSpec, Sourced};

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn shipped(name: &str) -> RobotSpec {
    RobotSpec::from_urdf_file(repo(&format!("robots/{name}.urdf")))
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn real(name: &str) -> RobotSpec {
    RobotSpec::from_urdf_file(repo(&format!("tests/data/robots-real/{name}.urdf")))
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn parse(text: &str) -> RobotSpec {
    urdf::parse(text, Path::new("test.urdf")).unwrap_or_else(|e| panic!("{e}"))
}

fn close(s: &Sourced<f64>, value: f64, tol: f64, source: &str) {
    let v = s
        .value
        .unwrap_or_else(|| panic!("missing, expected {value} from {source}"));
    assert!(
        (v - value).abs() <= tol,
        "got {v}, expected {value} ± {tol}"
    );
    assert_eq!(s.source, source);
}

fn exact(s: &Sourced<f64>, value: f64, source: &str) {
    assert_eq!(s.value, Some(value));
    assert_eq!(s.source, source);
}

fn missing<T: std::fmt::Debug + PartialEq>(s: &Sourced<T>) {
    assert_eq!(s.value, None);
    assert_eq!(s.source, "missing");
}

#[test]
fn omni_disc_is_the_assembly_platform() {
    let s = shipped("omni_disc");
    assert_eq!(s.name, "omni_disc");
    assert_eq!(s.root_link, "base_link");
    assert_eq!(s.base_link, "base_link");
    exact(&s.radius, 0.035, "urdf:base-collision");
    exact(&s.mass, 1.0, "urdf:inertial-sum");
    assert_eq!(s.drive, Sourced::from(Drive::Holonomic, "extension"));
    exact(&s.max_force, 1.0, "extension");
    exact(&s.max_speed, 0.8, "extension");
    missing(&s.max_turn_rate);
    exact(&s.drag, 0.0, "extension");
    let r = s.resolve("test").expect("resolves");
    assert_eq!(r.max_turn_rate, 0.0);
    assert_eq!(r.drive, Drive::Holonomic);
}

#[test]
fn prey_and_predator_are_the_pursuit_evasion_bodies() {
    for (name, radius, mass) in [("prey", 0.035, 1.0), ("predator", 0.06, 3.0)] {
        let s = shipped(name);
        assert_eq!(s.name, name);
        assert_eq!(s.base_link, "base_link");
        exact(&s.radius, radius, "urdf:base-collision");
        exact(&s.mass, mass, "urdf:inertial-sum");
        assert_eq!(s.drive, Sourced::from(Drive::Unicycle, "extension"));
        exact(&s.max_force, 1.0, "extension");
        exact(&s.max_speed, 0.5, "extension");
        exact(&s.max_turn_rate, 5.0, "extension");
        exact(&s.drag, 2.0, "extension");
        let r = s.resolve("test").expect("resolves");
        // Terminal speed thrust / drag equals the speed cap, as in Gym-PPS.
        assert_eq!(r.max_force / r.drag, r.max_speed);
    }
}

/// The facts of tests/data/robots-real/README.md.
#[test]
fn real_robots_load_with_the_readme_facts() {
    let cases = [
        // file, root, base, total mass, radius
        (
            "ROBOTIS-GIT__turtlebot3__turtlebot3_burger",
            "base_footprint",
            "base_link",
            1.00173292,
            0.1237,
        ),
        (
            "Expertinos__ros-indigo-robotino__robotino",
            "base_link",
            "base_link",
            20.00007,
            0.18,
        ),
        (
            "HarrisonBounds__RLE__jackal",
            "base_link",
            "chassis_link",
            18.632,
            0.2610,
        ),
        (
            "UM-ARM-Lab__husky__husky",
            "base_link",
            "base_link",
            56.582,
            0.5703,
        ),
    ];
    for (file, root, base, mass, radius) in cases {
        let s = real(file);
        assert_eq!(s.root_link, root, "{file}");
        assert_eq!(s.base_link, base, "{file}");
        close(&s.mass, mass, 1e-9, "urdf:inertial-sum");
        close(&s.radius, radius, 1e-3, "urdf:base-collision");
        missing(&s.drive);
        // Wheels are continuous joints without limits, and nothing else gives these.
        missing(&s.max_force);
        missing(&s.max_speed);
        missing(&s.max_turn_rate);
        missing(&s.drag);
    }
}

#[test]
fn real_robot_radii_match_the_hand_computed_corners() {
    // burger: box 0.14 x 0.14 centred at x = -0.032: farthest corner (-0.102, 0.07).
    close(
        &real("ROBOTIS-GIT__turtlebot3__turtlebot3_burger").radius,
        0.102f64.hypot(0.07),
        1e-12,
        "urdf:base-collision",
    );
    // husky: the larger box, 0.9874 x 0.5709, centred.
    close(
        &real("UM-ARM-Lab__husky__husky").radius,
        0.4937f64.hypot(0.28545),
        1e-12,
        "urdf:base-collision",
    );
    // jackal: chassis box 0.42 x 0.31.
    close(
        &real("HarrisonBounds__RLE__jackal").radius,
        0.21f64.hypot(0.155),
        1e-12,
        "urdf:base-collision",
    );
}

#[test]
fn world_overrides_take_precedence_over_extension_and_urdf() {
    let o = RobotOverrides {
        radius: Some(0.05),
        drive: Some(Drive::Holonomic),
        max_speed: Some(0.3),
        ..Default::default()
    };
    let s = shipped("prey").with_overrides(&o);
    exact(&s.radius, 0.05, "world"); // over urdf:base-collision
    assert_eq!(s.drive, Sourced::from(Drive::Holonomic, "world")); // over the extension
    exact(&s.max_speed, 0.3, "world"); // over the extension
    close(&s.mass, 1.0, 1e-12, "urdf:inertial-sum"); // not overridden
    exact(&s.drag, 2.0, "extension"); // not overridden
}

#[test]
fn extension_takes_precedence_over_urdf() {
    let s = parse(
        r#"<robot name="r">
             <link name="base"><inertial><mass value="2"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
               <collision><geometry><sphere radius="0.2"/></geometry></collision></link>
             <swarmlens:robot xmlns:swarmlens="https://swarmlens.dev/urdf" radius="0.1" mass="5"/>
           </robot>"#,
    );
    exact(&s.radius, 0.1, "extension");
    exact(&s.mass, 5.0, "extension");
}

#[test]
fn extension_namespace_may_be_declared_on_robot_with_any_prefix() {
    let s = parse(
        r#"<robot name="r" xmlns:sl="https://swarmlens.dev/urdf">
             <link name="base"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
               <collision><geometry><sphere radius="0.2"/></geometry></collision></link>
             <sl:robot drive="unicycle" max_turn_rate="2.5"/>
           </robot>"#,
    );
    assert_eq!(s.drive, Sourced::from(Drive::Unicycle, "extension"));
    exact(&s.max_turn_rate, 2.5, "extension");
}

#[test]
fn resolve_names_drive_for_a_real_robot_without_override() {
    let s = real("ROBOTIS-GIT__turtlebot3__turtlebot3_burger");
    let e = s
        .resolve("worlds/test.toml [population.burger]")
        .unwrap_err()
        .to_string();
    assert!(e.contains("turtlebot3_burger.urdf"), "{e}");
    assert!(e.contains(": drive: "), "{e}");

    let o = RobotOverrides {
        drive: Some(Drive::Unicycle),
        max_force: Some(2.0),
        max_speed: Some(0.22),
        max_turn_rate: Some(2.84),
        drag: Some(4.0),
        ..Default::default()
    };
    let r = s
        .with_overrides(&o)
        .resolve("test")
        .expect("resolves with overrides");
    assert_eq!(r.drive, Drive::Unicycle);
    assert!((r.radius - 0.1237).abs() < 1e-3);
    assert!((r.mass - 1.00173292).abs() < 1e-9);
    assert_eq!(r.max_speed, 0.22);
}

#[test]
fn json_names_every_source() {
    let j = shipped("predator").to_json();
    assert_eq!(j["radius_source"], "urdf:base-collision");
    assert_eq!(j["drive"], "unicycle");
    assert_eq!(j["drive_source"], "extension");
    assert_eq!(j["root_link"], "base_link");
}

const INERTIAL: &str = r#"<inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>"#;

#[test]
fn footprint_includes_offsets_and_rotations() {
    // A 0.2 x 0.1 box turned a quarter turn about z, centred at x = 0.1: x spans 0.05..0.15, y ±0.1.
    let s = parse(&format!(
        r#"<robot name="r"><link name="base">{INERTIAL}
             <collision><origin xyz="0.1 0 0" rpy="0 0 1.5707963267948966"/><geometry><box size="0.2 0.1 0.05"/></geometry></collision>
           </link></robot>"#
    ));
    close(&s.radius, 0.15f64.hypot(0.1), 1e-12, "urdf:base-collision");

    // A wheel-like cylinder (r 0.1, length 0.04) rolled a quarter turn about x, centred at y = 0.2: its
    // axis is along y, so its footprint is the rectangle x ±0.1, y 0.18..0.22.
    let s = parse(&format!(
        r#"<robot name="r"><link name="base">{INERTIAL}
             <collision><origin xyz="0 0.2 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.1" length="0.04"/></geometry></collision>
           </link></robot>"#
    ));
    close(&s.radius, 0.1f64.hypot(0.22), 1e-9, "urdf:base-collision");

    // A sphere: |offset_xy| + r.
    let s = parse(&format!(
        r#"<robot name="r"><link name="base">{INERTIAL}
             <collision><origin xyz="0.3 0.4 7"/><geometry><sphere radius="0.1"/></geometry></collision>
           </link></robot>"#
    ));
    close(&s.radius, 0.6, 1e-12, "urdf:base-collision");
}

#[test]
fn tilted_cylinder_matches_a_brute_force_footprint() {
    // An arbitrary orientation and offset; the oracle samples the rim circles densely.
    let (r, l) = (0.07, 0.3);
    let (xyz, rpy): ([f64; 3], [f64; 3]) = ([0.05, -0.02, 0.1], [0.4, -0.9, 2.2]);
    let s = parse(&format!(
        r#"<robot name="r"><link name="base">{INERTIAL}
             <collision><origin xyz="{} {} {}" rpy="{} {} {}"/><geometry><cylinder radius="{r}" length="{l}"/></geometry></collision>
           </link></robot>"#,
        xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2]
    ));
    // R = Rz(yaw) Ry(pitch) Rx(roll), written out.
    let (cr, sr) = (rpy[0].cos(), rpy[0].sin());
    let (cp, sp) = (rpy[1].cos(), rpy[1].sin());
    let (cy, sy) = (rpy[2].cos(), rpy[2].sin());
    let m = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
    ];
    let mut best: f64 = 0.0;
    let n = 200_000;
    for z in [-l / 2.0, l / 2.0] {
        for k in 0..n {
            let t = k as f64 / n as f64 * std::f64::consts::TAU;
            let p = [r * t.cos(), r * t.sin(), z];
            let x = xyz[0] + m[0][0] * p[0] + m[0][1] * p[1] + m[0][2] * p[2];
            let y = xyz[1] + m[1][0] * p[0] + m[1][1] * p[1] + m[1][2] * p[2];
            best = best.max(x.hypot(y));
        }
    }
    close(&s.radius, best, 1e-9, "urdf:base-collision");
}

#[test]
fn empty_root_defers_to_the_first_collision_link_through_fixed_joints() {
    // The root is empty; a continuous joint's child (a wheel) does not count, the fixed chain does.
    let s = parse(&format!(
        r#"<robot name="r">
             <link name="footprint"/>
             <link name="wheel">{INERTIAL}<collision><geometry><sphere radius="0.5"/></geometry></collision></link>
             <link name="mount"/>
             <link name="body">{INERTIAL}<collision><geometry><box size="0.2 0.2 0.2"/></geometry></collision></link>
             <joint name="w" type="continuous"><parent link="footprint"/><child link="wheel"/><axis xyz="0 1 0"/></joint>
             <joint name="m" type="fixed"><parent link="footprint"/><child link="mount"/></joint>
             <joint name="b" type="fixed"><parent link="mount"/><child link="body"/></joint>
           </robot>"#
    ));
    assert_eq!(s.root_link, "footprint");
    assert_eq!(s.base_link, "body");
    close(&s.radius, 0.1f64.hypot(0.1), 1e-12, "urdf:base-collision");
    close(&s.mass, 2.0, 1e-12, "urdf:inertial-sum");
}

#[test]
fn root_with_inertial_only_is_not_empty() {
    let s = parse(&format!(
        r#"<robot name="r">
             <link name="root">{INERTIAL}</link>
             <link name="body"><collision><geometry><sphere radius="0.3"/></geometry></collision></link>
             <joint name="b" type="fixed"><origin xyz="1 0 0"/><parent link="root"/><child link="body"/></joint>
           </robot>"#
    ));
    assert_eq!(s.base_link, "root");
    close(&s.radius, 1.3, 1e-12, "urdf:links-extent");
}

#[test]
fn mesh_only_base_uses_the_other_links_through_joint_origins() {
    // The base collides as a mesh only. A child 0.3 m ahead, turned a quarter turn, carries a box whose
    // own origin is 0.1 m along its x axis (so along the base's y axis): the box centre is at (0.3, 0.1).
    let s = parse(&format!(
        r#"<robot name="r">
             <link name="base">{INERTIAL}<collision><geometry><mesh filename="package://x/base.stl"/></geometry></collision></link>
             <link name="arm"><collision><origin xyz="0.1 0 0"/><geometry><box size="0.02 0.04 0.1"/></geometry></collision></link>
             <joint name="a" type="revolute"><origin xyz="0.3 0 0" rpy="0 0 1.5707963267948966"/><parent link="base"/><child link="arm"/>
               <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
           </robot>"#
    ));
    assert_eq!(s.base_link, "base");
    // In the base frame the box spans x 0.3 ± 0.02, y 0.1 ± 0.01.
    close(&s.radius, 0.32f64.hypot(0.11), 1e-12, "urdf:links-extent");
    // The arm has a box, not a cylinder or sphere: no wheel.
    missing(&s.max_speed);
    missing(&s.max_force);
}

#[test]
fn no_primitive_collision_leaves_radius_missing() {
    let s = parse(&format!(
        r#"<robot name="r"><link name="base">{INERTIAL}
             <collision><geometry><mesh filename="base.stl"/></geometry></collision></link></robot>"#
    ));
    missing(&s.radius);
    let e = s.resolve("ctx").unwrap_err().to_string();
    assert!(e.contains("drive") || e.contains("radius"), "{e}");
}

#[test]
fn wheel_joint_limits_give_speed_and_force() {
    let wheel = |name: &str, y: f64, r: f64, limit: &str| {
        format!(
            r#"<link name="{name}"><collision><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="{r}" length="0.02"/></geometry></collision></link>
               <joint name="{name}_joint" type="continuous"><origin xyz="0 {y} 0"/><parent link="base"/><child link="{name}"/><axis xyz="0 1 0"/>{limit}</joint>"#
        )
    };
    let s = parse(&format!(
        r#"<robot name="r"><link name="base">{INERTIAL}<collision><geometry><box size="0.3 0.2 0.1"/></geometry></collision></link>
           {}{}{}</robot>"#,
        wheel("left", 0.1, 0.05, r#"<limit effort="2" velocity="10"/>"#),
        wheel("right", -0.1, 0.04, r#"<limit effort="1" velocity="20"/>"#),
        wheel("spare", 0.0, 0.05, ""),
    ));
    // min(10 * 0.05, 20 * 0.04) = 0.5; 2 / 0.05 + 1 / 0.04 = 65.
    close(&s.max_speed, 0.5, 1e-12, "urdf:wheel-joints");
    close(&s.max_force, 65.0, 1e-9, "urdf:wheel-joints");
    close(&s.radius, 0.15f64.hypot(0.1), 1e-12, "urdf:base-collision");
    missing(&s.drive);
}

#[test]
fn xacro_in_comments_and_a_declared_xacro_namespace_are_fine() {
    let s = parse(&format!(
        r#"<?xml version="1.0"?>
           <!-- <xacro:include filename="$(find pkg)/x.xacro"/> ${{r}} <!DOCTYPE x> -->
           <robot name="r" xmlns:xacro="http://ros.org/wiki/xacro"><link name="base">{INERTIAL}
             <collision><geometry><sphere radius="0.1"/></geometry></collision></link></robot>"#
    ));
    close(&s.radius, 0.1, 1e-12, "urdf:base-collision");
}

#[test]
fn unnamed_robot_takes_the_file_stem() {
    let s = urdf::parse(
        &format!(r#"<robot><link name="b">{INERTIAL}<collision><geometry><sphere radius="1"/></geometry></collision></link></robot>"#),
        Path::new("dir/my_bot.urdf"),
    )
    .expect("loads");
    assert_eq!(s.name, "my_bot");
    assert_eq!(s.file, PathBuf::from("dir/my_bot.urdf"));
}
