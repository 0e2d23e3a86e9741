//! `cargo xtask bake`: bake OBJ meshes into a narrow-band signed distance field file, check a
//! field file, or measure the bake table of docs/notes/wall-sdf.md.

use std::path::{Path, PathBuf};
use std::time::Instant;

use std::fmt::Write as _;

use anyhow::{Context, Result, bail};
use glam::{DVec3, Quat, Vec3};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use wall_sdf::{
    FieldParams, MappedField, MeshSdf, MeshSource, MeshTransform, Sdf, SignMode, checksum64,
    measure_error,
};

/// Sign rule for the bake.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SignName {
    /// Generalised winding number: robust to self-intersections and small holes (default).
    Winding,
    /// Pseudo-normals at the closest feature: clean closed meshes only.
    Pseudo,
    /// Unsigned distance minus half of --thickness: open meshes.
    Unsigned,
}

/// Bake meshes into a field (`-o`), validate a field (`--check`), or print the bake table
/// (`--table`).
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// OBJ meshes to bake into one field (all get the same transform).
    pub meshes: Vec<PathBuf>,
    /// Output field file.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Validate this field file instead of baking (header, checksum, archive, sizes, values;
    /// warns when a source mesh changed since the bake).
    #[arg(long)]
    pub check: Option<PathBuf>,
    /// Bake every mesh in this folder scaled to 1 m at three cell sizes and print the
    /// markdown table of docs/notes/wall-sdf.md.
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// Grid cell size, m.
    #[arg(long, default_value_t = 0.005, allow_negative_numbers = true)]
    pub cell: f32,
    /// Half-width of the stored band, m (≥ the kernel support radius).
    #[arg(long, default_value_t = 0.04, allow_negative_numbers = true)]
    pub band: f32,
    /// Grid padding around the meshes, m (default: the band).
    #[arg(long, allow_negative_numbers = true)]
    pub margin: Option<f32>,
    /// Scale, one value or x,y,z (applied first).
    #[arg(long, value_parser = parse_vec3_or_scalar)]
    pub scale: Option<Vec3>,
    /// Scale so that the largest bounding-box extent of the meshes becomes this length, m
    /// (replaces --scale).
    #[arg(long, conflicts_with = "scale")]
    pub fit: Option<f64>,
    /// Rotation as axis x,y,z and angle in degrees: `0,1,0,90` (applied after scaling).
    #[arg(long, value_parser = parse_rotation, allow_negative_numbers = true)]
    pub rotate: Option<Quat>,
    /// Translation x,y,z, m (applied last).
    #[arg(long, value_parser = parse_vec3, allow_negative_numbers = true)]
    pub translate: Option<Vec3>,
    /// Sign rule.
    #[arg(long, value_enum, default_value_t = SignName::Winding)]
    pub sign: SignName,
    /// Wall thickness for --sign unsigned, m.
    #[arg(long, default_value_t = 0.01)]
    pub thickness: f32,
    /// Refuse grids whose stored data would exceed this many MiB.
    #[arg(long, default_value_t = 4096)]
    pub memory_limit_mib: u64,
    /// Random band points for the error report.
    #[arg(long, default_value_t = 20_000)]
    pub samples: usize,
}

fn parse_floats(text: &str) -> Result<Vec<f64>, String> {
    text.split(',')
        .map(|s| {
            s.trim()
                .parse::<f64>()
                .map_err(|e| format!("`{s}` is not a number ({e})"))
        })
        .collect()
}

fn parse_vec3(text: &str) -> Result<Vec3, String> {
    match parse_floats(text)?[..] {
        [x, y, z] => Ok(Vec3::new(x as f32, y as f32, z as f32)),
        _ => Err(format!("expected x,y,z, got `{text}`")),
    }
}

fn parse_vec3_or_scalar(text: &str) -> Result<Vec3, String> {
    match parse_floats(text)?[..] {
        [s] => Ok(Vec3::splat(s as f32)),
        [x, y, z] => Ok(Vec3::new(x as f32, y as f32, z as f32)),
        _ => Err(format!("expected S or x,y,z, got `{text}`")),
    }
}

