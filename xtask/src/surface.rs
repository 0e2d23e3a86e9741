//! `cargo xtask surface RUN.mcap -o DIR`: a triangle mesh of the fluid surface per frame, by
//! `splashsurf_lib`'s SPH level set and marching cubes, written as Wavefront OBJ.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail, ensure};
use sph_io::{Frame, Recording};
use splashsurf_lib::nalgebra::Vector3;
use splashsurf_lib::{Parameters, reconstruct_surface};

/// Arguments of `cargo xtask surface`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The recording to reconstruct.
    pub recording: PathBuf,
    /// Output folder (created); files are named surface_NNNNN.obj by frame index.
    #[arg(short, long, default_value = "out/surface")]
    pub output: PathBuf,
    /// Reconstruct every Nth frame (default: every frame).
    #[arg(long, value_name = "N", default_value_t = 1, conflicts_with = "time")]
    pub every: usize,
    /// Reconstruct only the frame at this simulated time, s (the last at or before it).
    #[arg(long, value_name = "T")]
    pub time: Option<f64>,
    /// Reconstruction settings.
    #[command(flatten)]
    pub reconstruction: Reconstruction,
}

/// The reconstruction's settings, shared by `cargo xtask surface` and
/// `cargo xtask render --surface`.
#[derive(clap::Args, Debug, Clone)]
pub struct Reconstruction {
    /// Kernel support radius in particle radii (splashsurf's default 4, i.e. two spacings).
    #[arg(long, default_value_t = 4.0)]
    pub support: f32,
    /// Marching cubes cell size in particle radii (smaller: finer and slower).
    #[arg(long, default_value_t = 0.75)]
    pub cube_size: f32,
    /// Iso-surface threshold of the normalised density.
    #[arg(long, default_value_t = 0.6)]
    pub iso: f32,
}

impl Reconstruction {
    /// Checks that every setting is positive.
    pub fn check(&self) -> Result<()> {
        ensure!(
            self.support > 0.0 && self.cube_size > 0.0 && self.iso > 0.0,
            "--support, --cube-size and --iso must be > 0"
        );
        Ok(())
    }
}

/// The particle spacing (m) and rest density (kg/m³) that `cargo xtask run` wrote into the
/// recording's `wallsph.parameters` metadata (rest density 1000 kg/m³ when missing).
pub fn particle_parameters(recording: &Recording) -> Result<(f32, f32)> {
    let parameter = |key: &str| {
        recording
            .metadata_named("wallsph.parameters")
            .and_then(|m| m.get(key))
            .and_then(|v| v.parse::<f32>().ok())
    };
    let spacing = parameter("spacing_m").context(
        "the recording has no `spacing_m` in its wallsph.parameters metadata (not written by `cargo xtask run`)",
    )?;
    Ok((spacing, parameter("rest_density_kg_m3").unwrap_or(1000.0)))
}

/// A surface mesh: vertices (m) and triangles.
pub struct SurfaceMesh {
    /// Vertex positions, m.
    pub vertices: Vec<[f32; 3]>,
    /// Vertex indices, three per triangle, counter-clockwise seen from outside.
    pub triangles: Vec<[usize; 3]>,
}

/// Reconstructs the fluid surface of `frame` for particles of radius `radius` (half the
/// spacing, m) and rest density `rest_density` (kg/m³).
pub fn reconstruct(
    frame: &Frame,
    radius: f32,
    rest_density: f32,
    settings: &Reconstruction,
) -> Result<SurfaceMesh> {
    let positions: Vec<Vector3<f32>> = frame
        .positions
        .iter()
        .map(|p| Vector3::new(p[0], p[1], p[2]))
        .collect();
    let mut parameters = Parameters::new(
        radius,
        settings.support * radius,
        settings.cube_size * radius,
    );
    parameters.rest_density = rest_density;
    parameters.iso_surface_threshold = settings.iso;
    let reconstruction = reconstruct_surface::<i64, f32>(&positions, &parameters)
        .map_err(|e| anyhow::anyhow!("surface reconstruction at t = {} s: {e}", frame.time))?;
    let mesh = &reconstruction.mesh;
    Ok(SurfaceMesh {
        vertices: mesh.vertices.iter().map(|v| [v.x, v.y, v.z]).collect(),
        triangles: mesh.triangles.clone(),
    })
}

/// Writes `mesh` as Wavefront OBJ.
pub fn write_obj(mesh: &SurfaceMesh, path: &Path) -> Result<()> {
    let file = std::fs::File::create(path)
        .with_context(|| format!("cannot write `{}`", path.display()))?;
    let mut out = std::io::BufWriter::new(file);
    writeln!(out, "# wallsph fluid surface (splashsurf_lib)")?;
    for v in &mesh.vertices {
        writeln!(out, "v {} {} {}", v[0], v[1], v[2])?;
    }
    for t in &mesh.triangles {
        writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
    }
    out.flush()?;
    Ok(())
}

/// Runs `cargo xtask surface`.
pub fn run(args: Args) -> Result<()> {
    ensure!(args.every >= 1, "--every 0: give N ≥ 1");
    args.reconstruction.check()?;
    let recording = Recording::open(&args.recording)
        .with_context(|| format!("cannot read `{}`", args.recording.display()))?;
    let frames = recording.frames();
    if frames.is_empty() {
        bail!("`{}` holds no particle frames", args.recording.display());
    }
    let (spacing, rest_density) = particle_parameters(&recording)?;
    let selected: Vec<usize> = match args.time {
        Some(t) => {
            let frame = recording.frame_at(t).expect("frames is not empty");
            vec![
                frames
                    .iter()
                    .position(|f| std::ptr::eq(f, frame))
                    .unwrap_or(0),
            ]
        }
        None => (0..frames.len()).step_by(args.every).collect(),
    };
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create the folder `{}`", args.output.display()))?;
    for index in selected {
        let frame = &frames[index];
        let mesh = reconstruct(frame, 0.5 * spacing, rest_density, &args.reconstruction)?;
        let path = args.output.join(format!("surface_{index:05}.obj"));
        write_obj(&mesh, &path)?;
        println!(
            "{} · t = {:.4} s · {} particles → {} vertices, {} triangles",
            path.display(),
            frame.time,
            frame.particle_count(),
            mesh.vertices.len(),
            mesh.triangles.len()
        );
    }
    Ok(())
}
