//! `swarmlens migrate FILE...`: rewrite files written before the task modifiers became lists.
//!
//! Each file is recognised by its top-level keys (a world file has `arena`; a controller config has one of
//! the baselines' tables), rewritten in place atomically when it uses an old key, and reported on one line.
//! A file of no known kind is an error (exit 2); the files before it stay migrated.

use crate::error::{Error, Result};
use crate::io::{read_text, write_atomic};
use std::path::{Path, PathBuf};

/// The kinds of file `migrate` knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    World,
    ControllerConfig,
}

/// What kind of file `text` (of `path`) is.
fn kind(path: &Path, text: &str) -> Result<Kind> {
    let doc: toml::Table = toml::from_str(text).map_err(|e| crate::io::toml_error(path, text, &e))?;
    if doc.contains_key("arena") {
        return Ok(Kind::World);
    }
    if ["meanshift", "capt", "vicsek", "reynolds", "couzin"]
        .iter()
        .any(|k| doc.contains_key(*k))
    {
        return Ok(Kind::ControllerConfig);
    }
    Err(Error::input(
        path,
        "toml",
        "toml",
        "not a file `migrate` knows: a world file has [arena], a controller config a baseline's table",
    ))
}

/// Migrate every file of `files`, printing one line each.
pub fn run(files: &[PathBuf]) -> Result<()> {
    for f in files {
        let text = read_text(f)?;
        let new = match kind(f, &text)? {
            Kind::World => crate::task::migrate::migrate_world(&text, f)?,
            Kind::ControllerConfig => crate::task::migrate::migrate_controller_config(&text, f)?,
        };
        match new {
            Some(t) => {
                write_atomic(f, t.as_bytes())?;
                println!("{}: migrated", f.display());
            }
            None => println!("{}: already current", f.display()),
        }
    }
    Ok(())
}