fn parse_rotation(text: &str) -> Result<Quat, String> {
    match parse_floats(text)?[..] {
        [x, y, z, degrees] => {
            let axis = Vec3::new(x as f32, y as f32, z as f32)
                .try_normalize()
                .ok_or_else(|| format!("rotation axis of `{text}` is zero"))?;
            Ok(Quat::from_axis_angle(axis, (degrees as f32).to_radians()))
        }
        _ => Err(format!(
            "expected axis_x,axis_y,axis_z,degrees, got `{text}`"
        )),
    }
}

/// Runs `cargo xtask bake`.
pub fn run(args: Args) -> Result<()> {
    if let Some(path) = &args.check {
        return check(path);
    }
    if let Some(dir) = &args.table {
        return table(dir, &args);
    }
    if args.meshes.is_empty() {
        bail!("give at least one MESH.obj to bake (or --check FIELD.sdf, or --table DIR)");
    }
    let output = args
        .output
        .clone()
        .context("give the output field file with -o FIELD.sdf")?;
    let sign = match args.sign {
        SignName::Winding => SignMode::WindingNumber,
        SignName::Pseudo => SignMode::PseudoNormal,
        SignName::Unsigned => SignMode::Unsigned {
            thickness: args.thickness,
        },
    };
    let mut params = FieldParams::new(args.cell, args.band);
    if let Some(margin) = args.margin {
        params.margin = margin;
    }
    params.memory_limit_bytes = args.memory_limit_mib << 20;
    params.validate()?;

    let t_load = Instant::now();
    let mut sources = args
        .meshes
        .iter()
        .map(|m| MeshSource::load(m, MeshTransform::default()))
        .collect::<Result<Vec<_>, _>>()?;
    let scale = match (args.fit, args.scale) {
        (Some(size), _) => {
            let (lo, hi) = raw_bounds(&sources);
            Vec3::splat((size / (hi - lo).max_element()) as f32)
        }
        (None, Some(s)) => s,
        (None, None) => Vec3::ONE,
    };
    let transform = MeshTransform {
        scale,
        rotation: args.rotate.unwrap_or(Quat::IDENTITY),
        translation: args.translate.unwrap_or(Vec3::ZERO),
    };
    transform.validate()?;
    for s in &mut sources {
        s.transform = transform;
    }
    let exact = MeshSdf::new(&sources, sign)?;
    let load_s = t_load.elapsed().as_secs_f64();
    println!(
        "{} mesh(es), {} triangles, bounds {:?}, sign {sign:?}, loaded in {load_s:.2} s",
        sources.len(),
        exact.triangle_count(),
        exact.bounds()
    );

    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("baking {bar:40} {pos}/{len} blocks near the surface ({eta})")
            .expect("static template"),
    );
    let t_bake = Instant::now();
    let field = exact.bake(&params, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    let bake_s = t_bake.elapsed().as_secs_f64();
    field.write(&output)?;
    let stats = field.stats();
    let file_bytes = std::fs::metadata(&output)
        .with_context(|| format!("reading the size of {}", output.display()))?
        .len();
    println!(
        "baked in {bake_s:.2} s on {} threads: grid {:?} nodes, {} of {} blocks stored \
         ({} nodes, {:.1} MiB); wrote {} ({:.1} MiB); peak memory {}",
        rayon::current_num_threads(),
        stats.grid_nodes,
        stats.stored_blocks,
        stats.total_blocks,
        stats.stored_nodes,
        stats.bytes as f64 / 1048576.0,
        output.display(),
        file_bytes as f64 / 1048576.0,
        peak_memory(),
    );
    let points = exact.band_samples(args.samples, args.band, 1);
    let errors = measure_error(&field, &exact, &points, args.cell);
    println!(
        "error vs exact on {} random band points: distance max {:.3e} m ({:.2} cells), RMS \
         {:.3e} m; normal angle RMS {:.2}°, p95 {:.2}°, max {:.1}° (|φ| ≥ one cell); sign \
         errors {}",
        errors.samples,
        errors.max_distance_error,
        errors.max_distance_error / args.cell,
        errors.rms_distance_error,
        errors.rms_normal_angle.to_degrees(),
        errors.p95_normal_angle.to_degrees(),
        errors.max_normal_angle.to_degrees(),
        errors.sign_errors,
    );
    Ok(())
}

fn raw_bounds(sources: &[MeshSource]) -> (DVec3, DVec3) {
    sources.iter().flat_map(|s| s.mesh.vertices().iter()).fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), v| (lo.min(*v), hi.max(*v)),
    )
}

