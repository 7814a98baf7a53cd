//! Stage 3 of loading a URDF file: the kinematic tree (joints' links exist, one parent per link, no
//! cycle, one root) and every link's pose in the root frame.

use super::footprint::pose;
use super::scan::Scan;
use super::MAX_LINKS;
use crate::error::{Error, Result};
use nalgebra::Isometry3;
use std::collections::{HashMap, VecDeque};
use std::path::Path;

/// The kinematic tree: links and joints by index.
#[derive(Debug)]
pub(super) struct Tree {
    pub(super) root: usize,
    /// For each joint, its (parent, child) link.
    pub(super) ends: Vec<(usize, usize)>,
    /// For each link, the joint whose child it is.
    parent_joint: Vec<Option<usize>>,
    /// For each link, the joints whose parent it is, in file order.
    pub(super) child_joints: Vec<Vec<usize>>,
}

impl Tree {
    pub(super) fn new(model: &urdf_rs::Robot, scan: &Scan, path: &Path) -> Result<Tree> {
        let robot = format!("robot {}", model.name);
        if model.links.is_empty() {
            return Err(Error::input(path, robot, "link", "the robot has no <link>"));
        }
        if model.links.len() > MAX_LINKS {
            return Err(Error::input(
                path,
                robot,
                "link",
                format!("{} links, at most {MAX_LINKS} allowed", model.links.len()),
            ));
        }
        let mut index: HashMap<&str, usize> = HashMap::new();
        for (k, link) in model.links.iter().enumerate() {
            if index.insert(&link.name, k).is_some() {
                return Err(Error::input(
                    path,
                    scan.link(&link.name),
                    "name",
                    "a second link of this name",
                ));
            }
        }
        let n = model.links.len();
        let mut ends = Vec::with_capacity(model.joints.len());
        let mut parent_joint: Vec<Option<usize>> = vec![None; n];
        let mut child_joints: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (j, joint) in model.joints.iter().enumerate() {
            let lookup = |field: &str, name: &str| -> Result<usize> {
                index.get(name).copied().ok_or_else(|| {
                    Error::input(
                        path,
                        scan.joint(&joint.name),
                        field,
                        format!("link {name:?} does not exist"),
                    )
                })
            };
            let parent = lookup("parent", &joint.parent.link)?;
            let child = lookup("child", &joint.child.link)?;
            if let Some(other) = parent_joint[child] {
                return Err(Error::input(
                    path,
                    scan.joint(&joint.name),
                    "child",
                    format!(
                        "link {} is already the child of joint {}; a link has at most one parent joint",
                        joint.child.link, model.joints[other].name
                    ),
                ));
            }
            parent_joint[child] = Some(j);
            child_joints[parent].push(j);
            ends.push((parent, child));
        }

        // Cycles: walk up from every link, iteratively; a link met twice on one walk closes a cycle.
        let mut state = vec![0u8; n]; // 0 unvisited, 1 on the current walk, 2 done
        for start in 0..n {
            let mut walk = Vec::new();
            let mut cur = start;
            while state[cur] == 0 {
                state[cur] = 1;
                walk.push(cur);
                match parent_joint[cur] {
                    Some(j) => cur = ends[j].0,
                    None => break,
                }
            }
            if state[cur] == 1 && parent_joint[cur].is_some() {
                if let Some(at) = walk.iter().position(|&l| l == cur) {
                    let mut joints: Vec<usize> =
                        walk[at..].iter().filter_map(|&l| parent_joint[l]).collect();
                    joints.reverse();
                    let closing = joints.iter().copied().max().unwrap_or(0);
                    let chain: Vec<String> = joints
                        .iter()
                        .map(|&j| {
                            let jt = &model.joints[j];
                            format!("{} -> {} ({})", jt.parent.link, jt.child.link, jt.name)
                        })
                        .collect();
                    return Err(Error::input(
                        path,
                        scan.joint(&model.joints[closing].name),
                        "child",
                        format!(
                            "closes a cycle of joints: {}; the links of a URDF form a tree",
                            chain.join(", ")
                        ),
                    ));
                }
            }
            for l in walk {
                state[l] = 2;
            }
        }

        let roots: Vec<usize> = (0..n).filter(|&l| parent_joint[l].is_none()).collect();
        match roots.as_slice() {
            [root] => Ok(Tree {
                root: *root,
                ends,
                parent_joint,
                child_joints,
            }),
            [] => Err(Error::input(
                path,
                robot,
                "joint",
                "no root link: every link is some joint's child",
            )),
            [first, second, ..] => {
                let names: Vec<&str> = roots
                    .iter()
                    .map(|&l| model.links[l].name.as_str())
                    .collect();
                Err(Error::input(
                    path,
                    scan.link(&model.links[*second].name),
                    "parent",
                    format!(
                        "a second root link besides {} (no joint has it as child; roots: {}): a URDF \
                         has exactly one root, connect it with a joint",
                        model.links[*first].name,
                        names.join(", ")
                    ),
                ))
            }
        }
    }

    /// Every link's pose in the root frame, joints at zero position.
    pub(super) fn root_poses(&self, model: &urdf_rs::Robot) -> Vec<Isometry3<f64>> {
        let mut poses = vec![Isometry3::identity(); self.parent_joint.len()];
        let mut queue = VecDeque::from([self.root]);
        while let Some(l) = queue.pop_front() {
            for &j in &self.child_joints[l] {
                let child = self.ends[j].1;
                poses[child] = poses[l] * pose(&model.joints[j].origin);
                queue.push_back(child);
            }
        }
        poses
    }
}
