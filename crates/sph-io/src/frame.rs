//! Particle frames and per-step statistics, and their wire formats: `foxglove.PointCloud`
//! (protobuf) on `/particles`, JSON on `/stats`.

use foxglove::messages::{
    PackedElementField, PointCloud, Pose, Quaternion, Timestamp, Vector3,
    packed_element_field::NumericType,
};
use prost::Message as _;
use serde::{Deserialize, Serialize};

/// The packed float32 fields of every `/particles` point, in byte order. Units: position m,
/// velocity m/s, density kg/m³, pressure Pa.
pub const POINT_FIELDS: [&str; 8] = ["x", "y", "z", "vx", "vy", "vz", "density", "pressure"];

/// Bytes per point in `/particles` (eight little-endian float32).
pub const POINT_STRIDE: usize = 4 * POINT_FIELDS.len();

/// The Foxglove frame every frame and wall is expressed in.
pub const FRAME_ID: &str = "world";

/// Borrowed per-particle state of one output frame: what [`crate::Recorder::write_frame`] takes.
#[derive(Debug, Clone, Copy)]
pub struct FrameRef<'a> {
    /// Simulated time, s (stored as the MCAP log time in ns).
    pub time: f64,
    /// Positions, m.
    pub positions: &'a [[f32; 3]],
    /// Velocities, m/s.
    pub velocities: &'a [[f32; 3]],
    /// Densities, kg/m³.
    pub densities: &'a [f32],
    /// Pressures, Pa.
    pub pressures: &'a [f32],
}

/// One decoded `/particles` frame, struct-of-arrays, bit-exact to what was written.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Simulated time, s: the log time in ns divided by 10⁹.
    pub time: f64,
    /// The MCAP log time, ns.
    pub log_time_ns: u64,
    /// Positions, m.
    pub positions: Vec<[f32; 3]>,
    /// Velocities, m/s.
    pub velocities: Vec<[f32; 3]>,
    /// Densities, kg/m³.
    pub densities: Vec<f32>,
    /// Pressures, Pa.
    pub pressures: Vec<f32>,
}

impl Frame {
    /// Number of particles in the frame.
    #[must_use]
    pub fn particle_count(&self) -> usize {
        self.positions.len()
    }

    /// Borrows the frame in the form [`crate::Recorder::write_frame`] takes.
    #[must_use]
    pub fn as_ref(&self) -> FrameRef<'_> {
        FrameRef {
            time: self.time,
            positions: &self.positions,
            velocities: &self.velocities,
            densities: &self.densities,
            pressures: &self.pressures,
        }
    }
}

/// One `/stats` message: the solver's step statistics plus wall-clock cost. `cargo xtask run`
/// writes one per output frame, from the frame's last step: `step` and the density errors are
/// that step's, `dt` the CFL time step of the steps since the previous record (their mean,
/// leaving out the last, which is shortened to land on the frame time), `ms_per_step` the mean
/// wall-clock cost of those steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Step index since the start of the run (1 for the first step).
    pub step: u64,
    /// Simulated time after the step, s.
    pub time: f64,
    /// The solver's time step, s (see the type's docs for what `cargo xtask run` writes).
    pub dt: f64,
    /// Number of fluid particles.
    pub particle_count: u64,
    /// Total kinetic energy Σ ½ m |v|², J.
    pub kinetic_energy: f64,
    /// max_i |ρ_i − ρ0| / ρ0 (dimensionless).
    pub max_density_error: f64,
    /// mean_i |ρ_i − ρ0| / ρ0 (dimensionless).
    pub mean_density_error: f64,
    /// Wall-clock time per step, ms.
    pub ms_per_step: f64,
}

/// JSON schema of [`StepRecord`], stored as the `/stats` schema (encoding `jsonschema`).
pub const STATS_JSON_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "wallsph.StepStats",
  "description": "Statistics of one SPH time step",
  "type": "object",
  "properties": {
    "step": { "type": "integer", "minimum": 0, "description": "step index since the start of the run" },
    "time": { "type": "number", "description": "simulated time after the step, s" },
    "dt": { "type": "number", "description": "the solver's CFL time step, s" },
    "particle_count": { "type": "integer", "minimum": 0, "description": "number of fluid particles" },
    "kinetic_energy": { "type": "number", "description": "total kinetic energy, J" },
    "max_density_error": { "type": "number", "description": "max |rho - rho0| / rho0" },
    "mean_density_error": { "type": "number", "description": "mean |rho - rho0| / rho0" },
    "ms_per_step": { "type": "number", "description": "wall-clock time per step, ms" }
  },
  "required": ["step", "time", "dt", "particle_count", "kinetic_energy",
               "max_density_error", "mean_density_error", "ms_per_step"]
}"#;

