//! Open-loop replay: logged commands drive a simulated robot from the logged pose at each window's start.
//!
//! Each track is put on a grid of step `h` from its first sample: the pose at a grid time is the log's,
//! interpolated linearly between the samples around it (the heading along the shorter arc), and the
//! command is the one in force (that of the last sample at or before it). A grid time within
//! `1e-6 h` of a sample counts as that sample's, so a log written by `swarmlens sim` at its step replays
//! on its own samples. The commands go through the actuator model once per track (they do not depend on
//! the poses), are clipped to the drive's limits as the simulation clips them, and are integrated as the
//! simulation's velocity drives integrate them: for a unicycle `x += v cos(theta) h`, `y += v sin(theta)
//! h`, then `theta += omega h`; for a holonomic base `x += vx h`, `y += vy h`, `theta += omega h`.
//!
//! Windows start every `every` s (default 1 s, overlapping) and last a horizon; a window that reaches
//! past the track's end or leaves the slice is not used, nor one that starts or ends inside a gap of the
//! log ([`crate::log::GAP_FACTOR`] median periods without a sample) or spans a gap longer than
//! `max_gap` (default 0.5 s). Through a shorter gap the command of the last sample before it stays in
//! force, as the canonical log states it. Its errors are the distance between the simulated and
//! the real position at the window's end and the heading difference there.

use super::Params;
use crate::dynamics::{actuator, ActuatorContext};
use crate::error::{Error, Result};
use crate::log::{wrap_angle, Commands, Trajectory, GAP_FACTOR};
use crate::robot::{Drive, Robot};
use crate::sim::AgentInfo;
use serde::Serialize;

/// How a replay is run.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayOptions {
    /// The horizons in s.
    pub horizons: Vec<f64>,
    /// Seconds between window starts.
    pub every: f64,
    /// The grid step in s (`None`: the log's median sample period over all tracks).
    pub h: Option<f64>,
    /// The part of each track used, as fractions of its duration (`(0, 1)`: all of it).
    pub slice: (f64, f64),
    /// The longest gap of the log a window may span, s.
    pub max_gap: f64,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            horizons: vec![1.0, 5.0, 30.0],
            every: 1.0,
            h: None,
            slice: (0.0, 1.0),
            max_gap: 0.5,
        }
    }
}

/// One track on the replay grid.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The robot's id in the log.
    pub id: String,
    /// The time of grid point 0 (the track's first sample), s.
    pub t0: f64,
    /// The real pose `[x, y, theta]` at every grid point.
    pub poses: Vec<[f64; 3]>,
    /// The logged command in force at every grid point, in the drive's action units.
    pub commands: Vec<[f64; 3]>,
    /// Whether grid point `k` lies inside a gap of the log (its pose interpolated across it).
    inside: Vec<bool>,
    /// `long[k]`: how many of the grid intervals before point `k` lie in a gap longer than `max_gap`.
    long: Vec<u32>,
}

impl Prepared {
    /// Whether a window may run from grid point `a` to `b`: neither inside a gap, and no gap longer
    /// than `max_gap` between them.
    pub fn joined(&self, a: usize, b: usize) -> bool {
        self.long[b] == self.long[a] && !self.inside[a] && !self.inside[b]
    }

    /// Whether both ends of the grid interval from `k` to `k + 1` are measured poses (not interpolated
    /// across a gap).
    pub fn measured(&self, k: usize) -> bool {
        !self.inside[k] && !self.inside[k + 1]
    }
}

/// A log on the replay grid, with the robot that replays it.
#[derive(Debug, Clone)]
pub struct Replay {
    /// The robot driven by the commands.
    pub robot: Robot,
    /// Its name (the URDF's robot name), for reports.
    pub robot_name: String,
    /// The grid step in s.
    pub h: f64,
    /// The tracks.
    pub tracks: Vec<Prepared>,
    /// Physical units of one action unit per channel.
    scale: [f64; 3],
    /// The log's name, for reports.
    pub source: String,
}

/// One horizon's errors.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HorizonError {
    /// The horizon in s.
    pub seconds: f64,
    /// The windows measured.
    pub windows: usize,
    /// Median distance between simulated and real position at the windows' ends, m.
    pub median_position_error_m: f64,
    /// 90th percentile of that distance, m.
    pub p90_position_error_m: f64,
    /// Mean of that distance, m.
    pub mean_position_error_m: f64,
    /// Median absolute heading difference at the windows' ends, rad.
    pub median_heading_error_rad: f64,
    /// The same per robot (empty when the log has one robot).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub robots: Vec<RobotError>,
}

