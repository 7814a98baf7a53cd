//! The clock rules every reader applies, in one place: a repeated stamp's later sample is dropped and
//! reported, time going backwards is refused (the reader names the file and line), and gaps longer than
//! [`GAP_FACTOR`] median periods, or where the format marked samples missing, are reported.

use super::{LogIssue, Sample, Track, Trajectory, GAP_FACTOR};
use std::collections::HashMap;
use std::path::PathBuf;

/// A sample older than the track's last one: that one's time and line (or record).
pub(crate) struct Backwards {
    /// The time of the track's last sample, s.
    pub prev_t: f64,
    /// Its line (or record).
    pub prev_at: usize,
}

/// One track being read.
struct TrackBuilder {
    id: String,
    samples: Vec<Sample>,
    /// The line (or record) of each sample.
    lines: Vec<usize>,
    /// Whether samples were missing (e.g. an occluded rigid body) just before each sample.
    after_hole: Vec<bool>,
    /// Whether samples are missing since the last one.
    hole: bool,
}

/// The tracks of a log being read, in the order the log first names them, and its issues keyed by line
/// (or record) so that they come out in file order.
#[derive(Default)]
pub(crate) struct Tracks {
    builders: Vec<TrackBuilder>,
    index: HashMap<String, usize>,
    issues: Vec<(usize, LogIssue)>,
}

impl Tracks {
    /// The index of robot `id`'s track, created (empty) if new.
    pub fn declare(&mut self, id: &str) -> usize {
        if let Some(&i) = self.index.get(id) {
            return i;
        }
        self.builders.push(TrackBuilder {
            id: id.to_string(),
            samples: Vec::new(),
            lines: Vec::new(),
            after_hole: Vec::new(),
            hole: false,
        });
        self.index.insert(id.to_string(), self.builders.len() - 1);
        self.builders.len() - 1
    }

    /// Add a sample of robot `id` read at `line`: a repeated time is reported and the sample dropped, an
    /// earlier time than the track's last is refused.
    pub fn push(&mut self, id: &str, line: usize, s: Sample) -> Result<(), Backwards> {
        let i = self.declare(id);
        let b = &mut self.builders[i];
        if let (Some(last), Some(&prev_at)) = (b.samples.last(), b.lines.last()) {
            if s.t < last.t {
                return Err(Backwards {
                    prev_t: last.t,
                    prev_at,
                });
            }
            if s.t == last.t {
                self.issues.push((
                    line,
                    LogIssue::Duplicate {
                        id: id.to_string(),
                        t: s.t,
                        line: Some(line),
                    },
                ));
                return Ok(());
            }
        }
        b.samples.push(s);
        b.lines.push(line);
        b.after_hole.push(b.hole);
        b.hole = false;
        Ok(())
    }

    /// Mark samples of robot `id` missing at this point (reported as a gap between its neighbours).
    pub fn missing(&mut self, id: &str) {
        let i = self.declare(id);
        self.builders[i].hole = true;
    }

    /// Report an issue that has no line (units, frames): it comes before the others.
    pub fn note(&mut self, message: String) {
        self.issues.push((0, LogIssue::Units { message }));
    }

    /// The trajectory: every track with its gaps reported, the issues in file order.
    pub fn finish(mut self, source: PathBuf, commands: super::Commands) -> Trajectory {
        let mut tracks = Vec::with_capacity(self.builders.len());
        for b in self.builders {
            let track = Track {
                id: b.id,
                samples: b.samples,
            };
            let limit = GAP_FACTOR * track.median_period();
            for (i, w) in track.samples.windows(2).enumerate() {
                if b.after_hole[i + 1] || (limit > 0.0 && w[1].t - w[0].t > limit) {
                    self.issues.push((
                        b.lines[i + 1],
                        LogIssue::Gap {
                            id: track.id.clone(),
                            from: w[0].t,
                            to: w[1].t,
                            line: Some(b.lines[i + 1]),
                        },
                    ));
                }
            }
            tracks.push(track);
        }
        self.issues.sort_by_key(|(line, _)| *line);
        Trajectory {
            source,
            commands,
            tracks,
            issues: self.issues.into_iter().map(|(_, i)| i).collect(),
        }
    }
}
