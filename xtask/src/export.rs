//! `cargo xtask export RUN.mcap -o DIR`: recorded frames as PLY or VTK particle files for
//! ParaView and Blender.

use std::path::PathBuf;

use anyhow::{Context, Result, bail, ensure};
use sph_io::{ExportFormat, Recording, export_frame};

/// Arguments of `cargo xtask export`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The recording to export.
    pub recording: PathBuf,
    /// Output folder (created); files are named frame_NNNNN.EXT by frame index.
    #[arg(short, long, default_value = "out/frames")]
    pub output: PathBuf,
    /// File format.
    #[arg(long, value_enum, default_value_t = FormatArg::Ply)]
    pub format: FormatArg,
    /// Export every Nth frame (default: every frame).
    #[arg(long, value_name = "N", default_value_t = 1, conflicts_with = "time")]
    pub every: usize,
    /// Export only the frame at this simulated time, s (the last at or before it).
    #[arg(long, value_name = "T")]
    pub time: Option<f64>,
}

/// Export formats.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum FormatArg {
    /// Binary PLY (Blender, MeshLab, ParaView).
    Ply,
    /// Legacy binary VTK polydata (ParaView, VisIt).
    Vtk,
}

/// Runs `cargo xtask export`.
pub fn run(args: Args) -> Result<()> {
    ensure!(
        args.every >= 1,
        "--every 0: give N ≥ 1 to export every Nth frame"
    );
    let recording = Recording::open(&args.recording)
        .with_context(|| format!("cannot export `{}`", args.recording.display()))?;
    if let Some(t) = recording.truncation() {
        eprintln!(
            "note: `{}` is truncated ({}); exporting the complete frames",
            args.recording.display(),
            t.reason
        );
    }
    let frames = recording.frames();
    if frames.is_empty() {
        bail!("`{}` holds no particle frames", args.recording.display());
    }
    let format = match args.format {
        FormatArg::Ply => ExportFormat::Ply,
        FormatArg::Vtk => ExportFormat::Vtk,
    };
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
    for &index in &selected {
        let path = args
            .output
            .join(format!("frame_{index:05}.{}", format.extension()));
        export_frame(&frames[index], format, &path)?;
    }
    println!(
        "{} {} files in {} (frames {}…{}, t = {:.4}…{:.4} s)",
        selected.len(),
        format.extension(),
        args.output.display(),
        selected[0],
        selected[selected.len() - 1],
        frames[selected[0]].time,
        frames[selected[selected.len() - 1]].time
    );
    Ok(())
}
