//! The [`Trainer`]'s checkpoints: per learning team its networks, target networks and Adam moments
//! (`learner_TEAM.safetensors`) and its replay buffer (`replay_TEAM.bin`), plus the counters
//! (`counters.json`), written atomically so that a resumed run continues bit for bit.

use super::Trainer;
use crate::error::{Context, Error, Result};
use crate::io::{create_dir, read_text, write_atomic};
use crate::policy::{save_tensors, Mlp};
use crate::train::replay::Replay;
use candle_core::{Device, Tensor};
use std::path::Path;

/// `.NAME.SUFFIX` beside `dir` (`NAME` its file name): the temporary and the previous checkpoint.
fn sibling(dir: &Path, suffix: &str) -> std::path::PathBuf {
    let parent = dir.parent().unwrap_or(Path::new("."));
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    parent.join(format!(".{name}.{suffix}"))
}

impl Trainer {
    /// Write a checkpoint into `dir` atomically (a temporary directory renamed over it).
    pub fn save_checkpoint(&self, dir: &Path) -> Result<()> {
        create_dir(dir.parent().unwrap_or(Path::new(".")))?;
        let tmp = sibling(dir, "tmp");
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).at(&tmp)?;
        }
        create_dir(&tmp)?;
        for (t, name) in self.world.teams.iter().enumerate() {
            if let Some(l) = &self.learners[t] {
                let mut ts = Vec::new();
                for (prefix, net) in [
                    ("actor", &l.actor),
                    ("critic", &l.critic),
                    ("actor_target", &l.actor_target),
                    ("critic_target", &l.critic_target),
                ] {
                    for (n, x) in net.named_tensors() {
                        ts.push((format!("{prefix}.{n}"), x));
                    }
                }
                for (prefix, opt) in [("adam_actor", &l.opt_actor), ("adam_critic", &l.opt_critic)]
                {
                    for (i, (m, v)) in opt.m.iter().zip(&opt.v).enumerate() {
                        ts.push((format!("{prefix}.m.{i}"), m.clone()));
                        ts.push((format!("{prefix}.v.{i}"), v.clone()));
                    }
                    ts.push((
                        format!("{prefix}.t"),
                        Tensor::new(&[opt.t as f64], &Device::Cpu)?,
                    ));
                }
                save_tensors(tmp.join(format!("learner_{name}.safetensors")), &ts)?;
                crate::io::write_atomic_with(tmp.join(format!("replay_{name}.bin")), |w| {
                    self.buffers[t].write(w)
                })?;
            }
        }
        write_atomic(
            tmp.join("counters.json"),
            serde_json::to_string_pretty(&self.counters)
                .map_err(|e| Error::Invalid(e.to_string()))?
                .as_bytes(),
        )?;
        let old = sibling(dir, "old");
        if dir.exists() {
            if old.exists() {
                std::fs::remove_dir_all(&old).at(&old)?;
            }
            std::fs::rename(dir, &old).at(dir)?;
        }
        std::fs::rename(&tmp, dir).at(dir)?;
        if old.exists() {
            std::fs::remove_dir_all(&old).at(&old)?;
        }
        Ok(())
    }

    /// Restore a checkpoint written by [`Self::save_checkpoint`] into this (freshly made) trainer.
    pub fn load_checkpoint(&mut self, dir: &Path) -> Result<()> {
        let cpath = dir.join("counters.json");
        self.counters = serde_json::from_str(&read_text(&cpath)?)
            .map_err(|e| Error::input(&cpath, "json", "counters", e.to_string()))?;
        let n_step = self.cfg.learn.n_step();
        for (t, name) in self.world.teams.clone().iter().enumerate() {
            let Some(l) = &mut self.learners[t] else {
                continue;
            };
            let p = dir.join(format!("learner_{name}.safetensors"));
            let ts = candle_core::safetensors::load(&p, &Device::Cpu)
                .map_err(|e| Error::input(&p, "safetensors", "file", e.to_string()))?;
            let pick = |prefix: &str| -> std::collections::HashMap<String, Tensor> {
                ts.iter()
                    .filter_map(|(k, v)| {
                        k.strip_prefix(&format!("{prefix}."))
                            .map(|s| (s.to_string(), v.clone()))
                    })
                    .collect()
            };
            l.actor = Mlp::from_tensors(&pick("actor"), l.actor.spec.clone(), &p)?;
            l.critic = Mlp::from_tensors(&pick("critic"), l.critic.spec.clone(), &p)?;
            l.actor_target = Mlp::from_tensors(&pick("actor_target"), l.actor.spec.clone(), &p)?;
            l.critic_target = Mlp::from_tensors(&pick("critic_target"), l.critic.spec.clone(), &p)?;
            for (prefix, opt) in [
                ("adam_actor", &mut l.opt_actor),
                ("adam_critic", &mut l.opt_critic),
            ] {
                for i in 0..opt.m.len() {
                    let get = |k: String| {
                        ts.get(&k)
                            .cloned()
                            .ok_or_else(|| Error::input(&p, "safetensors", &k, "missing"))
                    };
                    opt.m[i] = get(format!("{prefix}.m.{i}"))?;
                    opt.v[i] = get(format!("{prefix}.v.{i}"))?;
                }
                let tt = ts.get(&format!("{prefix}.t")).ok_or_else(|| {
                    Error::input(&p, "safetensors", format!("{prefix}.t"), "missing")
                })?;
                opt.t = tt.to_vec1::<f64>()?.first().copied().unwrap_or(0.0) as u64;
            }
            let rp = dir.join(format!("replay_{name}.bin"));
            let mut f = std::io::BufReader::new(std::fs::File::open(&rp).at(&rp)?);
            let buf = Replay::read(&mut f, &rp)?;
            if buf.is_discounted() != (n_step > 1) {
                return Err(Error::input(
                    &rp,
                    "replay buffer",
                    "n_step",
                    format!(
                        "holds {} transitions, the config's n-step target is {} (an `n_step` entry \
                         of [[learn.extension]] sets it)",
                        if buf.is_discounted() {
                            "n-step"
                        } else {
                            "one-step"
                        },
                        if n_step > 1 {
                            format!("{n_step} steps")
                        } else {
                            "one step".to_string()
                        }
                    ),
                ));
            }
            self.buffers[t] = buf;
        }
        self.rng.set_word_pos(self.counters.rng_word_pos);
        Ok(())
    }
}
