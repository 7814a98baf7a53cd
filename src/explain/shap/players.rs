//! The players of the attribution game: features, groups of features, or features under a group
//! structure (Owen values).

use crate::bail;
use crate::error::Result;
use crate::task::layout::ObsLayout;

/// A partition of the input features into named groups (e.g. an observation layout's groups).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Groups {
    names: Vec<String>,
    members: Vec<Vec<usize>>,
}

impl Groups {
    /// Groups from `(name, feature indices)` pairs; every group non-empty, no feature in two groups.
    /// That the groups cover every input is checked when they are given to an explainer.
    pub fn new(groups: Vec<(String, Vec<usize>)>) -> Result<Self> {
        if groups.is_empty() {
            bail!("no feature groups given");
        }
        let mut seen = std::collections::BTreeMap::new();
        for (name, members) in &groups {
            if members.is_empty() {
                bail!("feature group {name:?} is empty");
            }
            for &i in members {
                if let Some(other) = seen.insert(i, name.clone()) {
                    bail!("feature {i} is in both group {other:?} and group {name:?}");
                }
            }
        }
        let (names, members) = groups.into_iter().unzip();
        Ok(Groups { names, members })
    }

    /// The groups of an observation layout, in order of first appearance.
    pub fn from_layout(layout: &ObsLayout) -> Self {
        let (names, members) = layout.groups().into_iter().unzip();
        Groups { names, members }
    }

    /// One group per feature, named `names[i]`.
    pub fn singletons(names: &[String]) -> Self {
        Groups {
            names: names.to_vec(),
            members: (0..names.len()).map(|i| vec![i]).collect(),
        }
    }

    /// Number of groups.
    pub fn len(&self) -> usize {
        self.members.len()
    }

    /// Whether there are no groups (never true for groups built by [`Groups::new`]).
    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }

    /// The group names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The feature indices of every group.
    pub fn members(&self) -> &[Vec<usize>] {
        &self.members
    }

    /// Check that the groups partition the features `0..inputs`.
    pub fn check_partition(&self, inputs: usize) -> Result<()> {
        let mut covered = vec![false; inputs];
        for (name, m) in self.names.iter().zip(&self.members) {
            for &i in m {
                if i >= inputs {
                    bail!("feature group {name:?} names feature {i}, but the model has {inputs} inputs");
                }
                if covered[i] {
                    bail!("feature {i} is in two groups");
                }
                covered[i] = true;
            }
        }
        if let Some(i) = covered.iter().position(|c| !c) {
            bail!("feature {i} is in no group (the groups must cover every input)");
        }
        Ok(())
    }
}

/// Who plays the attribution game.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Players {
    /// One player per input feature: the ordinary Shapley values.
    #[default]
    Features,
    /// One player per group: the Shapley values of the groups (one value per group), the features of a
    /// group always entering a coalition together.
    Groups(Groups),
    /// One value per feature, under the coalition structure of the groups (Owen values): the groups play
    /// the game among themselves and the features of a group share their group's value. A feature's
    /// values summed over its group equal the group's [`Players::Groups`] value exactly; with singleton
    /// groups (or one group of everything) these are the ordinary Shapley values.
    Owen(Groups),
}
