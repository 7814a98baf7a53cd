//! Names for every observation slot and action channel.
//!
//! SHAP labels, ablation masks and counterfactual overrides are written against these names, never against
//! indices: `self.vx`, `pred0.dx`, `prey5.dhx`, `cell17.dy`, … Slots are grouped (`nearest predator
//! position`, `prey orientations`, …) for grouped attributions. The layout also records the encodings
//! (frames, orientation encoding, padding) so that a model trained under one encoding cannot silently be
//! used under another.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One observation slot.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Slot {
    /// Unique name, e.g. `pred0.dx`.
    pub name: String,
    /// The group it belongs to, e.g. `nearest predator position`.
    pub group: String,
}

/// The observation layout of one team.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObsLayout {
    /// The task (`assembly`, `pursuit`).
    pub task: String,
    /// The team.
    pub team: String,
    /// Every slot, in vector order.
    pub slots: Vec<Slot>,
    /// How quantities are encoded (frame of relative positions, orientation encoding, padding, …).
    pub encodings: BTreeMap<String, String>,
}

impl ObsLayout {
    /// An empty layout.
    pub fn new(task: &str, team: &str) -> Self {
        ObsLayout {
            task: task.into(),
            team: team.into(),
            slots: Vec::new(),
            encodings: BTreeMap::new(),
        }
    }
    /// Append slots `prefix.suffix` for each suffix, all in `group`.
    pub fn push(&mut self, prefix: &str, suffixes: &[&str], group: &str) {
        for s in suffixes {
            self.slots.push(Slot {
                name: format!("{prefix}.{s}"),
                group: group.into(),
            });
        }
    }
    /// Record an encoding.
    pub fn encode(&mut self, what: &str, how: &str) {
        self.encodings.insert(what.into(), how.into());
    }
    /// Number of slots.
    pub fn len(&self) -> usize {
        self.slots.len()
    }
    /// Whether it has no slots.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }
    /// Index of the slot called `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.slots.iter().position(|s| s.name == name)
    }
    /// The slot names in order (feature labels for attributions and plots).
    pub fn names(&self) -> Vec<String> {
        self.slots.iter().map(|s| s.name.clone()).collect()
    }
    /// The groups in order of first appearance, each with its slot indices.
    pub fn groups(&self) -> Vec<(String, Vec<usize>)> {
        let mut out: Vec<(String, Vec<usize>)> = Vec::new();
        for (i, s) in self.slots.iter().enumerate() {
            match out.iter_mut().find(|(g, _)| *g == s.group) {
                Some((_, v)) => v.push(i),
                None => out.push((s.group.clone(), vec![i])),
            }
        }
        out
    }
    /// The robot neighbours the observation lists, as [`crate::dynamics::SensorContext`] takes them: per
    /// kind of neighbour (`nb` in assembly; `pred`, then `prey` in pursuit), the slots of each listed
    /// neighbour `KIND{k}.*` in place order (nearest first), each a run of consecutive slots. Cells
    /// (`cell{k}`) and the target are places, not robots, and are not listed.
    pub fn neighbour_lists(&self) -> Vec<Vec<std::ops::Range<usize>>> {
        let mut out = Vec::new();
        for kind in NEIGHBOUR_KINDS {
            let mut list: Vec<std::ops::Range<usize>> = Vec::new();
            for (i, s) in self.slots.iter().enumerate() {
                let Some((prefix, _)) = s.name.split_once('.') else {
                    continue;
                };
                let Some(k) = prefix
                    .strip_prefix(kind)
                    .and_then(|d| d.parse::<usize>().ok())
                else {
                    continue;
                };
                let n = list.len();
                match list.get_mut(k) {
                    Some(r) if r.end == i => r.end = i + 1,
                    None if n == k => list.push(i..i + 1),
                    _ => {}
                }
            }
            if !list.is_empty() {
                out.push(list);
            }
        }
        out
    }
    /// Slot indices selected by `pattern`: a slot name, a group name, or a name with `*` wildcards
    /// (`pred*.dx`, `prey*.dh*`). An error names the pattern when nothing matches.
    pub fn select(&self, pattern: &str) -> Result<Vec<usize>> {
        let v: Vec<usize> = self
            .slots
            .iter()
            .enumerate()
            .filter(|(_, s)| s.group == pattern || glob(pattern, &s.name))
            .map(|(i, _)| i)
            .collect();
        if v.is_empty() {
            return Err(Error::input(
                "observation layout",
                format!("{} / {}", self.task, self.team),
                pattern,
                "matches no slot or group name",
            ));
        }
        Ok(v)
    }
    /// Check that `other` (e.g. a model's recorded layout) has the same slot names and encodings.
    pub fn check_compatible(&self, other: &ObsLayout, what: &str) -> Result<()> {
        let ctx = format!("{what} ({} / {})", other.task, other.team);
        if self.task != other.task {
            return Err(Error::input(
                what,
                ctx,
                "task",
                format!("model is for {:?}, world is {:?}", other.task, self.task),
            ));
        }
        if self.slots.len() != other.slots.len() {
            return Err(Error::input(
                what,
                ctx,
                "observation",
                format!(
                    "model expects {} inputs, the world gives {}",
                    other.slots.len(),
                    self.slots.len()
                ),
            ));
        }
        if let Some((a, b)) = self
            .slots
            .iter()
            .zip(&other.slots)
            .find(|(a, b)| a.name != b.name)
        {
            return Err(Error::input(
                what,
                ctx,
                "observation",
                format!(
                    "slot {:?} in the model is {:?} in the world",
                    b.name, a.name
                ),
            ));
        }
        if self.encodings != other.encodings {
            return Err(Error::input(
                what,
                ctx,
                "encodings",
                format!("model {:?} vs world {:?}", other.encodings, self.encodings),
            ));
        }
        Ok(())
    }
}