/// Simulated seconds → MCAP log time in ns (rounded to the nearest ns).
pub(crate) fn time_to_ns(time: f64) -> Option<u64> {
    let ns = (time * 1e9).round();
    // u64::MAX as f64 rounds up to 2^64, so `<` keeps the cast in range.
    (ns.is_finite() && ns >= 0.0 && ns < u64::MAX as f64).then_some(ns as u64)
}

/// MCAP log time in ns → simulated seconds.
pub(crate) fn ns_to_time(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

fn timestamp(ns: u64) -> Timestamp {
    // Seconds above u32::MAX (year 2106) saturate; simulated runs never get near.
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new(sec, (ns % 1_000_000_000) as u32)
}

/// Packs a frame into a serialized `foxglove.PointCloud`. The caller checked the lengths.
pub(crate) fn encode_point_cloud(frame: &FrameRef<'_>, log_time_ns: u64, out: &mut Vec<u8>) {
    let count = frame.positions.len();
    let mut data = Vec::with_capacity(count * POINT_STRIDE);
    for i in 0..count {
        let [x, y, z] = frame.positions[i];
        let [vx, vy, vz] = frame.velocities[i];
        for value in [x, y, z, vx, vy, vz, frame.densities[i], frame.pressures[i]] {
            data.extend_from_slice(&value.to_le_bytes());
        }
    }
    let fields = POINT_FIELDS
        .iter()
        .enumerate()
        .map(|(k, name)| PackedElementField {
            name: (*name).to_string(),
            offset: (4 * k) as u32,
            r#type: NumericType::Float32 as i32,
        })
        .collect();
    let cloud = PointCloud {
        timestamp: Some(timestamp(log_time_ns)),
        frame_id: FRAME_ID.to_string(),
        pose: Some(identity_pose()),
        point_stride: POINT_STRIDE as u32,
        fields,
        data: data.into(),
    };
    out.clear();
    out.reserve(cloud.encoded_len());
    cloud
        .encode(out)
        .expect("a Vec<u8> grows to fit any message");
}

pub(crate) fn identity_pose() -> Pose {
    Pose {
        position: Some(Vector3 {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    }
}

/// Decodes a serialized `foxglove.PointCloud` into a [`Frame`]. Fields are found by name, so any
/// stride and field order with float32 `x y z vx vy vz density pressure` reads back.
pub(crate) fn decode_point_cloud(bytes: &[u8], log_time_ns: u64) -> Result<Frame, String> {
    let cloud = PointCloud::decode(bytes).map_err(|e| format!("not a foxglove.PointCloud: {e}"))?;
    let stride = cloud.point_stride as usize;
    let mut offsets = [0usize; 8];
    for (slot, name) in offsets.iter_mut().zip(POINT_FIELDS) {
        let field = cloud
            .fields
            .iter()
            .find(|f| f.name == name)
            .ok_or_else(|| format!("point field `{name}` is missing"))?;
        if field.r#type != NumericType::Float32 as i32 {
            return Err(format!("point field `{name}` is not float32"));
        }
        let offset = field.offset as usize;
        if offset + 4 > stride {
            return Err(format!(
                "point field `{name}` at byte {offset} does not fit the stride {stride}"
            ));
        }
        *slot = offset;
    }
    let data = &cloud.data[..];
    if stride == 0 || data.len() % stride != 0 {
        return Err(format!(
            "{} data bytes are not a whole number of {stride}-byte points",
            data.len()
        ));
    }
    let count = data.len() / stride;
    let read = |point: usize, field: usize| {
        let at = point * stride + offsets[field];
        f32::from_le_bytes([data[at], data[at + 1], data[at + 2], data[at + 3]])
    };
    let mut frame = Frame {
        time: ns_to_time(log_time_ns),
        log_time_ns,
        positions: Vec::with_capacity(count),
        velocities: Vec::with_capacity(count),
        densities: Vec::with_capacity(count),
        pressures: Vec::with_capacity(count),
    };
    for i in 0..count {
        frame.positions.push([read(i, 0), read(i, 1), read(i, 2)]);
        frame.velocities.push([read(i, 3), read(i, 4), read(i, 5)]);
        frame.densities.push(read(i, 6));
        frame.pressures.push(read(i, 7));
    }
    Ok(frame)
}
