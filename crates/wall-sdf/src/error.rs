//! [`SdfError`]: every way building, baking or loading a field can fail, each naming what to fix.

use std::path::PathBuf;

/// Errors of this crate. Each message names the file, shape or parameter at fault and how to fix it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SdfError {
    /// An analytic shape was given parameters that describe no shape.
    #[error("invalid {shape}: {reason}")]
    InvalidShape {
        /// Which shape (`"sphere"`, `"plane"`, …).
        shape: &'static str,
        /// What is wrong and what is expected.
        reason: String,
    },
    /// A combination (union / intersection) was given no parts.
    #[error("a {combination} needs at least one part; got none")]
    EmptyCombination {
        /// `"union"` or `"intersection"`.
        combination: &'static str,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
}