/// The slot-name prefixes of the robot neighbours an observation lists (followed by the place, `nb0`).
pub const NEIGHBOUR_KINDS: [&str; 3] = ["nb", "pred", "prey"];

/// `*` matches any run of characters; everything else matches itself.
fn glob(pattern: &str, name: &str) -> bool {
    if !pattern.contains('*') {
        return pattern == name;
    }
    let parts: Vec<&str> = pattern.split('*').collect();
    let mut rest = name;
    for (k, part) in parts.iter().enumerate() {
        if k == 0 {
            match rest.strip_prefix(part) {
                Some(r) => rest = r,
                None => return false,
            }
        } else if k == parts.len() - 1 {
            return rest.ends_with(part);
        } else if let Some(pos) = rest.find(part) {
            rest = &rest[pos + part.len()..];
        } else {
            return false;
        }
    }
    rest.is_empty()
}

/// One action channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Channel {
    /// Name: `a_R`, `a_F`, `f_x`, `f_y`, `v`, `omega`, `v_x`, `v_y`.
    pub name: String,
    /// Lower bound of the raw action.
    pub low: f64,
    /// Upper bound of the raw action.
    pub high: f64,
    /// What it does, in words.
    pub meaning: String,
}

/// The action channels of one team.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionLayout {
    /// The channels, in action-vector order.
    pub channels: Vec<Channel>,
}

impl ActionLayout {
    /// `[a_R, a_F]` for unicycles.
    pub fn unicycle() -> Self {
        ActionLayout {
            channels: vec![
                Channel {
                    name: "a_R".into(),
                    low: -1.0,
                    high: 1.0,
                    meaning: "turn: heading += max_turn_rate * a_R * dt".into(),
                },
                Channel {
                    name: "a_F".into(),
                    low: -1.0,
                    high: 1.0,
                    meaning: "thrust: max_force * (a_F + 1) / 2 along the heading".into(),
                },
            ],
        }
    }
    /// `[f_x, f_y]` for holonomic robots.
    pub fn holonomic() -> Self {
        ActionLayout {
            channels: vec![
                Channel {
                    name: "f_x".into(),
                    low: -1.0,
                    high: 1.0,
                    meaning: "force along x: max_force * f_x".into(),
                },
                Channel {
                    name: "f_y".into(),
                    low: -1.0,
                    high: 1.0,
                    meaning: "force along y: max_force * f_y".into(),
                },
            ],
        }
    }
    /// `[v, omega]` for `unicycle_velocity` robots.
    pub fn unicycle_velocity() -> Self {
        ActionLayout {
            channels: vec![
                Channel {
                    name: "v".into(),
                    low: -1.0,
                    high: 1.0,
                    meaning: "forward speed: max_speed * v along the heading".into(),
                },
                Channel {
                    name: "omega".into(),
                    low: -1.0,
                    high: 1.0,
                    meaning: "turn rate: heading += max_turn_rate * omega * dt".into(),
                },
            ],
        }
    }
    /// `[v_x, v_y, omega]` for `holonomic_velocity` robots.
    pub fn holonomic_velocity() -> Self {
        ActionLayout {
            channels: vec![
                Channel {
                    name: "v_x".into(),
                    low: -1.0,
                    high: 1.0,
                    meaning: "velocity along x: max_speed * v_x".into(),
                },
                Channel {
                    name: "v_y".into(),
                    low: -1.0,
                    high: 1.0,
                    meaning: "velocity along y: max_speed * v_y".into(),
                },
                Channel {
                    name: "omega".into(),
                    low: -1.0,
                    high: 1.0,
                    meaning: "turn rate: heading += max_turn_rate * omega * dt".into(),
                },
            ],
        }
    }
    /// The channels of `drive`'s actions.
    pub fn of(drive: crate::robot::Drive) -> Self {
        use crate::robot::Drive;
        match drive {
            Drive::Holonomic => Self::holonomic(),
            Drive::Unicycle => Self::unicycle(),
            Drive::UnicycleVelocity => Self::unicycle_velocity(),
            Drive::HolonomicVelocity => Self::holonomic_velocity(),
        }
    }
    /// Index of the channel called `name`, or an error listing the channels.
    pub fn index(&self, name: &str) -> Result<usize> {
        self.channels
            .iter()
            .position(|c| c.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = self.channels.iter().map(|c| c.name.as_str()).collect();
                Error::input(
                    "action layout",
                    "channels",
                    name,
                    format!("unknown channel (known: {})", names.join(", ")),
                )
            })
    }
    /// Number of channels.
    pub fn len(&self) -> usize {
        self.channels.len()
    }
    /// Whether it has no channels.
    pub fn is_empty(&self) -> bool {
        self.channels.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::glob;
    #[test]
    fn glob_matches_like_a_shell() {
        assert!(glob("pred*.dx", "pred0.dx"));
        assert!(glob("pred*.dx", "pred12.dx"));
        assert!(!glob("pred*.dx", "pred0.dy"));
        assert!(glob("*", "anything"));
        assert!(glob("prey*.dh*", "prey3.dhx"));
        assert!(!glob("prey*.dh*", "pred3.dhx"));
        assert!(glob("self.vx", "self.vx"));
    }
}