/// One robot's errors at one horizon.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotError {
    /// The robot's id.
    pub id: String,
    /// The windows measured.
    pub windows: usize,
    /// Median position error, m.
    pub median_position_error_m: f64,
    /// 90th percentile position error, m.
    pub p90_position_error_m: f64,
    /// Median heading error, rad.
    pub median_heading_error_rad: f64,
}

/// What `replay.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayReport {
    /// The log.
    pub log: String,
    /// The robot file's robot name.
    pub robot: String,
    /// The grid step, s.
    pub step_s: f64,
    /// Seconds between window starts.
    pub every_s: f64,
    /// The slice of each track, as fractions of its duration.
    pub slice: [f64; 2],
    /// The actuator model replayed.
    pub params: Params,
    /// Per horizon, in the order asked.
    pub horizons: Vec<HorizonError>,
}

/// One replayed window's paths, for the figure.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowPath {
    /// The robot's id.
    pub id: String,
    /// The window's start time relative to the track's first sample, s.
    pub start: f64,
    /// The real positions on the grid.
    pub real: Vec<[f64; 2]>,
    /// The simulated positions on the grid.
    pub sim: Vec<[f64; 2]>,
}

/// A window: track, first grid point, steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// The track's index.
    pub track: usize,
    /// The grid point it starts at.
    pub start: usize,
    /// Its length in steps.
    pub steps: usize,
}

