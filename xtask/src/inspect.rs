//! `cargo xtask inspect RUN.mcap`: what a recording holds, including whether it was cut short.

use std::path::PathBuf;

use anyhow::{Context, Result};
use sph_io::{Recording, StepRecord};

/// Arguments of `cargo xtask inspect`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The recording to summarise.
    pub recording: PathBuf,
}

fn stats_line(label: &str, s: &StepRecord) -> String {
    format!(
        "{label:<12} step {} · t = {:.4} s · dt = {:.3e} s · {} particles · KE = {:.4e} J · \
         ρ err max {:.3} % mean {:.3} % · {:.2} ms/step",
        s.step,
        s.time,
        s.dt,
        s.particle_count,
        s.kinetic_energy,
        100.0 * s.max_density_error,
        100.0 * s.mean_density_error,
        s.ms_per_step
    )
}

/// Runs `cargo xtask inspect`.
pub fn run(args: Args) -> Result<()> {
    let recording = Recording::open(&args.recording)
        .with_context(|| format!("cannot inspect `{}`", args.recording.display()))?;
    println!(
        "{} · {:.2} MB · {}",
        recording.path().display(),
        recording.file_size() as f64 / 1e6,
        match recording.truncation() {
            None => "complete (summary and index present)".to_string(),
            Some(t) => format!(
                "TRUNCATED: read up to the last complete chunk ({})",
                t.reason
            ),
        }
    );
    println!("channels:");
    for c in recording.channels() {
        println!(
            "  {:<11} {:<22} {:<8} {} messages",
            c.topic, c.schema_name, c.message_encoding, c.message_count
        );
    }
    let frames = recording.frames();
    match recording.time_span() {
        Some((first, last)) => {
            let counts: Vec<usize> = frames.iter().map(|f| f.particle_count()).collect();
            let (min, max) = (
                counts.iter().min().copied().unwrap_or(0),
                counts.iter().max().copied().unwrap_or(0),
            );
            let bytes_per_frame = recording.file_size() as f64 / frames.len() as f64;
            println!(
                "frames:      {} · t = {first:.4} … {last:.4} s · particles {} · {:.1} kB/frame on disk",
                frames.len(),
                if min == max {
                    min.to_string()
                } else {
                    format!("{min} … {max}")
                },
                bytes_per_frame / 1e3
            );
        }
        None => println!("frames:      none"),
    }
    match (recording.stats().first(), recording.stats().last()) {
        (Some(first), Some(last)) => {
            println!("{}", stats_line("first stats", first));
            println!("{}", stats_line("last stats", last));
        }
        _ => println!("stats:       none"),
    }
    let walls = recording.walls();
    if !walls.is_empty() {
        let names: Vec<String> = walls
            .iter()
            .map(|w| {
                let kind = serde_kind(&w.shape);
                format!("{} ({kind})", w.name)
            })
            .collect();
        println!("walls:       {}", names.join(", "));
    }
    for record in recording.metadata() {
        let keys: Vec<&str> = record.entries.keys().map(String::as_str).collect();
        println!("metadata:    {} [{}]", record.name, keys.join(", "));
    }
    if let Some(commit) = recording
        .metadata_named("wallsph.build")
        .and_then(|build| build.get("git_commit"))
    {
        println!("built from:  {commit}");
    }
    Ok(())
}

fn serde_kind(shape: &sph_io::WallShape) -> &'static str {
    use sph_io::WallShape;
    match shape {
        WallShape::Plane { .. } => "plane",
        WallShape::Box {
            fluid_inside: true, ..
        } => "container box",
        WallShape::Box { .. } => "box",
        WallShape::Sphere {
            fluid_inside: true, ..
        } => "spherical container",
        WallShape::Sphere { .. } => "sphere",
        WallShape::Capsule { .. } => "capsule",
        WallShape::Cylinder { .. } => "cylinder",
        WallShape::Mesh { .. } => "mesh",
    }
}
