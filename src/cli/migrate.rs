//! `swarmlens migrate FILE...`: rewrite files of an older spelling into the current one, in place and
//! atomically, keeping their comments and layout.
//!
//! A file is recognised by its top-level keys: a training config has `episodes` and a `[learn]` table (an
//! ablation study's config may set `episodes` too, but has no `[learn]`); a world file has `[arena]`; a
//! controller config has one of the baselines' tables. A file of no known kind is refused (exit code 2)
//! before any file is written.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Arguments of `swarmlens migrate`.
#[derive(Debug, clap::Args)]
pub struct MigrateArgs {
    /// The files to rewrite (training configs, world files, controller configs).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
}

/// The kinds of file `migrate` knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FileKind {
    /// A training config (`models/NAME/train.toml`): its `[[learn.extension]]` entries.
    TrainConfig,
    /// A world file: its `[[task.reward]]`, `[[dynamics.filter]]` and `observe_extra` entries.
    World,
    /// A `--controller-config` file: its `[[meanshift.term]]` entries.
    ControllerConfig,
}

/// What `text` (read from `path`) is, from its top-level keys.
fn kind_of(path: &Path, text: &str) -> Result<FileKind> {
    let table: toml::Table =
        toml::from_str(text).map_err(|e| crate::io::toml_error(path, text, &e))?;
    if table.contains_key("episodes") && table.contains_key("learn") {
        return Ok(FileKind::TrainConfig);
    }
    if table.contains_key("arena") {
        return Ok(FileKind::World);
    }
    if ["meanshift", "capt", "vicsek", "reynolds", "couzin"]
        .iter()
        .any(|k| table.contains_key(*k))
    {
        return Ok(FileKind::ControllerConfig);
    }
    Err(Error::input(
        path,
        "file",
        "kind",
        "not a file `swarmlens migrate` knows (a training config has a top-level `episodes` key and \
         a `[learn]` table, a world file an `[arena]`, a controller config a baseline's table)",
    ))
}

/// The current form of `text`, or `None` when it is current already.
fn migrate(path: &Path, text: &str) -> Result<Option<String>> {
    match kind_of(path, text)? {
        FileKind::TrainConfig => crate::train::migrate_train_config(path, text),
        FileKind::World => crate::task::migrate::migrate_world(text, path),
        FileKind::ControllerConfig => crate::task::migrate::migrate_controller_config(text, path),
    }
}

/// Run `swarmlens migrate`: every file is read and rewritten in memory first, so that a file it refuses
/// leaves every file as it was; then the changed files are written, one line per file on stdout
/// (`FILE: migrated` or `FILE: already current`).
pub fn run(a: &MigrateArgs) -> Result<()> {
    let mut done = Vec::new();
    for f in &a.files {
        let text = crate::io::read_text(f)?;
        done.push((f, migrate(f, &text)?));
    }
    for (f, new) in done {
        match new {
            Some(text) => {
                crate::io::write_atomic(f, text.as_bytes())?;
                println!("{}: migrated", f.display());
            }
            None => println!("{}: already current", f.display()),
        }
    }
    Ok(())
}
