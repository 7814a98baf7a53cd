//! The source bookkeeping of a robot's values: each value with the place it came from (the world file,
//! the URDF's swarmlens extension, a rule of standard URDF, or nowhere).

use serde::Serialize;

/// A value with the place it came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sourced<T> {
    /// The value, `None` when nothing gives it.
    pub value: Option<T>,
    /// Where it came from: `"world"`, `"extension"`, `"urdf:<rule>"` or `"missing"`.
    pub source: String,
}

impl<T> Sourced<T> {
    /// A value nobody gives.
    pub fn missing() -> Self {
        Sourced {
            value: None,
            source: "missing".into(),
        }
    }
    /// A value from `source`.
    pub fn from(value: T, source: impl Into<String>) -> Self {
        Sourced {
            value: Some(value),
            source: source.into(),
        }
    }
    /// Replace by `value` (with `source`) where it is `Some`.
    pub fn overridden(self, value: Option<T>, source: &str) -> Self {
        match value {
            Some(v) => Sourced::from(v, source),
            None => self,
        }
    }
}
