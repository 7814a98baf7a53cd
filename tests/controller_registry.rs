//! The controller registry: every listed name makes a controller, an unknown name's error lists them all,
//! and a `--controller` value's errors name the flag.
mod common;

use swarmlens::registry::{self, ControllerSpec, CONTROLLERS, POLICY};
use swarmlens::task::Env;

#[test]
fn every_listed_controller_name_makes_a_controller_in_its_world() {
    let pursuit = common::shipped("pursuit_open.toml");
    let star = common::shipped("star_assembly.toml");
    let model =
        swarmlens::policy::model::Model::load(common::root().join("models/pursuit_open")).unwrap();
    for c in CONTROLLERS {
        assert!(!c.description.is_empty(), "{}", c.name);
        let world = if matches!(c.name, "meanshift" | "capt") {
            &star
        } else {
            &pursuit
        };
        let mut env = Env::new(world, 1).unwrap();
        let spec = ControllerSpec::parse(c.name).unwrap();
        let mut ctls = registry::build(&spec, &env, 1, Some(&model), None)
            .unwrap_or_else(|e| panic!("{}: {e}", c.name));
        let mut actions = vec![Vec::new(); ctls.len()];
        swarmlens::control::act_all(&mut ctls, &mut env, &mut actions)
            .unwrap_or_else(|e| panic!("{}: {e}", c.name));
        if c.name != POLICY {
            assert!(registry::builtin(c.name, 0, 1, None).is_ok(), "{}", c.name);
        }
    }
    let help = registry::help();
    assert_eq!(help.lines().count(), CONTROLLERS.len());
    assert!(CONTROLLERS.iter().all(|c| help.contains(c.name)));
}

#[test]
fn an_unknown_controller_names_the_flag_and_lists_every_known_name() {
    let world = common::shipped("pursuit_open.toml");
    let env = Env::new(&world, 1).unwrap();
    let spec = ControllerSpec::parse("prey=boids,predator=zero").unwrap();
    let err = registry::build(&spec, &env, 1, None, None)
        .err()
        .expect("boids is no controller")
        .to_string();
    assert!(err.starts_with("--controller: "), "{err}");
    assert!(err.contains("\"boids\""), "{err}");
    assert!(CONTROLLERS.iter().all(|c| err.contains(c.name)), "{err}");
    // outside a flag (a training config's imitated controller) the message carries no flag
    let err = registry::builtin("boids", 0, 1, None)
        .err()
        .unwrap()
        .to_string();
    assert!(err.starts_with("unknown controller \"boids\""), "{err}");
}

#[test]
fn a_bad_controller_value_names_the_flag_it_came_from() {
    let world = common::shipped("pursuit_open.toml");
    let env = Env::new(&world, 1).unwrap();
    for (value, needle) in [
        ("", "--controller: empty"),
        ("zero,random", "--controller: two default controllers"),
    ] {
        let err = ControllerSpec::parse(value).err().unwrap().to_string();
        assert!(err.starts_with(needle), "{value:?}: {err}");
    }
    for (value, needle) in [
        ("wolves=zero", "--controller: unknown team \"wolves\""),
        (
            "prey=zero",
            "--controller: no controller for team \"predator\"",
        ),
        ("policy", "--model: the policy controller needs --model DIR"),
    ] {
        let spec = ControllerSpec::parse(value).unwrap();
        let err = registry::build(&spec, &env, 1, None, None)
            .err()
            .unwrap()
            .to_string();
        assert!(err.starts_with(needle), "{value:?}: {err}");
    }
}
