//! One error type for the whole crate (after `candle-core/src/error.rs`: `#[from]` variants for foreign
//! errors, a context trait, a `bail!` macro).
//!
//! Every error a user can cause names where it comes from: the file, the line where known, the element (a
//! link, a joint, a TOML table) and the key, or the command-line flag. Each prints as one line, which the
//! CLI writes to stderr before exiting with code 2.

use std::path::Path;

/// The crate's error.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The path involved.
        path: String,
        /// What failed (the operating system's message).
        message: String,
    },
    /// Bad input in a file the user supplied (URDF, world TOML, shape, training config, controller config,
    /// log).
    #[error("{file}{}: {context}: {key}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Parse {
        /// The file (path as given).
        file: String,
        /// The line, where known.
        line: Option<usize>,
        /// Where in the file: a link or joint name, a TOML table.
        context: String,
        /// The key, field or attribute.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A model directory whose card or networks do not fit together.
    #[error("{file}: {tensor}: {message}")]
    Model {
        /// The file (a `model.json` or a safetensors file).
        file: String,
        /// The tensor or card entry.
        tensor: String,
        /// What is wrong (shapes expected and found).
        message: String,
    },
    /// An error of the tensor library.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
    /// A bad command-line flag or flag value.
    #[error("{flag}: {message}")]
    Flag {
        /// The flag, with its dashes (`--out`).
        flag: String,
        /// What is wrong.
        message: String,
    },
    /// A request that is inconsistent with the world or model it addresses (e.g. a wrong action count): a
    /// caller's mistake rather than a file's.
    #[error("{0}")]
    Invalid(String),
}

impl Error {
    /// Bad input in `file`, at `context`, in `key` (no line known).
    pub fn input(
        file: impl AsRef<Path>,
        context: impl Into<String>,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self::parse(
            file.as_ref(),
            None,
            context.into(),
            key.into(),
            message.into(),
        )
    }

    /// Bad input in `file` at `line` (1-based), at `context`, in `key`.
    pub fn parse_at(
        file: impl AsRef<Path>,
        line: usize,
        context: impl Into<String>,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self::parse(
            file.as_ref(),
            Some(line),
            context.into(),
            key.into(),
            message.into(),
        )
    }

    fn parse(
        file: &Path,
        line: Option<usize>,
        context: String,
        key: String,
        message: String,
    ) -> Self {
        Error::Parse {
            file: file.display().to_string(),
            line,
            context,
            key,
            message,
        }
    }

    /// A model file whose `tensor` (or card entry) is wrong.
    pub fn model(
        file: impl AsRef<Path>,
        tensor: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Error::Model {
            file: file.as_ref().display().to_string(),
            tensor: tensor.into(),
            message: message.into(),
        }
    }

    /// A bad value of the command-line flag `flag` (written with its dashes).
    pub fn flag(flag: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Flag {
            flag: flag.into(),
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

    /// The error as one line (a foreign error's message may hold several).
    pub fn one_line(&self) -> String {
        let s = self.to_string();
        s.split('\n')
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .collect::<Vec<_>>()
            .join("; ")
    }
}

/// Errors of the standard library given the path they concern: `std::fs::read(p).at(p)?`.
pub trait Context<T> {
    /// Turn the error into [`Error::Io`] naming `path`.
    fn at(self, path: impl AsRef<Path>) -> Result<T>;
}

impl<T> Context<T> for std::result::Result<T, std::io::Error> {
    fn at(self, path: impl AsRef<Path>) -> Result<T> {
        self.map_err(|e| Error::io(path, e))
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
