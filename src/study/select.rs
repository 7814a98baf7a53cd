//! Choosing the model of a training run among its snapshots on validation seeds, by the behaviour targets
//! of the shipped model it would replace, and installing it (`swarmlens study select`).
//!
//! A run is the `--out` of `swarmlens train` with `snapshot_every` set: `RUN/snapshots/epNNNNN/` and the
//! final `RUN/model/`. Every candidate is evaluated ([`crate::eval`]) on the validation seeds `seed ..
//! seed + episodes - 1` (by default 2000 on, disjoint from the test seeds 1000-1009 the models' READMEs
//! report, so the choice does not see the test episodes) and scored by its [`Target`]'s rule:
//!
//! - [`Target::Assembly`]: on the star and the letter B (training shapes; the left-out hexagon is never
//!   looked at), 300 steps: coverage >= 0.8 and reward collisions < 0.05 per robot-step on each; the star's
//!   critic ([`crate::explain::figure::critic`], the first 10 validation seeds) with its in-shape mean
//!   above the out-shape mean at every step, and the top-10% cells' distance from the outline lower at the
//!   last step than at the first; tie-break: the summed coverage.
//! - [`Target::PursuitOpen`] (and [`Target::PursuitOpenBody`]): final polarisation >= 0.7 and
//!   nearest-prey distance <= 0.75 of its start with predators; polarisation >= 0.7 and nearest-prey
//!   distance within 10% of step 50 without; tie-break: the sum of the two polarisations.
//! - [`Target::PursuitWalled`]: milling >= 0.4 and wall contacts < 1% of prey-steps, with and without
//!   predators, and the confined-arena critic ([`crate::explain::figure::confined`] on each validation
//!   seed) above its at-wall value in >= 90% of prey-steps on average; tie-break: the summed milling.
//!
//! The candidate meeting most targets (on the validation means) wins; ties go to the larger tie-break,
//! then to the earlier candidate. Every candidate's figures go to `RUN/selection.csv`, the choice to
//! `RUN/selection.json`; [`install`] copies the chosen networks over `models/NAME`.

use super::table::{self, Cell, Row};
use crate::error::{Error, Result};
use crate::eval::{run_episodes, summary::summary, EvalOptions};
use crate::explain::figure::confined::{self, ConfinedOptions};
use crate::explain::figure::critic::{self, CriticOptions};
use crate::explain::figure::scene::Scene;
use crate::explain::probe::ProbeState;
use std::path::{Path, PathBuf};

/// Whose targets score the candidates: the shipped model the run would replace.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// `models/assembly`.
    Assembly,
    /// `models/pursuit_open`.
    PursuitOpen,
    /// `models/pursuit_open_body`.
    PursuitOpenBody,
    /// `models/pursuit_walled`.
    PursuitWalled,
}

impl Target {
    /// The model's name: `assembly`, `pursuit_open`, `pursuit_open_body`, `pursuit_walled`.
    pub fn name(self) -> &'static str {
        match self {
            Target::Assembly => "assembly",
            Target::PursuitOpen => "pursuit_open",
            Target::PursuitOpenBody => "pursuit_open_body",
            Target::PursuitWalled => "pursuit_walled",
        }
    }
}

/// A selection.
#[derive(Debug, Clone, PartialEq)]
pub struct SelectOptions {
    /// Whose targets.
    pub target: Target,
    /// The training run's output directory.
    pub run: PathBuf,
    /// Validation episodes per candidate (> 0).
    pub episodes: u64,
    /// The first validation seed.
    pub seed: u64,
    /// World overrides `KEY=VALUE` for every world the candidates run in (e.g. `dynamics.filter.shield.range=1.01`
    /// for a policy trained under the safety shield).
    pub set: Vec<String>,
    /// The probes' own state in the critic and confined analyses (every committed `selection.csv` was
    /// made with [`ProbeState::Nearest`]).
    pub probe_state: ProbeState,
    /// Take the figures from the run's `selection.csv` instead of evaluating again.
    pub reuse: bool,
    /// The repository: `worlds/` holds the worlds the candidates run in, `models/NAME` the installed
    /// model.
    pub repo: PathBuf,
}

impl SelectOptions {
    /// The defaults: 5 episodes from seed 2000, no overrides, the `nearest` probe state, the current
    /// directory as the repository.
    pub fn new(target: Target, run: impl Into<PathBuf>) -> Self {
        SelectOptions {
            target,
            run: run.into(),
            episodes: 5,
            seed: 2000,
            set: Vec::new(),
            probe_state: ProbeState::Nearest,
            reuse: false,
            repo: PathBuf::from("."),
        }
    }

