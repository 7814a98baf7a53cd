//! The [`Trainer`]'s model directory (`DIR/model/`, and the snapshots): actor and critic per team and the
//! model card `model.json` (format `swarmlens-model-2`), which records the task, the world and its hash,
//! the layouts and network shapes, the training config with its extension entries, the seed, the code
//! commit, the counters and the final metrics. Cards of format 1 (written before the extensions were a
//! list) differ only in `format`, the spelling of `train_config` and the missing `training_extensions`;
//! [`crate::policy::model::Model::load`] reads both ([`crate::policy::model::FORMATS`]).

use super::Trainer;
use crate::error::Result;
use crate::io::create_dir;
use std::path::Path;

impl Trainer {
    /// Write the model directory: actor and critic per learning team and `model.json`.
    pub fn save_model(&self, dir: &Path, final_metrics: serde_json::Value) -> Result<()> {
        create_dir(dir)?;
        let env = &self.batch.envs[0];
        let single = self.world.teams.len() == 1;
        let mut teams = serde_json::Map::new();
        for (t, name) in self.world.teams.iter().enumerate() {
            let (actor, critic, mask, frozen_from) = match (&self.learners[t], &self.frozen[t]) {
                (Some(l), _) => (
                    &l.actor,
                    &l.critic,
                    self.masks[t]
                        .iter()
                        .map(|&i| env.obs_layout(t).slots[i].name.clone())
                        .collect::<Vec<String>>(),
                    None,
                ),
                (None, Some(p)) => (
                    &p.actor,
                    &p.critic,
                    p.mask.clone(),
                    self.cfg.frozen.get(name).map(|d| d.display().to_string()),
                ),
                (None, None) => continue,
            };
            let (af, cf) = if single {
                (
                    "actor.safetensors".to_string(),
                    "critic.safetensors".to_string(),
                )
            } else {
                (
                    format!("actor_{name}.safetensors"),
                    format!("critic_{name}.safetensors"),
                )
            };
            actor.save(dir.join(&af))?;
            critic.save(dir.join(&cf))?;
            let mut entry = serde_json::json!({
                "actor": af, "critic": cf,
                "actor_net": actor.spec, "critic_net": critic.spec,
                "obs_layout": env.obs_layout(t), "action_layout": env.action_layout(t),
                "mask": mask,
            });
            if let Some(from) = frozen_from {
                entry["frozen_from"] = from.into();
            }
            teams.insert(name.clone(), entry);
        }
        let asm = match &self.world.spec.task {
            Some(crate::task::TaskSpec::Assembly(a)) => Some(a),
            _ => None,
        };
        let null = serde_json::Value::Null;
        let shaping = asm
            .filter(|a| a.shaping != 0.0 || a.spacing_shaping != 0.0)
            .map_or(null.clone(), |a| {
                serde_json::json!({"kind": "potential",
                    "potential": "-weight * distance outside the shape - spacing_weight * sum over the nearest neighbours of max(0, r_avoid - distance)",
                    "weight": a.shaping, "spacing_weight": a.spacing_shaping, "gamma": a.shaping_gamma})
            });
        let cost = asm
            .filter(|a| a.spacing_cost != 0.0 || a.shield_cost != 0.0)
            .map_or(null.clone(), |a| {
                serde_json::json!({"kind": "costs per step",
                    "cost": "-spacing_cost * sum over the nearest neighbours of max(0, r_avoid - distance) - shield_cost * |shielded action - the action before the shield (the policy action after the reflex)|",
                    "spacing_cost": a.spacing_cost, "shield_cost": a.shield_cost})
            });
        let difference = asm
            .filter(|a| a.difference_reward != 0.0 || a.crowding_difference != 0.0)
            .map_or(null.clone(), |a| {
                serde_json::json!({"kind": "difference rewards for the coverage and for the crowding",
                    "reward": "difference_reward * cells only this robot occupies / cells a lone robot occupies - crowding_difference * robots this robot alone keeps from the 0/1 reward by being closer than r_avoid",
                    "difference_reward": a.difference_reward,
                    "crowding_difference": a.crowding_difference})
            });
        let dynamics = asm
            .filter(|a| a.reflex_gain != 0.0 || a.shield_range != 0.0)
            .map_or(null.clone(), |a| {
                serde_json::json!({"kind": "avoidance under the policy, part of the robots' dynamics",
                    "reflex_gain": a.reflex_gain, "reflex_range": a.reflex_range,
                    "shield_range": a.shield_range})
            });
        let team_reward = asm.filter(|a| a.team_reward != 0.0).map_or(null, |a| {
            serde_json::json!({"kind": "team share of the 0/1 reward",
                "reward": "(1 - team_reward) * own + team_reward * mean over the team",
                "team_reward": a.team_reward})
        });
        let model = serde_json::json!({
            "format": crate::policy::model::FORMAT,
            "reward_shaping": shaping,
            "reward_cost": cost,
            "reward_team": team_reward,
            "reward_difference": difference,
            "dynamics": dynamics,
            "task": env.task().name(),
            "world": crate::io::card_path(&self.world.file),
            "world_hash": self.world.hash,
            "seed": self.cfg.seed,
            "code_commit": code_commit(),
            "train_config": self.cfg,
            "training_extensions": self.cfg.learn.extension,
            "counters": self.counters,
            "teams": teams,
            "final_metrics": final_metrics,
        });
        crate::io::write_json(dir.join("model.json"), &model)
    }
}

/// The git commit this binary was built from (or "unknown").
pub fn code_commit() -> String {
    env!("SWARMLENS_COMMIT").to_string()
}
