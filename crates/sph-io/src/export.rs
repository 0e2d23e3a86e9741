//! Particle export for ParaView and Blender: binary PLY (little-endian) and legacy VTK polydata
//! (binary, big-endian as the format requires). Values are written as the recorded `f32`s, so an
//! export is as exact as the recording.

use std::io::Write;
use std::path::Path;

use crate::error::IoError;
use crate::frame::Frame;

/// A particle file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    /// Binary little-endian PLY: one vertex per particle with float properties
    /// `x y z vx vy vz density pressure` (Blender, MeshLab, ParaView).
    Ply,
    /// Legacy VTK polydata, binary: points, one vertex cell per particle, point data
    /// `velocity` (vector), `density` and `pressure` (scalars) (ParaView, VisIt).
    Vtk,
}

impl ExportFormat {
    /// The usual file extension, without the dot.
    #[must_use]
    pub fn extension(self) -> &'static str {
        match self {
            ExportFormat::Ply => "ply",
            ExportFormat::Vtk => "vtk",
        }
    }
}

/// Writes `frame` as binary little-endian PLY.
pub fn write_ply(frame: &Frame, out: &mut impl Write) -> std::io::Result<()> {
    let n = frame.particle_count();
    write!(
        out,
        "ply\nformat binary_little_endian 1.0\ncomment wallsph frame at t = {} s\n\
         element vertex {n}\n",
        frame.time
    )?;
    for name in ["x", "y", "z", "vx", "vy", "vz", "density", "pressure"] {
        writeln!(out, "property float {name}")?;
    }
    out.write_all(b"end_header\n")?;
    let mut row = [0u8; 32];
    for i in 0..n {
        let values = [
            frame.positions[i][0],
            frame.positions[i][1],
            frame.positions[i][2],
            frame.velocities[i][0],
            frame.velocities[i][1],
            frame.velocities[i][2],
            frame.densities[i],
            frame.pressures[i],
        ];
        for (k, v) in values.iter().enumerate() {
            row[4 * k..4 * k + 4].copy_from_slice(&v.to_le_bytes());
        }
        out.write_all(&row)?;
    }
    Ok(())
}

/// Writes `frame` as legacy binary VTK polydata.
pub fn write_vtk(frame: &Frame, out: &mut impl Write) -> std::io::Result<()> {
    let n = frame.particle_count();
    write!(
        out,
        "# vtk DataFile Version 3.0\nwallsph frame at t = {} s\nBINARY\nDATASET POLYDATA\n\
         POINTS {n} float\n",
        frame.time
    )?;
    let floats = |out: &mut dyn Write, values: &mut dyn Iterator<Item = f32>| {
        for v in values {
            out.write_all(&v.to_be_bytes())?;
        }
        std::io::Result::Ok(())
    };
    floats(out, &mut frame.positions.iter().flatten().copied())?;
    write!(out, "\nVERTICES {n} {}\n", 2 * n)?;
    for i in 0..n {
        out.write_all(&1i32.to_be_bytes())?;
        out.write_all(&(i as i32).to_be_bytes())?;
    }
    write!(out, "\nPOINT_DATA {n}\nVECTORS velocity float\n")?;
    floats(out, &mut frame.velocities.iter().flatten().copied())?;
    out.write_all(b"\nSCALARS density float 1\nLOOKUP_TABLE default\n")?;
    floats(out, &mut frame.densities.iter().copied())?;
    out.write_all(b"\nSCALARS pressure float 1\nLOOKUP_TABLE default\n")?;
    floats(out, &mut frame.pressures.iter().copied())?;
    out.write_all(b"\n")?;
    Ok(())
}

/// Writes `frame` to `path` in `format`.
pub fn export_frame(frame: &Frame, format: ExportFormat, path: &Path) -> Result<(), IoError> {
    let create = |source| IoError::Export {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(create)?;
    let mut out = std::io::BufWriter::new(file);
    match format {
        ExportFormat::Ply => write_ply(frame, &mut out),
        ExportFormat::Vtk => write_vtk(frame, &mut out),
    }
    .and_then(|()| out.flush())
    .map_err(create)
}
