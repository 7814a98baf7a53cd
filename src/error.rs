//! One error type for the whole crate.
//!
//! Every error a user can cause names the file, the element (a link, a joint, a TOML table), the field and
//! the problem, so that the CLI can print it as one line and exit with code 2.

use std::path::Path;

/// The crate's error.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input in a file the user supplied (URDF, world TOML, shape, model, config).
    #[error("{file}: {context}: {field}: {message}")]
    Input {
        /// The file (path as given).
        file: String,
        /// Where in the file: a link or joint name, a TOML table, a line.
        context: String,
        /// The field or attribute.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The path involved.
        path: String,
        /// What failed.
        message: String,
    },
    /// A request that is inconsistent with the world or model it addresses (e.g. wrong action count).
    #[error("{0}")]
    Invalid(String),
}

impl Error {
    /// Bad input in `file`, at `context`, in `field`.
    pub fn input(
        file: impl AsRef<Path>,
        context: impl Into<String>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Error::Input {
            file: file.as_ref().display().to_string(),
            context: context.into(),
            field: field.into(),
            message: message.into(),
        }
    }

    /// An I/O failure on `path`.
    pub fn io(path: impl AsRef<Path>, err: impl std::fmt::Display) -> Self {
        Error::Io {
            path: path.as_ref().display().to_string(),
            message: err.to_string(),
        }
    }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Return early with an [`Error::Invalid`] built from a format string.
#[macro_export]
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::error::Error::Invalid(format!($($arg)*)))
    };
}
