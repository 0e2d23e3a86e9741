//! [`SdfError`]: every way building, baking or loading a field can fail, each naming what to fix.

use std::path::PathBuf;

/// Errors of this crate. Each message names the file, shape or parameter at fault and how to fix
/// it.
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
    /// A baked field file (or byte buffer) failed validation.
    #[error("field {source_name} is invalid: {reason}")]
    InvalidField {
        /// The file, or `<bytes>` for an in-memory buffer.
        source_name: String,
        /// What is wrong.
        reason: String,
    },
    /// Grid parameters describe no usable grid.
    #[error("invalid field parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// The parameter (`cell_size`, `band`, …).
        name: &'static str,
        /// Its value as given.
        value: String,
        /// What is expected.
        reason: String,
    },
    /// The field would need more memory than allowed.
    #[error(
        "the field would need {needed_bytes} bytes ({needed_mib:.1} MiB: {detail}), over the          limit of {limit_bytes} bytes; use a larger cell size or a narrower band, or raise          the memory limit",
        needed_mib = *needed_bytes as f64 / (1024.0 * 1024.0)
    )]
    TooLarge {
        /// Bytes the grid would take.
        needed_bytes: u64,
        /// The limit in force.
        limit_bytes: u64,
        /// Which part is too large.
        detail: String,
    },
    /// A mesh file could not be parsed as Wavefront OBJ.
    #[error("{path}: not a readable Wavefront OBJ file ({reason})")]
    NotObj {
        /// The mesh file.
        path: String,
        /// The parser's complaint.
        reason: String,
    },
    /// A mesh has no faces.
    #[error(
        "{path}: the mesh has no triangles (an OBJ needs `f` lines); was it exported as a point cloud?"
    )]
    NoTriangles {
        /// The mesh file (or procedural mesh name).
        path: String,
    },
    /// A mesh vertex coordinate is NaN or infinite.
    #[error("{path}: vertex {index} is not finite: {value:?}; fix or remove it in the mesh")]
    NonFiniteVertex {
        /// The mesh file.
        path: String,
        /// 0-based vertex index (the OBJ's `v` line number among `v` lines, minus one).
        index: usize,
        /// The coordinates read.
        value: [f64; 3],
    },
    /// A face refers to a vertex that does not exist.
    #[error(
        "{path}: triangle {triangle} refers to vertex {vertex}, but there are only {vertex_count}"
    )]
    IndexOutOfRange {
        /// The mesh file.
        path: String,
        /// 0-based triangle index.
        triangle: usize,
        /// The vertex index used.
        vertex: u32,
        /// Vertices in the mesh.
        vertex_count: usize,
    },
    /// Every face of a mesh has (numerically) zero area.
    #[error(
        "{path}: all {count} triangles are degenerate (zero area); the mesh describes no surface"
    )]
    DegenerateMesh {
        /// The mesh file.
        path: String,
        /// Triangles read.
        count: usize,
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

impl SdfError {
    /// Replaces the placeholder source name of an [`SdfError::InvalidField`] with `path`.
    #[must_use]
    pub(crate) fn with_source_name(self, path: &std::path::Path) -> Self {
        match self {
            SdfError::InvalidField { reason, .. } => SdfError::InvalidField {
                source_name: path.display().to_string(),
                reason,
            },
            other => other,
        }
    }
}
