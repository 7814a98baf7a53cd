//! A stored high-precision reference: background rows, explained rows and their Shapley values from many
//! antithetic permutations, tied to the model file it was computed for by the file's SHA-256.
//!
//! A reference directory holds
//!
//! - `background.csv`, `rows.csv`: the background and the explained rows, one row per line, no header (the
//!   format of `swarmlens explain shap --background B.csv --rows X.csv`);
//! - `reference.json`: `reference`, a [`ReferenceMeta`] (where the rows came from, the model file and its SHA-256, the
//!   sampling settings, the command that made it), and `attribution`, the [`Attribution`] with its
//!   standard errors.
//!
//! `swarmlens bench --what shap --write-reference DIR` makes one for the shipped pursuit prey actor;
//! `swarmlens bench --what shap` measures every explainer against it after checking
//! ([`StoredReference::check_model`]) that the model file is still the one it was made for.

use super::{Attribution, Background};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::Path;

/// The `format` of a `reference.json`.
pub const REFERENCE_FORMAT: &str = "swarmlens-shap-reference-1";

/// Where a stored reference came from and how it was computed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceMeta {
    /// [`REFERENCE_FORMAT`].
    pub format: String,
    /// The model directory, relative to the project root (e.g. `models/pursuit_open`).
    pub model: String,
    /// The explained network's file inside the model directory (e.g. `actor_prey.safetensors`).
    pub actor: String,
    /// SHA-256 of that file when the reference was made.
    pub actor_sha256: String,
    /// The world the observations were recorded in, relative to the project root.
    pub world: String,
    /// SHA-256 of the world file's text (as in every `bench` line).
    pub world_sha256: String,
    /// The team whose observations were recorded.
    pub team: String,
    /// Steps recorded (every member of the team observed at every step).
    pub record_steps: u64,
    /// Seed of the recorded episode.
    pub record_seed: u64,
    /// Seed of the draw of background and explained rows from the recording.
    pub pick_seed: u64,
    /// Antithetic permutation pairs per background row and explained row.
    pub pairs_per_background_row: usize,
    /// Seed of the permutations ([`crate::bench::shap::REFERENCE_SEED`]).
    pub seed: u64,
    /// Wall-clock seconds the reference took.
    pub seconds: f64,
    /// The command that made it, from the project root.
    pub command: String,
    /// The git commit of the code that made it.
    pub code_commit: String,
}

/// A reference loaded from (or to be written to) a directory.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredReference {
    /// Provenance and settings.
    pub meta: ReferenceMeta,
    /// The background rows.
    pub background: Background,
    /// The explained rows, `rows * inputs` values.
    pub rows: Vec<f32>,
    /// The reference values and their standard errors.
    pub attribution: Attribution,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ReferenceFile {
    reference: ReferenceMeta,
    attribution: Attribution,
}

/// SHA-256 of a file's bytes, as lowercase hex.
pub fn sha256_file(path: impl AsRef<Path>) -> Result<String> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    Ok(Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// Rows of floats from a CSV file without header (one row per line, blank lines skipped): the values and
/// the row width. Errors name the file and the line.
pub fn read_csv_rows(path: impl AsRef<Path>) -> Result<(Vec<f32>, usize)> {
    let path = path.as_ref();
    let text = crate::io::read_text(path)?;
    let (mut data, mut width) = (Vec::new(), None);
    for (ln, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let row: Vec<f32> = line
            .split(',')
            .map(|v| v.trim().parse::<f32>().ok().filter(|x| x.is_finite()))
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| {
                Error::input(
                    path,
                    format!("line {}", ln + 1),
                    "value",
                    "not a finite number",
                )
            })?;
        let w = *width.get_or_insert(row.len());
        if w != row.len() {
            return Err(Error::input(
                path,
                format!("line {}", ln + 1),
                "columns",
                format!("{} values, earlier rows have {w}", row.len()),
            ));
        }
        data.extend(row);
    }
    let w = width.ok_or_else(|| Error::input(path, "csv", "rows", "no rows"))?;
    Ok((data, w))
}

