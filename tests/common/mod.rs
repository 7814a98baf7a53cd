//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use swarmlens::world::World;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A world from TOML text whose relative robot paths resolve from the repository's `tests/` folder
/// (so `../robots/prey.urdf` is a shipped robot).
pub fn world(text: &str) -> World {
    World::from_str(text, &root().join("tests").join("inline.toml")).expect("test world must load")
}

/// A shipped world file.
pub fn shipped(name: &str) -> World {
    World::load(root().join("worlds").join(name)).expect("shipped world must load")
}

/// A fresh temporary directory.
pub fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("tempdir")
}

/// Path helper.
pub fn p(s: &str) -> &Path {
    Path::new(s)
}