/// Peak resident memory of this process (Linux `VmHWM`), for the report.
fn peak_memory() -> String {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .map(|l| l.trim_start_matches("VmHWM:").trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

fn check(path: &Path) -> Result<()> {
    let field = MappedField::open(path)?;
    let view = field.view();
    let archived = view.archived();
    let stats = view.stats();
    println!(
        "{}: valid wall-sdf field, format {}, cell {} m, band {} m, origin {:?}, grid {:?} \
         nodes, {} of {} blocks stored ({:.1} MiB)",
        path.display(),
        archived.format_version.to_native(),
        archived.cell_size.to_native(),
        archived.band.to_native(),
        archived.origin.map(|v| v.to_native()),
        stats.grid_nodes,
        stats.stored_blocks,
        stats.total_blocks,
        stats.bytes as f64 / 1048576.0
    );
    let provenance = &archived.provenance;
    println!(
        "baked by wall-sdf {} with sign {}",
        provenance.baker_version.as_str(),
        provenance.sign_mode.as_str()
    );
    for source in provenance.sources.iter() {
        let mesh = Path::new(source.path.as_str());
        let state = match std::fs::read(mesh) {
            Ok(bytes) if format!("{:016x}", checksum64(&bytes)) == source.content_hash.as_str() => {
                "unchanged".to_string()
            }
            Ok(_) => "CHANGED since the bake: re-bake this field".to_string(),
            Err(e) => format!("not readable from here ({e})"),
        };
        println!(
            "  source {} ({} triangles, scale {:?}, rotation {:?}, translation {:?}): {state}",
            source.path.as_str(),
            source.triangle_count.to_native(),
            source.scale.map(|v| v.to_native()),
            source.rotation.map(|v| v.to_native()),
            source.translation.map(|v| v.to_native()),
        );
    }
    Ok(())
}

/// `--table DIR`: prints the bake table of docs/notes/wall-sdf.md for cells 10, 5 and 2.5 mm.
fn table(dir: &Path, args: &Args) -> Result<()> {
    print!(
        "{}",
        table_markdown(dir, &[0.01, 0.005, 0.0025], args.samples)?
    );
    Ok(())
}

/// The bake table as markdown: every `.obj` in `dir` (but the gargoyle, whose licence is
/// unknown) scaled to 1 m, baked at each of `cells` (m) with a band of 4 cells; errors against
/// the exact distance on `samples` random band points; lookups on 2 threads. Shared by
/// `bake --table` and `cargo xtask bench` (its `bake` part).
pub fn table_markdown(dir: &Path, cells: &[f32], samples: usize) -> Result<String> {
    let mut out = String::new();
    let mut meshes: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("listing {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "obj"))
        .filter(|p| p.file_name().is_none_or(|n| n != "gargoyle.obj"))
        .collect();
    meshes.sort();
    out.push_str(
        "| mesh | triangles | cell (mm) | band (mm) | bake (s) | stored blocks | stored nodes \
         | MiB | lookups/s (2 thr) | max err (mm) | RMS err (mm) | normal RMS / p95 (°) | sign err |\n",
    );
    out.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .context("building a 2-thread pool")?;
    for mesh in meshes {
        let raw = MeshSource::load(&mesh, MeshTransform::default())?;
        let (lo, hi) = raw_bounds(std::slice::from_ref(&raw));
        let transform = MeshTransform {
            scale: Vec3::splat((1.0 / (hi - lo).max_element()) as f32),
            ..Default::default()
        };
        let source = MeshSource { transform, ..raw };
        let exact = MeshSdf::new(std::slice::from_ref(&source), SignMode::WindingNumber)?;
        for &cell in cells {
            let band = 4.0 * cell;
            let t = Instant::now();
            let field = exact.bake(&FieldParams::new(cell, band), &|_, _| {})?;
            let bake_s = t.elapsed().as_secs_f64();
            let stats = field.stats();
            let points = exact.band_samples(samples, band, 7);
            let errors = measure_error(&field, &exact, &points, cell);
            // Lookups: distance + normal at the band points, 2 threads, best of 5 passes.
            let mut best = f64::INFINITY;
            let repeats = 20;
            for _ in 0..5 {
                let t = Instant::now();
                let sum: f32 = pool.install(|| {
                    points
                        .par_iter()
                        .map(|&p| {
                            let mut acc = 0.0;
                            for k in 0..repeats {
                                let (d, n) =
                                    field.distance_and_normal(p + Vec3::splat(k as f32 * 1e-5));
                                acc += d + n.x;
                            }
                            acc
                        })
                        .sum()
                });
                std::hint::black_box(sum);
                best = best.min(t.elapsed().as_secs_f64());
            }
            let lookups = (points.len() * repeats) as f64 / best;
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {bake_s:.2} | {} | {} | {:.1} | {:.2e} | {:.3} | {:.4} | {:.1} / {:.1} | {} |",
                mesh.file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
                exact.triangle_count(),
                cell * 1e3,
                band * 1e3,
                stats.stored_blocks,
                stats.stored_nodes,
                stats.bytes as f64 / 1048576.0,
                lookups,
                errors.max_distance_error * 1e3,
                errors.rms_distance_error * 1e3,
                errors.rms_normal_angle.to_degrees(),
                errors.p95_normal_angle.to_degrees(),
                errors.sign_errors,
            );
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn args(line: &[&str]) -> Args {
        Cli::try_parse_from(std::iter::once("bake").chain(line.iter().copied()))
            .expect("valid command line")
            .args
    }

    fn bunny() -> String {
        concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/meshes/bunny.obj").to_string()
    }

    #[test]
    fn parses_transforms() {
        assert_eq!(parse_vec3("1,-2,3.5"), Ok(Vec3::new(1.0, -2.0, 3.5)));
        assert_eq!(parse_vec3_or_scalar("2"), Ok(Vec3::splat(2.0)));
        assert!(parse_vec3("1,2").unwrap_err().contains("x,y,z"));
        let q = parse_rotation("0,1,0,90").expect("rotation");
        assert!((q * Vec3::X - Vec3::NEG_Z).length() < 1e-6);
        assert!(parse_rotation("0,0,0,90").unwrap_err().contains("zero"));
        assert!(
            parse_rotation("a,0,0,1")
                .unwrap_err()
                .contains("not a number")
        );
    }

    #[test]
    fn bakes_checks_and_rejects_a_corrupted_field() {
        let dir = std::env::temp_dir().join(format!("xtask-bake-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let out = dir.join("bunny.sdf");
        let out_text = out.display().to_string();
        let bunny = bunny();
        run(args(&[
            &bunny,
            "--fit",
            "0.3",
            "--cell",
            "0.01",
            "--band",
            "0.03",
            "--rotate",
            "1,0,0,-90",
            "--translate",
            "1,2,3",
            "--samples",
            "500",
            "-o",
            &out_text,
        ]))
        .expect("bake");
        check(&out).expect("a fresh field checks");
        let field = wall_sdf::BakedField::read(&out).expect("readable");
        let source = &field.data().provenance.sources[0];
        assert_eq!(source.translation, [1.0, 2.0, 3.0]);
        assert!(
            (source.scale[0] - 0.3 / 9.907).abs() < 1e-6,
            "{:?}",
            source.scale
        );

        let mut bytes = std::fs::read(&out).expect("read");
        let middle = bytes.len() / 2;
        bytes[middle] ^= 0x10;
        std::fs::write(&out, &bytes).expect("write");
        let e = check(&out).expect_err("corrupted").to_string();
        assert!(e.contains("bunny.sdf") && e.contains("corrupted"), "{e}");
        std::fs::remove_dir_all(&dir).expect("clean up");
    }

    #[test]
    fn bad_arguments_are_clear_errors() {
        let e = run(args(&["no-such-mesh.obj", "-o", "x.sdf"])).expect_err("missing");
        assert!(e.to_string().contains("no-such-mesh.obj"), "{e}");
        let bunny = bunny();
        let e = run(args(&[&bunny, "--cell", "0", "-o", "x.sdf"])).expect_err("cell");
        assert!(e.to_string().contains("cell_size"), "{e}");
        let e = run(args(&[&bunny])).expect_err("no output");
        assert!(e.to_string().contains("-o"), "{e}");
        let e = run(args(&[])).expect_err("nothing to do");
        assert!(e.to_string().contains("MESH.obj"), "{e}");
    }
}
