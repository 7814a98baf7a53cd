//! Grid search of the mean-shift assembly rule's gains ([`crate::baseline::meanshift`], `--controller
//! meanshift`), scored on validation seeds (`swarmlens study tune-meanshift`).
//!
//! Every setting of the grid is evaluated ([`crate::eval`]) on each world (by default the star and the
//! letter B, never the left-out hexagon) over `episodes` episodes from `seed` (default 2000: the
//! validation seeds; the test seeds start at 1000), [`STEPS`] steps, with the world overrides. One row per
//! setting: the gains, then per world the final coverage, its 95% lower bound, the close pairs (reward
//! collisions) per robot-step and the area coverage. The rows are sorted by the summed coverage (or area
//! coverage, [`Score::AreaCoverage`]) of the settings whose close pairs stay below `max_pairs` on every
//! world, then of the others; the first is the best ([`config_text`] writes it as a
//! `--controller-config` file).

use super::table::{self, Cell, Row};
use crate::baseline::BaselineConfig;
use crate::error::{Error, Result};
use crate::eval::{run_episodes, summary::summary, EvalOptions};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// The rule's gains searched, in the order of a row and of the grid (the first outermost).
pub const KEYS: [&str; 8] = [
    "enter",
    "explore",
    "avoid",
    "spacing",
    "speed",
    "lloyd",
    "site",
    "site_spacing",
];

/// Steps of every episode.
pub const STEPS: u64 = 300;

/// The values searched per gain, in [`KEYS`] order.
#[derive(Debug, Clone, PartialEq)]
pub struct MeanShiftGrid(pub [Vec<f64>; 8]);

impl Default for MeanShiftGrid {
    /// enter 1, 2, 4; explore 1, 2, 4, 8; avoid 0, 2, 4; spacing 1; speed 0.5, 0.75, 1; lloyd 0 and site
    /// 0 (both off); site spacing 1.02 r_avoid.
    fn default() -> Self {
        MeanShiftGrid([
            vec![1.0, 2.0, 4.0],
            vec![1.0, 2.0, 4.0, 8.0],
            vec![0.0, 2.0, 4.0],
            vec![1.0],
            vec![0.5, 0.75, 1.0],
            vec![0.0],
            vec![0.0],
            vec![1.02],
        ])
    }
}

impl MeanShiftGrid {
    /// Every setting, the first gain outermost.
    pub fn settings(&self) -> Vec<[f64; 8]> {
        let mut out = vec![[0.0; 8]];
        for (k, values) in self.0.iter().enumerate() {
            out = out
                .iter()
                .flat_map(|s| {
                    values.iter().map(move |&v| {
                        let mut s = *s;
                        s[k] = v;
                        s
                    })
                })
                .collect();
        }
        out
    }
}

/// What ranks the settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Score {
    /// The summed coverage (the fraction of the shape's cells occupied).
    Coverage,
    /// The summed area coverage (the covered area, which does not depend on where the robots sit on the
    /// cell grid).
    AreaCoverage,
}

impl Score {
    /// `coverage` or `area_coverage`.
    pub fn name(self) -> &'static str {
        match self {
            Score::Coverage => "coverage",
            Score::AreaCoverage => "area_coverage",
        }
    }
}

/// A grid search.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneMeanShift {
    /// The assembly worlds, as given (their names in the rows: the file names without extension).
    pub worlds: Vec<PathBuf>,
    /// Episodes per setting and world (> 0).
    pub episodes: u64,
    /// The first validation seed.
    pub seed: u64,
    /// World overrides `KEY=VALUE` (e.g. `dynamics.filter.shield.range=1.01`).
    pub set: Vec<String>,
    /// Close pairs per robot-step a setting must stay below on every world to rank first.
    pub max_pairs: f64,
    /// What ranks the settings.
    pub score: Score,
    /// The gains searched.
    pub grid: MeanShiftGrid,
}

impl Default for TuneMeanShift {
    /// The star and the letter B, 20 episodes from seed 2000, close pairs below 0.05, ranked by coverage.
    fn default() -> Self {
        TuneMeanShift {
            worlds: vec![
                "worlds/star_assembly.toml".into(),
                "worlds/letter_b_assembly.toml".into(),
            ],
            episodes: 20,
            seed: 2000,
            set: Vec::new(),
            max_pairs: 0.05,
            score: Score::Coverage,
            grid: MeanShiftGrid::default(),
        }
    }
}

/// The name of world `w` in a row's columns: its file name without the extension.
fn world_name(w: &Path) -> String {
    w.file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default()
}

/// A setting (in [`KEYS`] order) as a `[meanshift]` table: the five gains of the rule, then a
/// `[[meanshift.term]]` entry for the Lloyd and the site term where their gain is above 0.
fn meanshift_toml(setting: &[f64; 8]) -> String {
    let mut text = String::from("[meanshift]\n");
    for (k, v) in KEYS[..5].iter().zip(setting) {
        text.push_str(&format!("{k} = {}\n", table::repr(*v)));
    }
    if setting[5] > 0.0 {
        text.push_str(&format!(
            "\n[[meanshift.term]]\nkind = \"lloyd\"\ngain = {}\n",
            table::repr(setting[5])
        ));
    }
    if setting[6] > 0.0 {
        text.push_str(&format!(
            "\n[[meanshift.term]]\nkind = \"site\"\ngain = {}\nspacing = {}\n",
            table::repr(setting[6]),
            table::repr(setting[7])
        ));
    }
    text
}

