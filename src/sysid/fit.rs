//! System identification: the actuator model that minimises the open-loop replay error.
//!
//! Each candidate model is a set of terms (delay, gains, lag, angular-rate bias); the nominal model, with
//! none, is always a candidate. A candidate is fitted on the first part of the slice (all but its last
//! `validation` fraction) by minimising the sum over horizons of the mean position error at the
//! windows' ends, each divided by the nominal model's (so every horizon weighs the same): Nelder-Mead
//! (the `argmin` crate) over the continuous terms for each delay, the delay itself (whole steps) by a
//! local search from the delay that best fits with the other terms at their nominal values. The chosen
//! candidate is the one whose worst ratio, over the horizons, of its median position error to the
//! nominal model's on the validation part is the smallest (the simpler one on a tie; the nominal model's
//! ratio is 1, so a candidate that does not help there is not chosen). It is then fitted again on the
//! whole slice, and its noise estimated from the residuals ([`super::estimate_noise`]).

use super::replay::Window;
use super::{estimate_noise, NoiseEstimate, Params, Replay, ReplayOptions, MIN_LAG};
use crate::error::{Error, Result};
use crate::robot::Drive;
use argmin::core::{CostFunction, Executor};
use argmin::solver::neldermead::NelderMead;
use serde::Serialize;

/// A term of the actuator model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Term {
    /// The transport delay.
    Delay,
    /// A gain per channel.
    Gain,
    /// The first-order lag.
    Lag,
    /// A constant angular-rate offset.
    Bias,
}

/// A candidate model: its name and terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Candidate {
    /// The name reports use (`delay+gain+lag`).
    pub name: &'static str,
    /// Its terms.
    pub terms: &'static [Term],
}

/// The candidates `sysid` compares, simplest first.
pub const CANDIDATES: [Candidate; 6] = [
    Candidate {
        name: "nominal",
        terms: &[],
    },
    Candidate {
        name: "delay",
        terms: &[Term::Delay],
    },
    Candidate {
        name: "delay+gain",
        terms: &[Term::Delay, Term::Gain],
    },
    Candidate {
        name: "delay+gain+bias",
        terms: &[Term::Delay, Term::Gain, Term::Bias],
    },
    Candidate {
        name: "delay+gain+lag",
        terms: &[Term::Delay, Term::Gain, Term::Lag],
    },
    Candidate {
        name: "delay+gain+lag+bias",
        terms: &[Term::Delay, Term::Gain, Term::Lag, Term::Bias],
    },
];

/// How `sysid` fits.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// The horizons, window spacing, grid step and slice of the logs to fit on.
    pub replay: ReplayOptions,
    /// The last fraction of the slice that chooses among the candidates.
    pub validation: f64,
    /// The longest delay searched, s.
    pub max_delay_s: f64,
    /// The candidates compared (the nominal model is added when missing).
    pub candidates: Vec<Candidate>,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            replay: ReplayOptions::default(),
            validation: 0.25,
            max_delay_s: 0.5,
            candidates: CANDIDATES.to_vec(),
        }
    }
}

/// One horizon of a candidate's validation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Validation {
    /// The horizon, s.
    pub seconds: f64,
    /// Windows on the validation part.
    pub windows: usize,
    /// The candidate's median position error there, m.
    pub median_position_error_m: f64,
    /// The nominal model's, m.
    pub nominal_median_position_error_m: f64,
    /// The first divided by the second.
    pub ratio: f64,
}

/// One candidate, fitted and validated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CandidateResult {
    /// The candidate's name.
    pub name: String,
    /// Its terms.
    pub terms: Vec<Term>,
    /// Its parameters fitted on the fitting part.
    pub params: Params,
    /// The objective there (the sum over horizons of mean error over the nominal's; the nominal: the
    /// number of horizons).
    pub objective: f64,
    /// Per horizon on the validation part.
    pub validation: Vec<Validation>,
    /// The largest validation ratio over the horizons.
    pub worst_ratio: f64,
    /// How many times the replay error was evaluated.
    pub evaluations: usize,
}

/// What `fit.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    /// The chosen candidate's name.
    pub chosen: String,
    /// Its parameters, fitted on the whole slice, with the noise: usable as `--params`.
    pub params: Params,
    /// The grid step, s.
    pub step_s: f64,
    /// The slice of each track fitted on, as fractions of its duration.
    pub slice: [f64; 2],
    /// Its fitting part (the rest of the slice is the validation part).
    pub fitting_part: [f64; 2],
    /// Every candidate.
    pub candidates: Vec<CandidateResult>,
    /// The noise estimate behind `params.noise_std`.
    pub noise: NoiseEstimate,
}

/// Which continuous parameters a candidate fits, and where in the parameter vector.
#[derive(Debug, Clone, Copy)]
struct Layout {
    /// The channels with a gain (the first `gains` of the vector).
    gains: usize,
    lag: bool,
    bias: bool,
    /// The angular-rate channel (the bias's).
    omega: usize,
}

