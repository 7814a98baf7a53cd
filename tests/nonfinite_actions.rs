//! A policy or controller that produces NaN or infinite actions inside a run: that robot rests for the
//! step (no force, no turn), the event is counted, the run goes on, and the world never holds a
//! non-finite value. The other robots move as they would.
mod common;

use swarmlens::control::{Controller, Random};
use swarmlens::task::Env;

/// Random actions, but robot 0 always NaN and robot 1 always +inf in its first channel.
struct Faulty(Random);

impl Controller for Faulty {
    fn act(&mut self, env: &mut Env, team: usize, out: &mut [f32]) -> swarmlens::error::Result<()> {
        self.0.act(env, team, out)?;
        let w = env.action_layout(team).len();
        out[0] = f32::NAN;
        out[w] = f32::INFINITY;
        Ok(())
    }
}

fn all_finite(env: &Env) -> bool {
    let s = env.sim();
    s.positions()
        .iter()
        .chain(s.velocities())
        .flatten()
        .all(|x| x.is_finite())
        && s.headings().iter().all(|h| h.is_finite())
}

#[test]
fn nonfinite_actions_rest_their_robot_and_are_counted() {
    for (name, world) in [
        (
            "pursuit (force unicycles)",
            common::shipped("pursuit_open.toml"),
        ),
        (
            "assembly (holonomic, shield)",
            common::shipped("star_assembly.toml"),
        ),
        (
            "robotarium (velocity robots)",
            common::shipped("robotarium.toml"),
        ),
    ] {
        let mut env = Env::new(&world, 3).unwrap();
        let teams = env.team_names().len();
        let mut ctls: Vec<Box<dyn Controller>> = (0..teams)
            .map(|t| Box::new(Faulty(Random::new(1, t as u64))) as Box<dyn Controller>)
            .collect();
        let mut acts = vec![Vec::new(); teams];
        let first = env.members(0)[0];
        let heading = env.sim().headings()[first];
        let start = env.sim().positions().to_vec();
        let steps = 20;
        for _ in 0..steps {
            swarmlens::control::act_all(&mut ctls, &mut env, &mut acts).unwrap();
            let refs: Vec<&[f32]> = acts.iter().map(|v| v.as_slice()).collect();
            env.step(&refs).unwrap();
            assert!(all_finite(&env), "{name}: a non-finite value in the world");
        }
        assert_eq!(
            env.nonfinite_actions(),
            (2 * teams * steps) as u64,
            "{name}"
        );
        // the resting robot did not turn (a unicycle's heading changes only by its turn channel)
        if name.starts_with("pursuit") {
            assert_eq!(env.sim().headings()[first], heading, "{name}");
        }
        // the robots with finite actions move as usual
        let n = env.sim().len();
        let moved = (2..n).filter(|&i| env.sim().positions()[i] != start[i]);
        assert!(moved.count() > n / 2, "{name}: the others move");
        env.reset(4).unwrap();
        assert_eq!(
            env.nonfinite_actions(),
            0,
            "{name}: the count is per episode"
        );
    }
}

#[test]
fn finite_actions_count_nothing_and_sim_reports_the_count() {
    let dir = common::tempdir();
    let out = dir.path().join("run");
    let o = common::swarmlens(&[
        "sim",
        "--world",
        "worlds/pursuit_open.toml",
        "--steps",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    common::ok(&o);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["nonfinite_actions"], 0);
}