    fn world(&self, name: &str) -> PathBuf {
        self.repo.join("worlds").join(format!("{name}.toml"))
    }
}

/// The outcome: every candidate's row (`model`, `targets_met`, `tie_break`, the figures) and the chosen
/// one.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    /// One row per candidate, in candidate order.
    pub rows: Vec<Row>,
    /// The index of the chosen row.
    pub chosen: usize,
}

impl Selection {
    /// The chosen candidate's directory, relative to the run (`snapshots/ep00200`, `model`).
    pub fn model(&self) -> String {
        match table::get(&self.rows[self.chosen], "model") {
            Some(Cell::Text(m)) => m.clone(),
            _ => String::new(),
        }
    }
}

/// The candidates of a run, relative to it: every directory of `snapshots/` in name order, then `model`.
pub fn candidates(run: &Path) -> Result<Vec<String>> {
    let mut out = Vec::new();
    let snaps = run.join("snapshots");
    if snaps.is_dir() {
        for e in std::fs::read_dir(&snaps).map_err(|e| Error::io(&snaps, e))? {
            let e = e.map_err(|e| Error::io(&snaps, e))?;
            if e.path().is_dir() {
                out.push(format!("snapshots/{}", e.file_name().to_string_lossy()));
            }
        }
    }
    out.sort();
    if run.join("model").is_dir() {
        out.push("model".into());
    }
    if out.is_empty() {
        return Err(Error::io(run, "no snapshots/ and no model/"));
    }
    Ok(out)
}

/// A temporary folder for the figures a score is read from, removed when dropped.
struct Scratch(PathBuf);