impl Layout {
    fn of(c: &Candidate, drive: Drive) -> Layout {
        let channels = drive.channels();
        Layout {
            gains: if c.terms.contains(&Term::Gain) {
                channels
            } else {
                0
            },
            lag: c.terms.contains(&Term::Lag),
            bias: c.terms.contains(&Term::Bias),
            omega: channels - 1,
        }
    }
    fn len(&self) -> usize {
        self.gains + self.lag as usize + self.bias as usize
    }
    /// The starting point and the simplex's steps.
    fn start(&self) -> (Vec<f64>, Vec<f64>) {
        let mut x = vec![1.0; self.gains];
        let mut step = vec![0.05; self.gains];
        if self.lag {
            x.push(0.05);
            step.push(0.1);
        }
        if self.bias {
            x.push(0.0);
            step.push(0.02);
        }
        (x, step)
    }
    fn params(&self, x: &[f64], delay_s: f64) -> Params {
        let mut p = Params {
            delay_s,
            ..Params::NOMINAL
        };
        p.gain[..self.gains].copy_from_slice(&x[..self.gains]);
        let mut k = self.gains;
        if self.lag {
            let tau = x[k];
            p.lag_tau_s = if tau >= MIN_LAG { tau } else { 0.0 };
            k += 1;
        }
        if self.bias {
            p.bias[self.omega] = x[k];
        }
        p
    }
}

/// The replay error of a parameter vector on a set of windows.
struct Objective<'a> {
    replay: &'a Replay,
    /// Windows per horizon.
    windows: &'a [Vec<Window>],
    /// The nominal model's mean error per horizon.
    base: &'a [f64],
    layout: Layout,
    delay_s: f64,
    evaluations: &'a std::cell::Cell<usize>,
}

impl Objective<'_> {
    fn value(&self, p: &Params) -> Result<f64> {
        self.evaluations.set(self.evaluations.get() + 1);
        let eff = self.replay.effective(p)?;
        Ok(mean_errors(self.replay, self.windows, &eff)
            .iter()
            .zip(self.base)
            .map(|(e, b)| if *b > 0.0 { e / b } else { *e })
            .sum())
    }
}

impl CostFunction for Objective<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
        // a negative lag is no lag: the cost is flat there, and the simplex walks back
        self.value(&self.layout.params(x, self.delay_s))
            .map_err(|e| argmin::core::Error::msg(e.to_string()))
    }
}

/// The mean position error per horizon.
fn mean_errors(replay: &Replay, windows: &[Vec<Window>], eff: &[Vec<[f64; 3]>]) -> Vec<f64> {
    windows
        .iter()
        .map(|w| {
            let e = replay.errors(w, eff);
            if e.is_empty() {
                0.0
            } else {
                e.iter().map(|x| x[0]).sum::<f64>() / e.len() as f64
            }
        })
        .collect()
}

/// Fit one candidate on `windows`: the parameters and the objective.
fn fit_candidate(
    replay: &Replay,
    c: &Candidate,
    windows: &[Vec<Window>],
    max_delay: usize,
) -> Result<(Params, f64, usize)> {
    let nominal_eff = replay.effective(&Params::NOMINAL)?;
    let base = mean_errors(replay, windows, &nominal_eff);
    let layout = Layout::of(c, replay.robot.drive);
    let (x0, step) = layout.start();
    let h = replay.h;
    let evaluations = std::cell::Cell::new(0);
    let objective = |delay: usize| Objective {
        replay,
        windows,
        base: &base,
        layout,
        delay_s: delay as f64 * h,
        evaluations: &evaluations,
    };
    // the continuous terms at a delay: their best value and where
    let solve = |delay: usize| -> Result<(f64, Vec<f64>)> {
        let o = objective(delay);
        if layout.len() == 0 {
            let v = o.value(&layout.params(&x0, delay as f64 * h))?;
            return Ok((v, x0.clone()));
        }
        let mut simplex = vec![x0.clone()];
        for (i, s) in step.iter().enumerate() {
            let mut x = x0.clone();
            x[i] += s;
            simplex.push(x);
        }
        let solver = NelderMead::new(simplex)
            .with_sd_tolerance(1e-7)
            .map_err(|e| Error::Invalid(format!("sysid: {e}")))?;
        let res = Executor::new(o, solver)
            .configure(|s| s.max_iters(400))
            .run()
            .map_err(|e| Error::Invalid(format!("sysid: {e}")))?;
        let state = res.state();
        let best = state.best_param.clone().unwrap_or_else(|| x0.clone());
        Ok((state.best_cost, best))
    };
    if !c.terms.contains(&Term::Delay) {
        let (v, x) = solve(0)?;
        return Ok((layout.params(&x, 0.0), v, evaluations.get()));
    }
    // the delay that fits best with the other terms nominal, then a local search from it
    let mut start = (f64::INFINITY, 0);
    for d in 0..=max_delay {
        let o = objective(d);
        let v = o.value(&layout.params(&x0, d as f64 * h))?;
        if v < start.0 {
            start = (v, d);
        }
    }
    let mut memo: std::collections::BTreeMap<usize, (f64, Vec<f64>)> = Default::default();
    let mut at = start.1;
    memo.insert(at, solve(at)?);
    loop {
        let mut moved = false;
        for next in [at.checked_sub(1), (at < max_delay).then_some(at + 1)]
            .into_iter()
            .flatten()
        {
            if let std::collections::btree_map::Entry::Vacant(e) = memo.entry(next) {
                e.insert(solve(next)?);
            }
            if memo[&next].0 < memo[&at].0 {
                at = next;
                moved = true;
                break;
            }
        }
        if !moved {
            break;
        }
    }
    let (v, x) = &memo[&at];
    Ok((layout.params(x, at as f64 * h), *v, evaluations.get()))
}