/// A setting as the rule's parameters.
fn config(setting: &[f64; 8]) -> Result<BaselineConfig> {
    BaselineConfig::from_toml(
        &meanshift_toml(setting),
        Path::new("the mean-shift grid's setting"),
    )
}

/// One world's figures of a setting: coverage, its lower bound, close pairs per robot-step, area coverage.
fn evaluate(t: &TuneMeanShift, world: &Path, baselines: &BaselineConfig) -> Result<[Cell; 4]> {
    let o = EvalOptions {
        set: t.set.clone(),
        episodes: t.episodes,
        seed: t.seed,
        steps: Some(STEPS),
        controller: "meanshift".into(),
        baselines: Some(baselines.clone()),
        ..EvalOptions::new(world)
    };
    let s = summary(&o, &run_episodes(&o)?);
    let cell = |v: &serde_json::Value| v.as_f64().map(Cell::Float).unwrap_or(Cell::Null);
    let Some(pairs) = s["derived"].get("reward_collisions_per_robot_step") else {
        return Err(Error::input(
            world,
            "task",
            "kind",
            "the mean-shift grid search needs an assembly world",
        ));
    };
    let area = s["final"]
        .get("area_coverage")
        .map(|a| cell(&a["mean"]))
        .unwrap_or(Cell::Float(f64::NAN));
    Ok([
        cell(&s["final"]["coverage"]["mean"]),
        cell(&s["final"]["coverage"]["lo"]),
        cell(&pairs["mean"]),
        area,
    ])
}

/// Evaluate every setting of the grid (in parallel, on the current rayon pool) and rank them: the rows,
/// the best first.
pub fn tune(t: &TuneMeanShift) -> Result<Vec<Row>> {
    if t.episodes == 0 {
        return Err(Error::Invalid(
            "the grid search needs at least one episode".into(),
        ));
    }
    let settings = t.grid.settings();
    let results: Vec<Result<Vec<[Cell; 4]>>> = settings
        .par_iter()
        .map(|s| {
            let cfg = config(s)?;
            t.worlds.iter().map(|w| evaluate(t, w, &cfg)).collect()
        })
        .collect();
    let summed = format!("summed_{}", t.score.name());
    let mut rows = Vec::new();
    for (setting, res) in settings.iter().zip(results) {
        let res = res?;
        let mut row: Row = KEYS
            .iter()
            .zip(setting)
            .map(|(k, v)| (k.to_string(), Cell::Float(*v)))
            .collect();
        for (w, figures) in t.worlds.iter().zip(&res) {
            let name = world_name(w);
            for (suffix, c) in ["coverage", "coverage_lo", "pairs", "area_coverage"]
                .iter()
                .zip(figures)
            {
                row.push((format!("{name}_{suffix}"), c.clone()));
            }
        }
        let spaced = res.iter().all(|f| f[2].number() < t.max_pairs);
        row.push(("spaced".into(), Cell::Int(spaced as i64)));
        let column = if t.score == Score::AreaCoverage { 3 } else { 0 };
        let total = res.iter().fold(0.0, |s, f| s + f[column].number());
        row.push((summed.clone(), Cell::Float(total)));
        rows.push(row);
    }
    let key = |r: &Row| {
        (
            table::get(r, "spaced").map_or(0.0, Cell::number),
            table::get(r, &summed).map_or(f64::NAN, Cell::number),
        )
    };
    rows.sort_by(|a, b| {
        let ((sa, va), (sb, vb)) = (key(a), key(b));
        sb.total_cmp(&sa)
            .then(vb.partial_cmp(&va).unwrap_or(std::cmp::Ordering::Equal))
    });
    Ok(rows)
}

/// The rows as CSV, numbers with 4 decimals.
pub fn grid_csv(rows: &[Row]) -> String {
    table::csv(rows, |x| {
        if x.is_nan() {
            "nan".into()
        } else {
            format!("{x:.4}")
        }
    })
}

/// The best row (the first) as a `--controller-config` file, with a header naming the search; `grid`: the
/// file name of the rows' CSV.
pub fn config_text(t: &TuneMeanShift, best: &Row, grid: &str) -> String {
    let worlds: Vec<String> = t.worlds.iter().map(|w| w.display().to_string()).collect();
    let set: Vec<String> = t.set.iter().map(|s| format!("'{s}'")).collect();
    let mut text = format!(
        "# Mean-shift gains chosen by `swarmlens study tune-meanshift`: the most summed {} on {}\n\
         # (seeds {}-{}, {STEPS} steps, set [{}]) with close pairs < {} per robot-step on each; grid in {grid}.\n",
        t.score.name(),
        worlds.join(", "),
        t.seed,
        t.seed + t.episodes - 1,
        set.join(", "),
        table::repr(t.max_pairs),
    );
    let mut setting = [f64::NAN; 8];
    for (v, k) in setting.iter_mut().zip(KEYS) {
        *v = table::get(best, k).map_or(f64::NAN, Cell::number);
    }
    text.push_str(&meanshift_toml(&setting));
    text
}
