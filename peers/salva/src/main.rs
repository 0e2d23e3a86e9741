//! The salva3d peer of `cargo xtask bench`: a box of fluid collapsing in a box tank, simulated by
//! salva3d 0.11 (DFSPH pressure solver, Akinci 2012 boundary particles, artificial viscosity),
//! measured with the same surge-front definition as `cargo xtask validate`.

use std::time::Instant;

use nalgebra::Vector3;
use salva3d::LiquidWorld;
use salva3d::object::interaction_groups::InteractionGroups;
use salva3d::object::{Boundary, Fluid};
use salva3d::solver::{ArtificialViscosity, DFSPHSolver};

#[allow(dead_code)]
#[path = "../../../xtask/src/validate_data.rs"]
mod validate_data;

struct Args {
    spacing: f32,
    fluid: [f32; 6],
    tank: [f32; 6],
    end: f64,
    frame_dt: f32,
    sample_dt: f64,
    viscosity: f32,
    layers: u32,
}

fn parse_box(text: &str, key: &str) -> Result<[f32; 6], String> {
    let values: Vec<f32> = text
        .split(',')
        .map(|v| v.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{key} {text:?}: {e} (expected x0,y0,z0,x1,y1,z1 in metres)"))?;
    let b: [f32; 6] = values
        .try_into()
        .map_err(|_| format!("{key} {text:?}: expected six numbers x0,y0,z0,x1,y1,z1"))?;
    if (0..3).any(|a| b[a + 3] <= b[a]) {
        return Err(format!(
            "{key} {text:?}: the max corner must exceed the min corner"
        ));
    }
    Ok(b)
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        spacing: 0.035,
        fluid: [0.0, 0.0, 0.25, 1.0, 1.0, 1.25],
        tank: [0.0, 0.0, 0.0, 4.0, 3.0, 1.5],
        end: 1.0,
        frame_dt: 0.004,
        sample_dt: 0.02,
        viscosity: 0.1,
        layers: 1,
    };
    let mut it = std::env::args().skip(1);
    while let Some(key) = it.next() {
        let value = it.next().ok_or_else(|| format!("{key} needs a value"))?;
        let number = |v: &str| {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x > 0.0)
                .ok_or_else(|| format!("{key} {v:?}: expected a positive number"))
        };
        match key.as_str() {
            "--spacing" => args.spacing = number(&value)? as f32,
            "--fluid" => args.fluid = parse_box(&value, &key)?,
            "--tank" => args.tank = parse_box(&value, &key)?,
            "--end" => args.end = number(&value)?,
            "--frame-dt" => args.frame_dt = number(&value)? as f32,
            "--sample-dt" => args.sample_dt = number(&value)?,
            "--viscosity" => args.viscosity = number(&value)? as f32,
            "--layers" => args.layers = number(&value)? as u32,
            _ => {
                return Err(format!(
                    "unknown option {key}; options: --spacing --fluid --tank --end --frame-dt \
                     --sample-dt --viscosity --layers"
                ));
            }
        }
    }
    Ok(args)
}

/// Lattice points origin + k·Δx outside the tank's inner box and within `layers`·Δx of it.
fn boundary_points(
    tank: [f32; 6],
    origin: [f32; 3],
    spacing: f32,
    layers: u32,
) -> Vec<Vector3<f32>> {
    let depth = layers as f32 * spacing;
    let mut first = [0i32; 3];
    let mut last = [0i32; 3];
    for a in 0..3 {
        first[a] = ((tank[a] - depth - origin[a]) / spacing).floor() as i32;
        last[a] = ((tank[a + 3] + depth - origin[a]) / spacing).ceil() as i32;
    }
    let mut out = Vec::new();
    for i in first[0]..=last[0] {
        for j in first[1]..=last[1] {
            for k in first[2]..=last[2] {
                let p = [
                    origin[0] + i as f32 * spacing,
                    origin[1] + j as f32 * spacing,
                    origin[2] + k as f32 * spacing,
                ];
                let mut outside2 = 0.0f32;
                for a in 0..3 {
                    let d = (tank[a] - p[a]).max(p[a] - tank[a + 3]).max(0.0);
                    outside2 += d * d;
                }
                let outside = outside2.sqrt();
                if outside > 0.0 && outside <= depth + 1e-6 {
                    out.push(Vector3::new(p[0], p[1], p[2]));
                }
            }
        }
    }
    out
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("salva-peer: {e}");
            std::process::exit(2);
        }
    };
    let dx = args.spacing;
    let origin = [
        args.fluid[0] + 0.5 * dx,
        args.fluid[1] + 0.5 * dx,
        args.fluid[2] + 0.5 * dx,
    ];
    let mut fluid_points = Vec::new();
    let counts: Vec<usize> = (0..3)
        .map(|a| ((args.fluid[a + 3] - args.fluid[a]) / dx + 1e-4).floor() as usize)
        .collect();
    for i in 0..counts[0] {
        for j in 0..counts[1] {
            for k in 0..counts[2] {
                fluid_points.push(Vector3::new(
                    origin[0] + i as f32 * dx,
                    origin[1] + j as f32 * dx,
                    origin[2] + k as f32 * dx,
                ));
            }
        }
    }
    let boundary = boundary_points(args.tank, origin, dx, args.layers);
    let particle_radius = 0.5 * dx;
    // Kernel radius = particle_radius · smoothing_factor · 2 = 2 Δx, as wallsph's support radius.
    let mut world = LiquidWorld::new(
        DFSPHSolver::<salva3d::kernel::CubicSplineKernel>::new(),
        particle_radius,
        2.0,
        1.0,
    );
    let mut fluid = Fluid::new(
        fluid_points,
        particle_radius,
        1000.0,
        InteractionGroups::default(),
    );
    fluid
        .nonpressure_forces
        .push(Box::new(ArtificialViscosity::new(args.viscosity, 0.0)));
    let fluid_count = fluid.num_particles();
    let fluid_handle = world.add_fluid(fluid);
    let boundary_count = boundary.len();
    let _ = world.add_boundary(Boundary::new(boundary, InteractionGroups::default()));
    let gravity = Vector3::new(0.0, -9.81, 0.0);

    let measure = |world: &LiquidWorld, t: f64| {
        let positions: Vec<[f32; 3]> = world.fluids()[fluid_handle]
            .positions
            .iter()
            .map(|p| [p.x, p.y, p.z])
            .collect();
        let m =
            validate_data::dam_break_measures(&positions, dx, 2.0 * dx, args.tank[0], args.tank[1]);
        println!(
            "frame {t:.6} {:.6} {:.6} {} {}",
            m.front, m.height, m.bulk, m.total
        );
    };
    measure(&world, 0.0);
    let mut time = 0.0f64;
    let mut next_sample = args.sample_dt;
    let mut substeps = 0usize;
    let mut frames = 0usize;
    let mut stepping = 0.0f64;
    while time < args.end - 1e-9 {
        let dt = args.frame_dt.min((args.end - time) as f32);
        let start = Instant::now();
        world.step(dt, &gravity);
        stepping += start.elapsed().as_secs_f64();
        substeps += world.counters.nsubsteps;
        frames += 1;
        time += f64::from(dt);
        if time >= next_sample - 1e-9 {
            measure(&world, time);
            next_sample += args.sample_dt;
        }
    }
    println!(
        "summary fluid_particles {fluid_count} boundary_particles {boundary_count} simulated_s {time:.6} \
         wall_s {stepping:.4} frames {frames} substeps {substeps} threads {}",
        std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "all".to_string())
    );
}