impl Replay {
    /// Put `log` on the grid for `robot` (a velocity drive matching the log's commands). `h`: the grid
    /// step (default: the median sample period over all tracks); `max_gap`: the longest gap a window
    /// may span, s.
    pub fn new(
        log: &Trajectory,
        robot_name: &str,
        robot: Robot,
        h: Option<f64>,
        max_gap: f64,
    ) -> Result<Replay> {
        let source = log.source.display().to_string();
        let need =
            match log.commands {
                Commands::None => return Err(Error::input(
                    &log.source,
                    "log",
                    "commands",
                    "the log has no command columns (v, omega or vx, vy, omega): nothing to replay",
                )),
                Commands::Unicycle => Drive::UnicycleVelocity,
                Commands::Holonomic => Drive::HolonomicVelocity,
            };
        if robot.drive != need {
            return Err(Error::input(
                &log.source,
                "log",
                "commands",
                format!(
                    "the log's commands ({}) are for a {} drive; the robot has the {} drive",
                    log.commands.columns().join(", "),
                    need.name(),
                    robot.drive.name()
                ),
            ));
        }
        let scale = robot.command_scale().ok_or_else(|| {
            Error::Invalid(format!("the {} drive takes forces", robot.drive.name()))
        })?;
        let h = match h {
            Some(h) => h,
            None => {
                let mut periods: Vec<f64> = log
                    .tracks
                    .iter()
                    .filter(|t| t.samples.len() > 1)
                    .map(|t| t.median_period())
                    .collect();
                periods.sort_by(f64::total_cmp);
                periods.get(periods.len() / 2).copied().unwrap_or(0.0)
            }
        };
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::input(
                &log.source,
                "log",
                "t",
                "no track has two samples: no sample period to replay at",
            ));
        }
        let tracks = log
            .tracks
            .iter()
            .filter(|t| t.samples.len() > 1)
            .map(|t| prepare(t, h, scale, max_gap))
            .collect();
        Ok(Replay {
            robot,
            robot_name: robot_name.to_string(),
            h,
            tracks,
            scale,
            source,
        })
    }

    /// Every track's commands after the actuator model and the drive's clipping, in physical units.
    pub fn effective(&self, params: &Params) -> Result<Vec<Vec<[f64; 3]>>> {
        let specs = params.actuators(&self.robot, self.h, false)?;
        let agents = [AgentInfo {
            team: 0,
            population: 0,
            robot: self.robot,
        }];
        let n = self.robot.drive.channels();
        let mut out = Vec::with_capacity(self.tracks.len());
        for (k, tr) in self.tracks.iter().enumerate() {
            let mut chain: Vec<_> = specs.iter().map(|s| actuator::build(s, None)).collect();
            for (i, a) in chain.iter_mut().enumerate() {
                a.reset(&agents, k as u64, i);
            }
            let ctx = ActuatorContext {
                dt: self.h,
                agents: &agents,
            };
            let mut eff = Vec::with_capacity(tr.commands.len());
            for c in &tr.commands {
                let mut cmd = [*c];
                for a in &mut chain {
                    a.apply(&ctx, &mut cmd);
                }
                let mut e = [0.0; 3];
                for ch in 0..n {
                    e[ch] = cmd[0][ch].clamp(-1.0, 1.0) * self.scale[ch];
                }
                eff.push(e);
            }
            out.push(eff);
        }
        Ok(out)
    }

    /// The windows of `horizon` s starting every `every` s within `slice` of each track.
    pub fn windows(&self, horizon: f64, every: f64, slice: (f64, f64)) -> Vec<Window> {
        let steps = (horizon / self.h).round().max(1.0) as usize;
        let stride = (every / self.h).round().max(1.0) as usize;
        let mut out = Vec::new();
        for (k, tr) in self.tracks.iter().enumerate() {
            let last = tr.poses.len() - 1;
            let lo = (slice.0 * last as f64).round() as usize;
            let hi = ((slice.1 * last as f64).round() as usize).min(last);
            let mut s = lo;
            while s + steps <= hi {
                if tr.joined(s, s + steps) {
                    out.push(Window {
                        track: k,
                        start: s,
                        steps,
                    });
                }
                s += stride;
            }
        }
        out
    }

    /// Integrate one window with the effective commands `eff` of its track: the simulated pose at each
    /// grid point from its start to its end.
    pub fn integrate(&self, w: Window, eff: &[[f64; 3]], mut each: impl FnMut(&[f64; 3])) {
        let tr = &self.tracks[w.track];
        let mut p = tr.poses[w.start];
        let h = self.h;
        each(&p);
        let unicycle = self.robot.drive == Drive::UnicycleVelocity;
        for e in &eff[w.start..w.start + w.steps] {
            if unicycle {
                let (s, c) = p[2].sin_cos();
                p[0] += e[0] * c * h;
                p[1] += e[0] * s * h;
                p[2] = wrap_angle(p[2] + e[1] * h);
            } else {
                p[0] += e[0] * h;
                p[1] += e[1] * h;
                p[2] = wrap_angle(p[2] + e[2] * h);
            }
            each(&p);
        }
    }

    /// The position and heading errors at the end of each window.
    pub fn errors(&self, windows: &[Window], eff: &[Vec<[f64; 3]>]) -> Vec<[f64; 2]> {
        use rayon::prelude::*;
        // each window on its own: the same numbers on any number of threads
        windows
            .par_iter()
            .map(|&w| {
                let mut end = [0.0; 3];
                self.integrate(w, &eff[w.track], |p| end = *p);
                let real = self.tracks[w.track].poses[w.start + w.steps];
                [
                    (end[0] - real[0]).hypot(end[1] - real[1]),
                    wrap_angle(end[2] - real[2]).abs(),
                ]
            })
            .collect()
    }

    /// Replay `params` at every horizon of `opts`.
    pub fn report(&self, params: &Params, opts: &ReplayOptions) -> Result<ReplayReport> {
        let eff = self.effective(params)?;
        let mut horizons = Vec::with_capacity(opts.horizons.len());
        for &hz in &opts.horizons {
            let windows = self.windows(hz, opts.every, opts.slice);
            let errors = self.errors(&windows, &eff);
            let pos: Vec<f64> = errors.iter().map(|e| e[0]).collect();
            let head: Vec<f64> = errors.iter().map(|e| e[1]).collect();
            let robots = if self.tracks.len() > 1 {
                (0..self.tracks.len())
                    .map(|k| {
                        let mine: Vec<usize> = (0..windows.len())
                            .filter(|&i| windows[i].track == k)
                            .collect();
                        let p: Vec<f64> = mine.iter().map(|&i| pos[i]).collect();
                        let a: Vec<f64> = mine.iter().map(|&i| head[i]).collect();
                        RobotError {
                            id: self.tracks[k].id.clone(),
                            windows: p.len(),
                            median_position_error_m: crate::stats::quantile(&p, 0.5),
                            p90_position_error_m: crate::stats::quantile(&p, 0.9),
                            median_heading_error_rad: crate::stats::quantile(&a, 0.5),
                        }
                    })
                    .collect()
            } else {
                Vec::new()
            };
            horizons.push(HorizonError {
                seconds: hz,
                windows: windows.len(),
                median_position_error_m: crate::stats::quantile(&pos, 0.5),
                p90_position_error_m: crate::stats::quantile(&pos, 0.9),
                mean_position_error_m: if pos.is_empty() {
                    f64::NAN
                } else {
                    pos.iter().sum::<f64>() / pos.len() as f64
                },
                median_heading_error_rad: crate::stats::quantile(&head, 0.5),
                robots,
            });
        }
        Ok(ReplayReport {
            log: self.source.clone(),
            robot: self.robot_name.clone(),
            step_s: self.h,
            every_s: opts.every,
            slice: [opts.slice.0, opts.slice.1],
            params: *params,
            horizons,
        })
    }

    /// Up to `count` windows of `horizon` s per track, spread over the slice, with their real and
    /// simulated paths (for the figure).
    #[allow(clippy::needless_range_loop)] // k is the track index of the windows and of eff alike
    pub fn paths(
        &self,
        params: &Params,
        horizon: f64,
        slice: (f64, f64),
        count: usize,
    ) -> Result<Vec<WindowPath>> {
        let eff = self.effective(params)?;
        let all = self.windows(horizon, self.h, slice);
        let mut out = Vec::new();
        for k in 0..self.tracks.len() {
            let mine: Vec<Window> = all.iter().copied().filter(|w| w.track == k).collect();
            if mine.is_empty() {
                continue;
            }
            let n = count.min(mine.len()).max(1);
            for j in 0..n {
                let w = mine[if n > 1 {
                    j * (mine.len() - 1) / (n - 1)
                } else {
                    0
                }];
                let tr = &self.tracks[k];
                let real = tr.poses[w.start..=w.start + w.steps]
                    .iter()
                    .map(|p| [p[0], p[1]])
                    .collect();
                let mut sim = Vec::with_capacity(w.steps + 1);
                self.integrate(w, &eff[k], |p| sim.push([p[0], p[1]]));
                out.push(WindowPath {
                    id: tr.id.clone(),
                    start: w.start as f64 * self.h,
                    real,
                    sim,
                });
            }
        }
        Ok(out)
    }
}