impl Scratch {
    fn new() -> Result<Scratch> {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let dir =
            std::env::temp_dir().join(format!("swarmlens-select-{}-{nanos}", std::process::id()));
        crate::io::create_dir(&dir)?;
        Ok(Scratch(dir))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `summary[section][key].mean` of an evaluation summary (NaN where it is not a number).
fn mean(summary: &serde_json::Value, section: &str, key: &str) -> f64 {
    summary[section][key]["mean"].as_f64().unwrap_or(f64::NAN)
}

/// A figure of a summary as a cell (`Null` where it is not a number).
fn number(v: &serde_json::Value) -> Cell {
    v.as_f64().map(Cell::Float).unwrap_or(Cell::Null)
}

/// The evaluation summary of `model` in `world` on the validation seeds.
fn evaluate(
    o: &SelectOptions,
    model: &Path,
    world: &str,
    steps: Option<u64>,
    without: Option<&str>,
) -> Result<serde_json::Value> {
    let e = EvalOptions {
        model: Some(model.to_path_buf()),
        set: o.set.clone(),
        episodes: o.episodes,
        seed: o.seed,
        steps,
        without_team: without.map(str::to_string),
        ..EvalOptions::new(o.world(world))
    };
    Ok(summary(&e, &run_episodes(&e)?))
}

/// The targets met, the tie-break and the figures of one candidate.
fn score(o: &SelectOptions, model: &Path, scratch: &Path) -> Result<(i64, f64, Row)> {
    let met = |ok: bool| ok as i64;
    let scene = |world: &str| Scene {
        set: o.set.clone(),
        ..Scene::new(o.world(world), model)
    };
    match o.target {
        Target::Assembly => {
            let (mut row, mut targets, mut tie) = (Row::new(), 0, 0.0);
            for w in ["star_assembly", "letter_b_assembly"] {
                let s = evaluate(o, model, w, Some(300), None)?;
                let cov = mean(&s, "final", "coverage");
                let col = mean(&s, "derived", "reward_collisions_per_robot_step");
                row.push((format!("{w}_coverage"), Cell::Float(cov)));
                row.push((format!("{w}_reward_collisions"), Cell::Float(col)));
                targets += met(cov >= 0.8) + met(col < 0.05);
                tie += cov;
            }
            // the critic's targets on the star: in-shape mean above out-shape at every step, and the
            // top-10% cells' distance from the outline falling (first step against last)
            let c = critic::figure(
                &CriticOptions {
                    scene: scene("star_assembly"),
                    seed: o.seed,
                    seeds: o.episodes.min(10),
                    steps: 250,
                    map_steps: vec![10, 60, 150],
                    grid: 200,
                    state: o.probe_state,
                },
                scratch,
            )?;
            let above = c["in_shape_mean_above_out_shape_at_every_step"] == true;
            let first = number(&c["top10_cells_boundary_distance_first_m"]);
            let last = number(&c["top10_cells_boundary_distance_last_m"]);
            targets += met(above) + met(last.number() < first.number());
            row.push((
                "critic_in_above_out".into(),
                Cell::Float(if above { 1.0 } else { 0.0 }),
            ));
            row.push(("critic_top10_distance_first".into(), first));
            row.push(("critic_top10_distance_last".into(), last));
            Ok((targets, tie, row))
        }
        Target::PursuitOpen | Target::PursuitOpenBody => {
            let w = o.target.name();
            let full = evaluate(o, model, w, None, None)?;
            let alone = evaluate(o, model, w, None, Some("predator"))?;
            let pol = mean(&full, "final", "polarisation");
            let nnd = mean(&full, "derived", "nearest_prey_distance_final_over_start");
            let alone_pol = mean(&alone, "final", "polarisation");
            let alone_nnd = mean(&alone, "derived", "nearest_prey_distance_final_over_step50");
            let targets = met(pol >= 0.7)
                + met(nnd <= 0.75)
                + met(alone_pol >= 0.7)
                + met((alone_nnd - 1.0).abs() <= 0.1);
            let row = vec![
                ("polarisation".into(), Cell::Float(pol)),
                ("nnd_final_over_start".into(), Cell::Float(nnd)),
                ("no_predators_polarisation".into(), Cell::Float(alone_pol)),
                (
                    "no_predators_nnd_final_over_step50".into(),
                    Cell::Float(alone_nnd),
                ),
            ];
            Ok((targets, pol + alone_pol, row))
        }
        Target::PursuitWalled => {
            let w = o.target.name();
            let full = evaluate(o, model, w, None, None)?;
            let alone = evaluate(o, model, w, None, Some("predator"))?;
            let milling = mean(&full, "mean_over_steps", "milling");
            let walls = mean(&full, "derived", "wall_contacts_per_prey_step");
            let alone_milling = mean(&alone, "mean_over_steps", "milling");
            let alone_walls = mean(&alone, "derived", "wall_contacts_per_prey_step");
            let mut fractions = Vec::new();
            for seed in o.seed..o.seed + o.episodes {
                let c = confined::figure(
                    &ConfinedOptions {
                        scene: scene(w),
                        seed,
                        steps: 250,
                        map_step: 80,
                        grid: 200,
                        state: o.probe_state,
                    },
                    scratch,
                )?;
                fractions.push(
                    c["fraction_critic_above_wall_value"]
                        .as_f64()
                        .unwrap_or(f64::NAN),
                );
            }
            let confined = fractions.iter().sum::<f64>() / fractions.len() as f64;
            let targets = met(milling >= 0.4)
                + met(walls < 0.01)
                + met(alone_milling >= 0.4)
                + met(alone_walls < 0.01)
                + met(confined >= 0.9);
            let row = vec![
                ("milling".into(), Cell::Float(milling)),
                ("wall_contacts_per_prey_step".into(), Cell::Float(walls)),
                ("no_predators_milling".into(), Cell::Float(alone_milling)),
                (
                    "no_predators_wall_contacts_per_prey_step".into(),
                    Cell::Float(alone_walls),
                ),
                ("confined_critic_above_wall".into(), Cell::Float(confined)),
            ];
            Ok((targets, milling + alone_milling, row))
        }
    }
}

/// The rows of an earlier selection's `selection.csv` (every figure read as a number).
fn read_rows(path: &Path) -> Result<Vec<Row>> {
    let text = crate::io::read_text(path)?;
    let mut lines = text.lines().map(|l| l.trim_end_matches('\r'));
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate().filter(|(_, l)| !l.is_empty()) {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != header.len() {
            return Err(Error::parse_at(
                path,
                k + 2,
                "csv",
                "columns",
                format!("{} values, the header names {}", cells.len(), header.len()),
            ));
        }
        let mut row = Row::new();
        for (name, v) in header.iter().zip(cells) {
            let cell = if *name == "model" {
                Cell::Text(v.to_string())
            } else {
                Cell::Float(v.parse::<f64>().map_err(|_| {
                    Error::parse_at(path, k + 2, "csv", *name, format!("{v:?} is not a number"))
                })?)
            };
            row.push((name.to_string(), cell));
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(Error::input(path, "csv", "rows", "no rows"));
    }
    Ok(rows)
}

/// The index of the best row: the most targets met, then the larger tie-break, then the first.
fn best(rows: &[Row]) -> usize {
    let key = |r: &Row| {
        (
            table::get(r, "targets_met").map_or(f64::NAN, Cell::number),
            table::get(r, "tie_break").map_or(f64::NAN, Cell::number),
        )
    };
    let mut chosen = 0;
    for (i, r) in rows.iter().enumerate().skip(1) {
        let ((m, t), (bm, bt)) = (key(r), key(&rows[chosen]));
        if m > bm || (m == bm && t > bt) {
            chosen = i;
        }
    }
    chosen
}

/// Score every candidate of the run (or, with [`SelectOptions::reuse`], read their rows back), calling
/// `on_row` with each row as it is made, choose, and write `RUN/selection.csv` and `RUN/selection.json`.
pub fn select(o: &SelectOptions, mut on_row: impl FnMut(&Row)) -> Result<Selection> {
    if o.episodes == 0 {
        return Err(Error::Invalid(
            "a selection needs at least one validation episode".into(),
        ));
    }
    let candidates = candidates(&o.run)?;
    let rows = if o.reuse {
        read_rows(&o.run.join("selection.csv"))?
    } else {
        let scratch = Scratch::new()?;
        let mut rows = Vec::new();
        for c in candidates {
            let (met, tie, figures) = score(o, &o.run.join(&c), &scratch.0)?;
            let mut row: Row = vec![
                ("model".into(), Cell::Text(c)),
                ("targets_met".into(), Cell::Int(met)),
                ("tie_break".into(), Cell::Float(tie)),
            ];
            row.extend(figures);
            on_row(&row);
            rows.push(row);
        }
        rows
    };
    let s = Selection {
        chosen: best(&rows),
        rows,
    };
    crate::io::write_atomic(
        o.run.join("selection.csv"),
        table::csv(&s.rows, table::repr).as_bytes(),
    )?;
    crate::io::write_atomic(
        o.run.join("selection.json"),
        choice_json(o, &s, true).as_bytes(),
    )?;
    Ok(s)
}

/// The choice as JSON: the chosen directory, the validation seeds (first and last), the episodes, the
/// overrides and the chosen row's figures; indented (`selection.json`) or on one line.
pub fn choice_json(o: &SelectOptions, s: &Selection, indented: bool) -> String {
    let seeds = [o.seed.to_string(), (o.seed + o.episodes - 1).to_string()];
    let set: Vec<String> = o.set.iter().map(|x| table::json_string(x)).collect();
    let row = &s.rows[s.chosen];
    let items = [
        ("chosen", table::json_string(&s.model())),
        (
            "validation_seeds",
            if indented {
                table::json_list_pretty(&seeds, 1)
            } else {
                table::json_list(&seeds)
            },
        ),
        ("episodes", o.episodes.to_string()),
        (
            "set",
            if indented {
                table::json_list_pretty(&set, 1)
            } else {
                table::json_list(&set)
            },
        ),
        (
            "figures",
            if indented {
                table::json_row_pretty(row, 1)
            } else {
                table::json_row(row)
            },
        ),
    ];
    let fields: Vec<String> = items
        .iter()
        .map(|(k, v)| format!("{}: {v}", table::json_string(k)))
        .collect();
    if indented {
        format!("{{\n  {}\n}}", fields.join(",\n  "))
    } else {
        format!("{{{}}}", fields.join(", "))
    }
}

/// Copy the chosen candidate's files, `selection.csv` and `selection.json` over `REPO/models/NAME`
/// (keeping the files there that are not the model's own: `train.toml`, `README.md`, `eval/`); returns
/// the source and the destination.
pub fn install(o: &SelectOptions, s: &Selection) -> Result<(PathBuf, PathBuf)> {
    let src = o.run.join(s.model());
    let dst = o.repo.join("models").join(o.target.name());
    let copy = |from: PathBuf, to: PathBuf| -> Result<()> {
        std::fs::copy(&from, &to)
            .map(|_| ())
            .map_err(|e| Error::io(&to, e))
    };
    for e in std::fs::read_dir(&src).map_err(|e| Error::io(&src, e))? {
        let e = e.map_err(|e| Error::io(&src, e))?;
        if e.path().is_dir() {
            return Err(Error::io(e.path(), "a model directory holds files only"));
        }
        copy(e.path(), dst.join(e.file_name()))?;
    }
    for f in ["selection.csv", "selection.json"] {
        copy(o.run.join(f), dst.join(f))?;
    }
    Ok((src, dst))
}
