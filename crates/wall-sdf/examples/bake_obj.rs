//! Bakes an OBJ scaled so its largest extent is 1 m and prints size, time and error.
//!
//! `cargo run -p wall-sdf --features bake --example bake_obj -- MESH.obj [CELL] [BAND] [SIGN]`
//! with SIGN one of `winding` (default), `pseudo`.

use std::path::Path;
use std::time::Instant;

use glam::Vec3;
use wall_sdf::{FieldParams, MeshSdf, MeshSource, MeshTransform, Sdf, SignMode, measure_error};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args
        .first()
        .ok_or("usage: bake_obj MESH.obj [CELL] [BAND] [winding|pseudo]")?;
    let cell: f32 = args.get(1).map_or(Ok(0.005), |s| s.parse())?;
    let band: f32 = args.get(2).map_or(Ok(0.02), |s| s.parse())?;
    let sign = match args.get(3).map(String::as_str) {
        Some("pseudo") => SignMode::PseudoNormal,
        _ => SignMode::WindingNumber,
    };
    let t0 = Instant::now();
    let raw = MeshSource::load(Path::new(path), MeshTransform::default())?;
    let (lo, hi) = raw.mesh.vertices().iter().fold(
        (
            glam::DVec3::splat(f64::INFINITY),
            glam::DVec3::splat(f64::NEG_INFINITY),
        ),
        |(lo, hi), v| (lo.min(*v), hi.max(*v)),
    );
    let scale = 1.0 / (hi - lo).max_element() as f32;
    let source = MeshSource {
        transform: MeshTransform {
            scale: Vec3::splat(scale),
            ..Default::default()
        },
        ..raw
    };
    let load = t0.elapsed();
    let t1 = Instant::now();
    let exact = MeshSdf::new(std::slice::from_ref(&source), sign)?;
    let prepare = t1.elapsed();
    let t2 = Instant::now();
    let field = exact.bake(&FieldParams::new(cell, band), &|_, _| {})?;
    let bake = t2.elapsed();
    let stats = field.stats();
    let points = exact.band_samples(20_000, band, 1);
    let errors = measure_error(&field, &exact, &points, cell);
    let fluid: Vec<Vec3> = points
        .iter()
        .copied()
        .filter(|&p| exact.distance(p) > 0.0)
        .collect();
    let fluid_errors = measure_error(&field, &exact, &fluid, cell);
    println!("  fluid side only: {fluid_errors:?}");
    // Normal alternatives, fluid side, |φ| ≥ one cell: central differences of the baked
    // distance with step = one cell, and trilinear interpolation of exact node normals
    // (what storing a gradient per node would give).
    let data = field.data();
    let origin = Vec3::from_array(data.origin);
    let mut angles = [Vec::new(), Vec::new(), Vec::new()];
    for &p in &fluid {
        let (e, m) = exact.distance_and_normal(p);
        if e < cell {
            continue;
        }
        angles[0].push(field.normal(p).angle_between(m));
        angles[1].push(wall_sdf::finite_difference_normal(&field, p, cell).angle_between(m));
        let local = (p - origin) / cell;
        let base = local.floor();
        let f = local - base;
        let mut n = Vec3::ZERO;
        for corner in 0..8 {
            let o = Vec3::new(
                (corner & 1) as f32,
                ((corner >> 1) & 1) as f32,
                ((corner >> 2) & 1) as f32,
            );
            let w = (o * f + (Vec3::ONE - o) * (Vec3::ONE - f)).element_product();
            n += w * exact.normal(origin + (base + o) * cell);
        }
        angles[2].push(n.normalize_or_zero().angle_between(m));
    }
    // Distance interpolation alternative: tricubic Catmull-Rom over the 4³ exact nodes
    // around each point (what a tricubic lookup of the same grid would return), vs trilinear.
    let catmull = |t: f32, v: [f32; 4]| {
        let (t2, t3) = (t * t, t * t * t);
        0.5 * ((2.0 * v[1])
            + (-v[0] + v[2]) * t
            + (2.0 * v[0] - 5.0 * v[1] + 4.0 * v[2] - v[3]) * t2
            + (-v[0] + 3.0 * v[1] - 3.0 * v[2] + v[3]) * t3)
    };
    let (mut sq_lin, mut sq_cub, mut max_lin, mut max_cub, mut count) =
        (0.0f64, 0.0f64, 0.0f32, 0.0f32, 0);
    for &p in points.iter().take(3000) {
        let e = exact.distance(p);
        let local = (p - origin) / cell;
        let base = local.floor();
        let f = local - base;
        let mut cube = [[[0f32; 4]; 4]; 4];
        for (k, plane) in cube.iter_mut().enumerate() {
            for (j, row) in plane.iter_mut().enumerate() {
                for (i, v) in row.iter_mut().enumerate() {
                    let node = base + Vec3::new(i as f32 - 1.0, j as f32 - 1.0, k as f32 - 1.0);
                    *v = exact.distance(origin + node * cell);
                }
            }
        }
        let along_x: Vec<[f32; 4]> = (0..4)
            .map(|k| [0, 1, 2, 3].map(|j| catmull(f.x, cube[k][j])))
            .collect();
        let along_y: [f32; 4] = [0, 1, 2, 3].map(|k| catmull(f.y, along_x[k]));
        let cubic = catmull(f.z, along_y);
        let linear = field.distance(p);
        sq_lin += ((linear - e) as f64).powi(2);
        sq_cub += ((cubic - e) as f64).powi(2);
        max_lin = max_lin.max((linear - e).abs());
        max_cub = max_cub.max((cubic - e).abs());
        count += 1;
    }
    println!(
        "  distance on {count} band points: trilinear RMS {:.3e} max {:.3e}; tricubic \
         Catmull-Rom RMS {:.3e} max {:.3e} (m)",
        (sq_lin / count as f64).sqrt(),
        max_lin,
        (sq_cub / count as f64).sqrt(),
        max_cub
    );
    for (name, a) in [
        "trilinear gradient",
        "central difference, step h",
        "interpolated node normals",
    ]
    .iter()
    .zip(&mut angles)
    {
        a.sort_by(f32::total_cmp);
        let rms = (a.iter().map(|x| x * x).sum::<f32>() / a.len() as f32).sqrt();
        println!(
            "  {name}: RMS {:.2}°, p95 {:.2}°",
            rms.to_degrees(),
            a[a.len() * 95 / 100].to_degrees()
        );
    }
    println!(
        "{path}: {} triangles, cell {cell} m, band {band} m, sign {sign:?}\n  load {:.2} s, \
         prepare {:.2} s, bake {:.2} s\n  {stats:?}\n  {errors:?}",
        exact.triangle_count(),
        load.as_secs_f64(),
        prepare.as_secs_f64(),
        bake.as_secs_f64(),
    );
    Ok(())
}
