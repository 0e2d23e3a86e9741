//! `cargo xtask render`, particles and `--surface`, as a user drives it: the picture (its size,
//! fluid and wall pixels, the legend), the animated GIF, and the bad inputs (no walls, no
//! particles, a truncated recording, a time outside the recording) that must give a clear
//! message and never a panic. Recordings are written directly (a few hundred particles, no
//! simulation), so each test takes seconds.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use sph_io::{Compression, FrameRef, Recorder, RecorderOptions, Wall, WallShape};
use tiny_skia::Pixmap;

const SPACING: f32 = 0.01;
const BACKGROUND: [u8; 3] = [24, 26, 32];

fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("xtask-render-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn xtask(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// A block of 8 × 8 × 6 = 384 particles in the corner of a box container (0.3 × 0.2 × 0.1 m),
/// moving right faster the higher they are; frame k shifts the block by 1 cm. With `walls`
/// false there is no `/walls` channel; `particles` false writes empty frames.
fn write_recording(
    path: &Path,
    frames: usize,
    walls: bool,
    particles: bool,
    options: RecorderOptions,
) {
    let mut recorder = Recorder::create(path, options).unwrap();
    let entries: BTreeMap<String, String> = [
        ("spacing_m", SPACING.to_string()),
        ("rest_density_kg_m3", "1000".into()),
        ("gravity_m_s2", "0 -9.81 0".into()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    recorder
        .write_metadata("wallsph.parameters", entries)
        .unwrap();
    if walls {
        let tank = Wall {
            name: "tank".into(),
            shape: WallShape::Box {
                min: [0.0, 0.0, 0.0],
                max: [0.3, 0.2, 0.1],
                fluid_inside: true,
            },
        };
        recorder.write_walls(0.0, &[tank]).unwrap();
    }
    for k in 0..frames {
        let mut positions = Vec::new();
        let mut velocities = Vec::new();
        if particles {
            for i in 0..8 {
                for j in 0..8 {
                    for l in 0..6 {
                        let h = (j as f32 + 0.5) * SPACING;
                        positions.push([
                            (i as f32 + 0.5) * SPACING + 0.01 * k as f32,
                            h,
                            (l as f32 + 0.5) * SPACING + 0.02,
                        ]);
                        velocities.push([10.0 * h, 0.0, 0.0]);
                    }
                }
            }
        }
        let n = positions.len();
        let densities = vec![1000.0; n];
        let pressures: Vec<f32> = positions.iter().map(|p| 9810.0 * (0.08 - p[1])).collect();
        recorder
            .write_frame(FrameRef {
                time: 0.02 * k as f64,
                positions: &positions,
                velocities: &velocities,
                densities: &densities,
                pressures: &pressures,
            })
            .unwrap();
    }
    recorder.finish().unwrap();
}

/// Pixels of `pixmap` in the box `x0..x1` × `y0..y1` that `pick` accepts.
fn count(
    pixmap: &Pixmap,
    (x0, x1, y0, y1): (u32, u32, u32, u32),
    pick: impl Fn([u8; 3]) -> bool,
) -> usize {
    (y0..y1.min(pixmap.height()))
        .flat_map(|y| (x0..x1.min(pixmap.width())).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let c = pixmap.pixel(x, y).unwrap();
            pick([c.red(), c.green(), c.blue()])
        })
        .count()
}

/// Coloured (fluid: saturated) and grey (walls: bright, unsaturated) pixels outside the legend.
fn fluid_and_wall_pixels(pixmap: &Pixmap) -> (usize, usize) {
    let (w, h) = (pixmap.width(), pixmap.height());
    let legend = |x: u32, y: u32| x < w / 2 && y < h / 4;
    let (mut fluid, mut wall) = (0, 0);
    for y in 0..h {
        for x in 0..w {
            if legend(x, y) {
                continue;
            }
            let c = pixmap.pixel(x, y).unwrap();
            let rgb = [c.red(), c.green(), c.blue()].map(i32::from);
            let (max, min) = (*rgb.iter().max().unwrap(), *rgb.iter().min().unwrap());
            if max - min > 60 {
                fluid += 1;
            } else if min > 60 && max - min < 40 {
                wall += 1;
            }
        }
    }
    (fluid, wall)
}

fn assert_legend(pixmap: &Pixmap) {
    // The legend panel in the top left: the colour bar and light text over a dark panel.
    let s = pixmap.height() as f32 / 720.0;
    let panel = (0, (290.0 * s) as u32, 0, (130.0 * s) as u32);
    let light = count(pixmap, panel, |c| c.iter().all(|&v| v > 150));
    let red = count(pixmap, panel, |c| c[0] > 180 && c[2] < 100);
    let blue = count(pixmap, panel, |c| c[2] > 130 && c[0] < 60);
    assert!(
        light > 40 && red > 50 && blue > 50,
        "legend: {light} light, {red} red, {blue} blue pixels"
    );
}

#[test]
fn the_surface_render_shows_fluid_walls_and_the_legend() {
    let dir = scratch("surface");
    write_recording(
        &dir.join("r.mcap"),
        2,
        true,
        true,
        RecorderOptions::default(),
    );
    for (mode, file) in [
        (&["--surface"][..], "surface.png"),
        (&[][..], "particles.png"),
    ] {
        let mut args = vec![
            "render", "r.mcap", "--width", "480", "--height", "270", "-o", file,
        ];
        args.extend_from_slice(mode);
        let out = xtask(&dir, &args);
        assert!(out.status.success(), "{}", text(&out));
        let pixmap = Pixmap::load_png(dir.join(file)).unwrap();
        assert_eq!((pixmap.width(), pixmap.height()), (480, 270));
        let (fluid, wall) = fluid_and_wall_pixels(&pixmap);
        assert!(fluid > 1000, "{file}: {fluid} fluid pixels");
        assert!(wall > 200, "{file}: {wall} wall pixels");
        assert_legend(&pixmap);
        let background = count(&pixmap, (0, 480, 0, 270), |c| c == BACKGROUND);
        assert!(background > 480 * 270 / 10, "{file}: the background shows");
    }
    // The surface is one closed body: shaded faces, not a cloud of discs with gaps between.
    let out = xtask(
        &dir,
        &[
            "render",
            "r.mcap",
            "--surface",
            "--width",
            "480",
            "--height",
            "270",
            "--camera",
            "0.14,0.12,0.2,0.05,0.04,0.05",
            "--no-legend",
            "-o",
            "near.png",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("surface of"), "{}", text(&out));
    let near = Pixmap::load_png(dir.join("near.png")).unwrap();
    assert!(
        fluid_and_wall_pixels(&near).0 > 5000,
        "close up, the fluid fills the view"
    );
}

#[test]
fn every_nth_frame_to_a_gif_is_one_animation_timed_by_the_recording() {
    let dir = scratch("gif");
    write_recording(
        &dir.join("r.mcap"),
        5,
        true,
        true,
        RecorderOptions::default(),
    );
    let out = xtask(
        &dir,
        &[
            "render",
            "r.mcap",
            "--surface",
            "--every",
            "2",
            "--width",
            "320",
            "--height",
            "180",
            "-o",
            "anim/a.gif",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let file = std::fs::File::open(dir.join("anim/a.gif")).unwrap();
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options.read_info(file).unwrap();
    assert_eq!((decoder.width(), decoder.height()), (320, 180));
    let mut delays = Vec::new();
    let mut first = None;
    while let Some(frame) = decoder.read_next_frame().unwrap() {
        delays.push(frame.delay);
        first.get_or_insert_with(|| frame.buffer.to_vec());
    }
    // Frames 0, 2, 4, 0.04 s of simulated time apart: 4/100 s each.
    assert_eq!(delays, vec![4, 4, 4]);
    // The legend (with the time) is on the frame.
    let rgba = first.unwrap();
    let lit = (0..60)
        .flat_map(|y| (0..140).map(move |x| (y * 320 + x) * 4))
        .filter(|&i| rgba[i] > 150 && rgba[i + 1] > 150 && rgba[i + 2] > 150)
        .count();
    assert!(lit > 50, "legend text: {lit} light pixels");
}

#[test]
fn a_recording_without_walls_draws_the_fluid_and_says_so() {
    let dir = scratch("nowalls");
    write_recording(
        &dir.join("r.mcap"),
        1,
        false,
        true,
        RecorderOptions::default(),
    );
    for mode in ["--surface", "--no-legend"] {
        let out = xtask(
            &dir,
            &[
                "render", "r.mcap", mode, "--width", "320", "--height", "180", "-o", "f.png",
            ],
        );
        assert!(out.status.success(), "{}", text(&out));
        assert!(text(&out).contains("no walls"), "{}", text(&out));
        let pixmap = Pixmap::load_png(dir.join("f.png")).unwrap();
        assert!(
            fluid_and_wall_pixels(&pixmap).0 > 500,
            "{mode}: the fluid is drawn"
        );
    }
}

#[test]
fn a_frame_without_particles_draws_the_walls_and_says_so() {
    let dir = scratch("empty");
    write_recording(
        &dir.join("r.mcap"),
        2,
        true,
        false,
        RecorderOptions::default(),
    );
    for mode in ["--surface", "--no-legend"] {
        let out = xtask(
            &dir,
            &[
                "render", "r.mcap", mode, "--width", "320", "--height", "180", "-o", "f.png",
            ],
        );
        assert!(out.status.success(), "{}", text(&out));
        assert!(
            text(&out).contains("holds no particles: drawing the walls only"),
            "{}",
            text(&out)
        );
        let pixmap = Pixmap::load_png(dir.join("f.png")).unwrap();
        let (fluid, wall) = fluid_and_wall_pixels(&pixmap);
        assert!(wall > 100, "{mode}: walls drawn ({wall} px)");
        assert!(fluid < 50, "{mode}: no fluid ({fluid} px)");
    }
    let out = xtask(
        &dir,
        &[
            "render",
            "r.mcap",
            "--surface",
            "--every",
            "1",
            "-o",
            "a.gif",
            "--width",
            "160",
            "--height",
            "90",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
}

#[test]
fn a_truncated_recording_draws_its_complete_frames_or_says_why_not() {
    let dir = scratch("truncated");
    let options = RecorderOptions {
        compression: Compression::None,
        chunk_size: 4096,
        ..RecorderOptions::default()
    };
    write_recording(&dir.join("full.mcap"), 6, true, true, options);
    let bytes = std::fs::read(dir.join("full.mcap")).unwrap();
    std::fs::write(dir.join("cut.mcap"), &bytes[..bytes.len() * 2 / 3]).unwrap();
    let out = xtask(
        &dir,
        &[
            "render",
            "cut.mcap",
            "--surface",
            "--width",
            "320",
            "--height",
            "180",
            "-o",
            "f.png",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("truncated"), "{}", text(&out));
    assert!(dir.join("f.png").is_file());

    std::fs::write(dir.join("stub.mcap"), &bytes[..100]).unwrap();
    let out = xtask(&dir, &["render", "stub.mcap", "--surface", "-o", "g.png"]);
    assert!(!out.status.success());
    let message = text(&out);
    assert!(!message.contains("panicked"), "{message}");
    assert!(message.contains("stub.mcap"), "names the file: {message}");
    assert!(!dir.join("g.png").exists());
}

#[test]
fn a_time_outside_the_recording_is_refused_with_its_span() {
    let dir = scratch("time");
    write_recording(
        &dir.join("r.mcap"),
        3,
        true,
        true,
        RecorderOptions::default(),
    );
    for t in ["5", "-1"] {
        let out = xtask(
            &dir,
            &["render", "r.mcap", "--surface", "--time", t, "-o", "f.png"],
        );
        assert!(!out.status.success());
        let message = text(&out);
        assert!(
            message.contains("outside the recording") && message.contains("0.04 s"),
            "{message}"
        );
        assert!(!message.contains("panicked"), "{message}");
    }
    let out = xtask(
        &dir,
        &[
            "render", "r.mcap", "--time", "0.03", "--width", "160", "--height", "90", "-o", "f.png",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    assert!(
        text(&out).contains("frame 1 at t = 0.0200 s"),
        "{}",
        text(&out)
    );
    // A camera that cannot be parsed is a usage error, not a panic.
    let out = xtask(
        &dir,
        &["render", "r.mcap", "--camera", "1,2,3", "-o", "f.png"],
    );
    assert!(!out.status.success());
    assert!(text(&out).contains("give 2 numbers"), "{}", text(&out));
}