/// Windows per horizon on `slice`.
fn windows_on(replay: &Replay, opts: &ReplayOptions, slice: (f64, f64)) -> Vec<Vec<Window>> {
    opts.horizons
        .iter()
        .map(|&hz| replay.windows(hz, opts.every, slice))
        .collect()
}

/// Fit the actuator model to `replay`'s log (see the module documentation); `progress` is told each
/// candidate's name as it starts.
pub fn fit(
    replay: &Replay,
    opts: &FitOptions,
    mut progress: impl FnMut(&str),
) -> Result<FitReport> {
    let (s0, s1) = opts.replay.slice;
    let split = s0 + (s1 - s0) * (1.0 - opts.validation);
    let fitting = windows_on(replay, &opts.replay, (s0, split));
    let validating = windows_on(replay, &opts.replay, (split, s1));
    if let Some(i) = fitting.iter().position(|w| w.is_empty()) {
        return Err(Error::Invalid(format!(
            "{}: no window of {} s fits in the fitting part of the slice (make the slice longer or \
             the horizon shorter)",
            replay.source, opts.replay.horizons[i]
        )));
    }
    if let Some(i) = validating.iter().position(|w| w.is_empty()) {
        return Err(Error::Invalid(format!(
            "{}: no window of {} s fits in the validation part of the slice (the last {}% of it)",
            replay.source,
            opts.replay.horizons[i],
            opts.validation * 100.0
        )));
    }
    let max_delay = (opts.max_delay_s / replay.h).round() as usize;
    let median = |w: &[Window], eff: &[Vec<[f64; 3]>]| {
        let e: Vec<f64> = replay.errors(w, eff).iter().map(|x| x[0]).collect();
        crate::stats::quantile(&e, 0.5)
    };
    let nominal_eff = replay.effective(&Params::NOMINAL)?;
    let nominal_val: Vec<f64> = validating.iter().map(|w| median(w, &nominal_eff)).collect();
    let mut candidates: Vec<Candidate> = opts.candidates.clone();
    if !candidates.iter().any(|c| c.terms.is_empty()) {
        candidates.insert(0, CANDIDATES[0]);
    }
    let mut results = Vec::new();
    for c in &candidates {
        progress(c.name);
        let (params, objective, evaluations) = fit_candidate(replay, c, &fitting, max_delay)?;
        let eff = replay.effective(&params)?;
        let validation: Vec<Validation> = validating
            .iter()
            .zip(&opts.replay.horizons)
            .zip(&nominal_val)
            .map(|((w, &seconds), &nominal)| {
                let m = median(w, &eff);
                Validation {
                    seconds,
                    windows: w.len(),
                    median_position_error_m: m,
                    nominal_median_position_error_m: nominal,
                    ratio: if nominal > 0.0 { m / nominal } else { 1.0 },
                }
            })
            .collect();
        let worst_ratio = validation.iter().map(|v| v.ratio).fold(0.0, f64::max);
        results.push(CandidateResult {
            name: c.name.to_string(),
            terms: c.terms.to_vec(),
            params,
            objective,
            validation,
            worst_ratio,
            evaluations,
        });
    }
    // the smallest worst ratio; on a tie, the simpler (earlier) candidate
    let best = (0..results.len())
        .min_by(|&a, &b| {
            results[a]
                .worst_ratio
                .total_cmp(&results[b].worst_ratio)
                .then(a.cmp(&b))
        })
        .unwrap_or(0);
    let chosen = candidates[best];
    progress(&format!("{} (refitted on the whole slice)", chosen.name));
    let whole = windows_on(replay, &opts.replay, (s0, s1));
    let (mut params, _, _) = fit_candidate(replay, &chosen, &whole, max_delay)?;
    let noise = estimate_noise(replay, &params, (s0, s1))?;
    params.noise_std = noise.std;
    params.noise_step_s = replay.h;
    Ok(FitReport {
        chosen: chosen.name.to_string(),
        params,
        step_s: replay.h,
        slice: [s0, s1],
        fitting_part: [s0, split],
        candidates: results,
        noise,
    })
}
