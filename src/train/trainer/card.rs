//! The [`Trainer`]'s model directory (`DIR/model/`, and the snapshots): actor and critic per team and the
//! model card `model.json` (format `swarmlens-model-3`), which records the task, the world and its hash,
//! the layouts and network shapes, the robot each team was trained with (`robots`: the resolved values
//! of `crate::robot::Robot`, which runs compare their robots against), the training config with its extension entries, the seed, the code
//! commit, the counters and the final metrics. Cards of format 1 (written before the extensions were a
//! list) differ only in `format`, the spelling of `train_config` and the missing `training_extensions`;
//! [`crate::policy::model::Model::load`] reads both ([`crate::policy::model::FORMATS`]). Format 3 adds
//! the training world as `train_world` and, from the config's `[deploy]` table, `purpose`, `world` (then
//! the default world, relative to the model directory), `worlds`, `deploy.filters` and `headline`
//! ([`crate::policy::deploy`]); the worlds are copied into the directory.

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
        let mut model = serde_json::json!({
            "format": crate::policy::model::FORMAT,
            "modifiers": crate::task::modifiers_card(&self.world)?,
            "task": env.task().name(),
            "world": crate::io::card_path(&self.world.file),
            "train_world": crate::io::card_path(&self.world.file),
            "world_hash": self.world.hash,
            "seed": self.cfg.seed,
            "code_commit": code_commit(),
            "train_config": self.cfg,
            "training_extensions": self.cfg.learn.extension,
            "counters": self.counters,
            "teams": teams,
            "robots": self.world.team_robots(),
            "final_metrics": final_metrics,
        });
        if !self.cfg.randomise.is_empty() {
            // the domain randomisation it was trained under, as the config lists it
            model["randomise"] = serde_json::to_value(&self.cfg.randomise)
                .map_err(|e| crate::error::Error::Invalid(e.to_string()))?;
        }
        if let Some(d) = &self.cfg.deploy {
            // the worlds it is meant for, copied with their shapes and robots: the directory works alone
            let base = self.config_path.parent().unwrap_or(Path::new("."));
            let copies = d
                .world_files(base)
                .iter()
                .map(|w| crate::policy::deploy::copy_world(w, dir))
                .collect::<Result<Vec<_>>>()?;
            let rel = |p: &std::path::PathBuf| p.display().to_string();
            model["purpose"] = d.purpose.clone().into();
            model["world"] = copies.first().map(rel).into();
            model["worlds"] = copies.iter().map(rel).collect::<Vec<_>>().into();
            model["deploy"] = serde_json::json!({ "filters": d.filters });
            model["headline"] = serde_json::to_value(&d.headline)
                .map_err(|e| crate::error::Error::Invalid(e.to_string()))?;
        }
        crate::io::write_json(dir.join("model.json"), &model)
    }
}

/// The git commit this binary was built from (or "unknown").
pub fn code_commit() -> String {
    env!("SWARMLENS_COMMIT").to_string()
}
