//! The one error type of `sph-solver`: bad scenes (named by key and value), failed walls, and a
//! simulation that stops because a value stopped being finite.

use std::path::PathBuf;

/// Everything that can go wrong while loading a scene or stepping a simulation.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SolverError {
    /// A scene file could not be read from disk.
    #[error("cannot read scene file {path}: {source}")]
    ReadScene {
        /// The file that was asked for.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// The scene text is not valid TOML for a scene: a syntax error, a value of the wrong type or
    /// an unknown key (the message names the key and lists the accepted ones).
    #[error("scene {origin}: {message}")]
    ParseScene {
        /// Where the text came from (a path, or `<string>`).
        origin: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A scene value is out of range or inconsistent with another.
    #[error("scene key `{key}` = {value}: {reason}")]
    InvalidScene {
        /// The dotted key, e.g. `fluid.spacing` or `wall[2].box.max`.
        key: String,
        /// The value as written (or as it resolved).
        value: String,
        /// What is wrong and how to fix it.
        reason: String,
    },
    /// A wall could not be built (a mesh or baked field that cannot be used).
    #[error("wall {index} ({what}): {reason}")]
    Wall {
        /// Index of the `[[wall]]` entry, from 0.
        index: usize,
        /// The wall's description (e.g. its field path).
        what: String,
        /// What went wrong and how to fix it.
        reason: String,
    },
    /// The wall weight table could not be built for these fluid parameters.
    #[error("wall weight table: {0}")]
    WallWeights(String),
    /// The neighbour grid refused the particles (e.g. more than it can index).
    #[error("neighbour grid: {0}")]
    Grid(String),
    /// A state to restore does not match the simulation.
    #[error("restore_state: {0}")]
    Restore(String),
    /// A position, velocity, density, pressure or acceleration became NaN or infinite.
    #[error(
        "non-finite value at step {step}, particle {particle}: {cause} \
         (usually a time step too large for the stiffness: lower time.cfl or fluid.speed_of_sound; \
         with solver.method = \"dfsph\", lower time.cfl or solver.density_tolerance)"
    )]
    NonFinite {
        /// The step during which it happened (the count before the step).
        step: u64,
        /// The particle's index in the current (possibly reordered) arrays.
        particle: usize,
        /// Which quantity and its value.
        cause: String,
    },
    /// The CFL condition asked for a step below `time.min_dt`: the simulation is blowing up.
    #[error(
        "time step {dt:e} s at step {step} is below time.min_dt = {min_dt:e} s \
         (max speed {max_speed} m/s, max acceleration {max_acceleration} m/s²): the run is unstable"
    )]
    TimeStepTooSmall {
        /// The step count.
        step: u64,
        /// The step the CFL condition asked for, s.
        dt: f32,
        /// The lower bound from the scene, s.
        min_dt: f32,
        /// Largest particle speed, m/s.
        max_speed: f32,
        /// Largest particle acceleration, m/s².
        max_acceleration: f32,
    },
}

impl SolverError {
    /// Shorthand for [`SolverError::InvalidScene`].
    pub(crate) fn invalid(
        key: impl Into<String>,
        value: impl std::fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        SolverError::InvalidScene {
            key: key.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}
