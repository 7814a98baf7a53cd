//! A log written while a simulation runs: one sample per robot and step, each holding the command given
//! for the step that follows it (what a real robot's log holds: the command in force at the pose's
//! time).

use super::{Commands, Sample, Track, Trajectory};
use std::path::PathBuf;

/// Collects a run's samples into a [`Trajectory`].
#[derive(Debug, Clone)]
pub struct Recorder {
    commands: Commands,
    tracks: Vec<Track>,
}

impl Recorder {
    /// A recorder for robots named `ids`, whose commands are of the kind `commands`.
    pub fn new(ids: Vec<String>, commands: Commands) -> Self {
        Recorder {
            commands,
            tracks: ids
                .into_iter()
                .map(|id| Track {
                    id,
                    samples: Vec::new(),
                })
                .collect(),
        }
    }

    /// Every robot's pose `[x, y, theta]` at time `t`, in robot order; their commands are zero until
    /// [`Self::command`] sets them.
    pub fn poses(&mut self, t: f64, poses: impl IntoIterator<Item = [f64; 3]>) {
        for (track, p) in self.tracks.iter_mut().zip(poses) {
            track.samples.push(Sample {
                t,
                x: p[0],
                y: p[1],
                theta: p[2],
                cmd: [0.0; 3],
            });
        }
    }

    /// Robot `i`'s command in force from its last pose on (m/s and rad/s, the drive's channels).
    pub fn command(&mut self, i: usize, cmd: [f64; 3]) {
        if let Some(s) = self.tracks.get_mut(i).and_then(|t| t.samples.last_mut()) {
            s.cmd = cmd;
        }
    }

    /// The log, named as coming from `source`.
    pub fn finish(self, source: impl Into<PathBuf>) -> Trajectory {
        Trajectory {
            source: source.into(),
            commands: self.commands,
            tracks: self.tracks,
            issues: Vec::new(),
        }
    }
}