/// One track on the grid of step `h`, its commands divided by `scale` into action units.
fn prepare(track: &crate::log::Track, h: f64, scale: [f64; 3], max_gap: f64) -> Prepared {
    let s = &track.samples;
    let t0 = s[0].t;
    let span = s[s.len() - 1].t - t0;
    let n = (span / h + 1e-6).floor() as usize;
    let gap_limit = GAP_FACTOR * track.median_period();
    let eps = 1e-6 * h;
    let mut poses = Vec::with_capacity(n + 1);
    let mut commands = Vec::with_capacity(n + 1);
    let mut inside = Vec::with_capacity(n + 1);
    let mut long = Vec::with_capacity(n + 1);
    let (mut i, mut in_long, mut prev_long) = (0usize, 0u32, false);
    for k in 0..=n {
        let t = t0 + k as f64 * h;
        while i + 1 < s.len() && s[i + 1].t <= t + eps {
            i += 1;
        }
        let a = s[i];
        let pose = if (a.t - t).abs() <= eps || i + 1 == s.len() {
            [a.x, a.y, a.theta]
        } else {
            let b = s[i + 1];
            let f = (t - a.t) / (b.t - a.t);
            [
                a.x + (b.x - a.x) * f,
                a.y + (b.y - a.y) * f,
                wrap_angle(a.theta + wrap_angle(b.theta - a.theta) * f),
            ]
        };
        // inside a gap: strictly between two samples too far apart
        let span = if i + 1 < s.len() {
            s[i + 1].t - a.t
        } else {
            0.0
        };
        let gap = span > gap_limit && (a.t - t).abs() > eps;
        let is_long = gap && span > max_gap;
        if k > 0 && (is_long || prev_long) {
            in_long += 1;
        }
        prev_long = is_long;
        inside.push(gap);
        long.push(in_long);
        poses.push(pose);
        let mut c = [0.0; 3];
        for ch in 0..3 {
            if scale[ch] > 0.0 {
                c[ch] = a.cmd[ch] / scale[ch];
            }
        }
        commands.push(c);
    }
    Prepared {
        id: track.id.clone(),
        t0,
        poses,
        commands,
        inside,
        long,
    }
}