/// Write rows of `width` floats as CSV without header (shortest round-trip decimal for every value).
pub fn write_csv_rows(path: impl AsRef<Path>, data: &[f32], width: usize) -> Result<()> {
    let mut s = String::with_capacity(data.len() * 12);
    for row in data.chunks(width.max(1)) {
        let line: Vec<String> = row.iter().map(|v| v.to_string()).collect();
        s.push_str(&line.join(","));
        s.push('\n');
    }
    crate::io::write_atomic(path, s.as_bytes())
}

/// `v` rounded to `digits` significant decimal digits.
fn round_sig(v: f64, digits: usize) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    format!("{v:.*e}", digits.saturating_sub(1))
        .parse()
        .unwrap_or(v)
}

impl StoredReference {
    /// Load `dir/reference.json`, `dir/background.csv` and `dir/rows.csv`, checking that they agree with
    /// each other (row counts, widths, format).
    pub fn load(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref();
        let json = dir.join("reference.json");
        let text = crate::io::read_text(&json)?;
        let file: ReferenceFile = serde_json::from_str(&text)
            .map_err(|e| Error::input(&json, "json", "reference", e.to_string()))?;
        if file.reference.format != REFERENCE_FORMAT {
            return Err(Error::input(
                &json,
                "reference",
                "format",
                format!(
                    "{:?} (this version reads {REFERENCE_FORMAT:?})",
                    file.reference.format
                ),
            ));
        }
        let (b, bw) = read_csv_rows(dir.join("background.csv"))?;
        let (x, xw) = read_csv_rows(dir.join("rows.csv"))?;
        let a = &file.attribution;
        let bad = |field: &str, msg: String| Err(Error::input(&json, "attribution", field, msg));
        if bw != xw || bw != a.players {
            return bad(
                "players",
                format!(
                    "{} players, but background.csv has {bw} columns and rows.csv {xw}",
                    a.players
                ),
            );
        }
        if x.len() / xw != a.rows {
            return bad(
                "rows",
                format!("{} rows, but rows.csv has {}", a.rows, x.len() / xw),
            );
        }
        let n = a.rows * a.players * a.outputs;
        if a.values.len() != n || a.std_err.as_ref().is_some_and(|s| s.len() != n) {
            return bad(
                "values",
                format!("expected {n} values (rows x players x outputs)"),
            );
        }
        Ok(StoredReference {
            meta: file.reference,
            background: Background::new(b, bw)?,
            rows: x,
            attribution: file.attribution,
        })
    }

    /// Write the three files into `dir` (created if needed). Values are stored to 7 significant digits
    /// and standard errors to 3, far below the reference's own sampling error.
    pub fn save(&self, dir: impl AsRef<Path>) -> Result<()> {
        let dir = dir.as_ref();
        crate::io::create_dir(dir)?;
        let d = self.background.inputs();
        write_csv_rows(dir.join("background.csv"), self.background.data(), d)?;
        write_csv_rows(dir.join("rows.csv"), &self.rows, d)?;
        let mut a = self.attribution.clone();
        a.values.iter_mut().for_each(|v| *v = round_sig(*v, 7));
        if let Some(s) = a.std_err.as_mut() {
            s.iter_mut().for_each(|v| *v = round_sig(*v, 3));
        }
        let file = ReferenceFile {
            reference: self.meta.clone(),
            attribution: a,
        };
        let value = serde_json::to_value(&file).map_err(|e| Error::Invalid(e.to_string()))?;
        crate::io::write_json(dir.join("reference.json"), &value)
    }

    /// Check that `actor_file` (the file the reference names, resolved by the caller) still has the
    /// SHA-256 the reference was made for; otherwise an error saying that the reference is stale and how to
    /// remake it.
    pub fn check_model(&self, actor_file: impl AsRef<Path>, dir: impl AsRef<Path>) -> Result<()> {
        let actor_file = actor_file.as_ref();
        let now = sha256_file(actor_file)?;
        if now != self.meta.actor_sha256 {
            return Err(Error::input(
                dir.as_ref().join("reference.json"),
                "reference",
                "actor_sha256",
                format!(
                    "the reference was made for a model file with SHA-256 {}, but {} now has {now}: \
                     the model has changed and the reference no longer applies; remake it with `{}`",
                    self.meta.actor_sha256,
                    actor_file.display(),
                    self.meta.command
                ),
            ));
        }
        Ok(())
    }
}
