//! The validation scenes built in code with `sph-solver`'s API, and their runners: the dam break
//! of Martin & Moyce (front and residual height over time), the hydrostatic tank (pressure against
//! depth, density against wall distance) and fluid sliding down a 30° slope (wall-normal velocity
//! noise, front speed). Shared by `cargo xtask validate`/`bench` and `tests/tests/validation_*.rs`
//! (included by path), so it uses `std` and `sph-solver` only.

use std::time::Instant;

use sph_solver::{
    BoundaryMethod, FluidBlock, Scene, Simulation, SolverError, SolverMethod, Wall, WallDensity,
    WeightTabulation,
};

use crate::validate_data::{self, Experiment, Measure};

/// Standard gravity used by every validation scene, m/s².
pub const GRAVITY: f64 = 9.81;

/// [`model_name`] with ", mirrored density" for `boundary.wall_density = "mirrored"`.
#[must_use]
pub fn wall_model_name(
    method: BoundaryMethod,
    weights: WeightTabulation,
    density: WallDensity,
) -> String {
    let name = model_name(method, weights);
    match (method, density) {
        (BoundaryMethod::WallWeights, WallDensity::Mirrored) => {
            format!("{}, mirrored density)", name.trim_end_matches(')'))
        }
        _ => name.to_string(),
    }
}

/// A short name for a boundary configuration.
#[must_use]
pub fn model_name(method: BoundaryMethod, weights: WeightTabulation) -> &'static str {
    match (method, weights) {
        (BoundaryMethod::WallWeights, WeightTabulation::Lattice) => "wall-weights (lattice)",
        (BoundaryMethod::WallWeights, WeightTabulation::Continuous) => "wall-weights (continuous)",
        (BoundaryMethod::WallWeights, WeightTabulation::AlignedLattice) => {
            "wall-weights (aligned lattice)"
        }
        (BoundaryMethod::Particles, _) => "boundary particles",
    }
}

/// A dam break: a column `column_width` (a) wide and 2a high (n² = 2) at the back wall x = 0 of a
/// tank, collapsing along +x. The tank is a 3-D box `depth_ratio`·a deep (z), closed by walls on
/// every side, `tank_length_ratio`·a long and 3a high: a *slab* of the experiment's 2-D channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DamBreakCase {
    /// Column width a, m (Martin & Moyce: 2.25 in = 0.05715 m).
    pub column_width: f32,
    /// Particles across the column width, a/Δx.
    pub resolution: u32,
    /// Tank depth (z) in units of a.
    pub depth_ratio: f32,
    /// Tank length (x) in units of a.
    pub tank_length_ratio: f32,
    /// Boundary model.
    pub method: BoundaryMethod,
    /// Wall-weight table (`boundary.weights`; ignored for boundary particles).
    pub weights: WeightTabulation,
    /// The wall weights' density term (`boundary.wall_density`).
    pub wall_density: WallDensity,
    /// Pressure solver (`solver.method`).
    pub solver: SolverMethod,
    /// Support radius over spacing, r_e/Δx (`fluid.support_ratio`).
    pub support_ratio: f32,
    /// Dynamic viscosity μ, Pa·s.
    pub viscosity: f32,
    /// Monaghan's artificial viscosity α (0: off).
    pub artificial_viscosity: f32,
    /// Whether the artificial viscosity also acts against the walls
    /// (`boundary.artificial_viscosity`; None: the model's default, off for wall weights and
    /// on for boundary particles; false: free-slip walls apart from μ).
    pub wall_artificial_viscosity: Option<bool>,
    /// Run until this normalised time T = t√(2g/a).
    pub end_normalised_time: f64,
    /// Sample the front every this much normalised time.
    pub sample_normalised_time: f64,
}

impl DamBreakCase {
    /// The validation default: a = 2.25 in, depth a/2, tank 8a long, water's viscosity, T ≤ 3.4.
    #[must_use]
    pub fn martin_moyce(resolution: u32, method: BoundaryMethod) -> Self {
        DamBreakCase {
            column_width: 0.05715,
            resolution,
            depth_ratio: 0.5,
            tank_length_ratio: 8.0,
            method,
            weights: WeightTabulation::Lattice,
            wall_density: WallDensity::Paper,
            solver: SolverMethod::Wcsph,
            support_ratio: 2.0,
            viscosity: 0.001,
            artificial_viscosity: 0.05,
            wall_artificial_viscosity: None,
            end_normalised_time: 3.4,
            sample_normalised_time: 0.05,
        }
    }

    /// Particle spacing Δx = a / resolution, m.
    #[must_use]
    pub fn spacing(&self) -> f32 {
        self.column_width / self.resolution as f32
    }

    /// The scene.
    #[must_use]
    pub fn scene(&self) -> Scene {
        let a = self.column_width;
        let dx = self.spacing();
        // The depth holds a whole number of particle layers (at least 2).
        let layers = ((self.depth_ratio * a / dx).round() as u32).max(2);
        let depth = layers as f32 * dx;
        let mut scene = Scene::default();
        scene.fluid.spacing = dx;
        scene.fluid.support_ratio = self.support_ratio;
        scene.fluid.viscosity = self.viscosity;
        scene.fluid.artificial_viscosity = self.artificial_viscosity;
        scene.fluid.gravity = [0.0, -GRAVITY as f32, 0.0];
        scene.boundary.method = self.method;
        scene.boundary.weights = self.weights;
        scene.boundary.wall_density = self.wall_density;
        scene.boundary.artificial_viscosity = self.wall_artificial_viscosity;
        scene.solver.method = self.solver;
        scene.time.end = self.end_time();
        scene
            .fluid_blocks
            .push(FluidBlock::new([0.0; 3], [a, 2.0 * a, depth]));
        scene.walls.push(Wall::cuboid(
            [0.0; 3],
            [self.tank_length_ratio * a, 3.0 * a, depth],
            true,
        ));
        scene
    }

    /// Dimensional end time, s.
    #[must_use]
    pub fn end_time(&self) -> f64 {
        self.end_normalised_time / (2.0 * GRAVITY / f64::from(self.column_width)).sqrt()
    }
}

/// A dam break's measured curves and cost.
#[derive(Clone, Debug)]
pub struct DamBreakRun {
    /// Fluid particles.
    pub particles: usize,
    /// Boundary particles (0 for wall weights).
    pub boundary_particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// Wall-clock seconds spent stepping (measurements excluded).
    pub wall_seconds: f64,
    /// Simulated seconds.
    pub simulated_seconds: f64,
    /// Surge front (T = t√(2g/a), Z = z/a).
    pub front: Vec<[f64; 2]>,
    /// Residual height at the back wall (τ = t√(g/a), H = η/(2a)).
    pub height: Vec<[f64; 2]>,
    /// Largest compression (ρ − ρ0)/ρ0 seen in any step.
    pub max_density_error: f32,
}

impl DamBreakRun {
    /// Wall-clock seconds per simulated second.
    #[must_use]
    pub fn cost(&self) -> f64 {
        self.wall_seconds / self.simulated_seconds.max(1e-12)
    }

    /// Front (or height) errors against an experiment of the matching measure.
    #[must_use]
    pub fn compare(&self, experiment: &Experiment) -> Option<validate_data::Comparison> {
        let curve = match experiment.measure {
            Measure::Front => &self.front,
            Measure::Height => &self.height,
        };
        validate_data::compare(curve, &experiment.points)
    }
}

/// Runs a dam break, sampling the front and residual height.
///
/// # Errors
/// The solver's errors (invalid scene, non-finite state, collapsed time step).
pub fn run_dam_break(case: &DamBreakCase) -> Result<DamBreakRun, SolverError> {
    let scene = case.scene();
    let mut sim = Simulation::new(&scene)?;
    let a = f64::from(case.column_width);
    let dx = case.spacing();
    let link = sim.parameters().support_radius;
    let t_scale = (2.0 * GRAVITY / a).sqrt();
    let tau_scale = (GRAVITY / a).sqrt();
    let mut front = Vec::new();
    let mut height = Vec::new();
    let mut wall_seconds = 0.0;
    let mut max_density_error: f32 = 0.0;
    let mut buffer = Vec::new();
    let mut record = |sim: &Simulation, front: &mut Vec<[f64; 2]>, height: &mut Vec<[f64; 2]>| {
        buffer.clear();
        buffer.extend(sim.positions().iter().map(|p| p.to_array()));
        let m = validate_data::dam_break_measures(&buffer, dx, link, 0.0, 0.0);
        let t = sim.time();
        front.push([t * t_scale, m.front / a]);
        height.push([t * tau_scale, m.height / (2.0 * a)]);
    };
    record(&sim, &mut front, &mut height);
    let samples = (case.end_normalised_time / case.sample_normalised_time).round() as u32;
    for k in 1..=samples {
        let target = f64::from(k) * case.sample_normalised_time / t_scale;
        let start = Instant::now();
        // Plain steps (not `advance_to`) so that every step's density error is seen; the
        // sample is taken at the time actually reached, at most one step past the target.
        while sim.time() < target {
            let stats = sim.step()?;
            max_density_error = max_density_error.max(stats.max_density_error);
        }
        wall_seconds += start.elapsed().as_secs_f64();
        record(&sim, &mut front, &mut height);
    }
    Ok(DamBreakRun {
        particles: sim.particle_count(),
        boundary_particles: sim.boundary_particle_count(),
        steps: sim.step_count(),
        wall_seconds,
        simulated_seconds: sim.time(),
        front,
        height,
        max_density_error,
    })
}

/// A tank of fluid at rest: `width` × `fill` × `width` of fluid in a `width` × 1.5 `fill` ×
/// `width` tank, settled for `settle_time` with a damping viscosity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HydrostaticCase {
    /// Particle spacing Δx, m.
    pub spacing: f32,
    /// Tank width (x and z), m.
    pub width: f32,
    /// Fluid depth, m.
    pub fill: f32,
    /// Boundary model.
    pub method: BoundaryMethod,
    /// Wall-weight table (ignored for boundary particles).
    pub weights: WeightTabulation,
    /// The wall weights' density term (`boundary.wall_density`).
    pub wall_density: WallDensity,
    /// Pressure solver.
    pub solver: SolverMethod,
    /// Dynamic viscosity, Pa·s: a large value damps the start-up waves.
    pub viscosity: f32,
    /// Monaghan's artificial viscosity α (0: off).
    pub artificial_viscosity: f32,
    /// Simulated settling time before measuring, s.
    pub settle_time: f64,
}

/// Pressure and density profiles of a settled tank.
#[derive(Clone, Debug)]
pub struct HydrostaticResult {
    /// Fluid particles.
    pub particles: usize,
    /// Free-surface height from volume conservation, N Δx³ / width², m.
    pub surface: f64,
    /// (depth below the surface, m; mean pressure, Pa; ρ0 g depth, Pa) per layer of Δx, for
    /// particles at least one support radius from the side walls.
    pub pressure_profile: Vec<[f64; 3]>,
    /// (wall distance, m; mean ρ/ρ0 − 1; particles) per Δx/2 bin of distance to the nearest wall,
    /// for particles at least one support radius below the free surface.
    pub density_profile: Vec<[f64; 3]>,
    /// Mean floor-layer pressure / (ρ0 g (surface − Δx/2)).
    pub floor_pressure_ratio: f64,
    /// RMS over layers deeper than one support radius of (p − ρ0 g depth) / (ρ0 g surface).
    pub pressure_rms_error: f64,
    /// Largest |ρ/ρ0 − 1| of the density profile's bins within one support radius of a wall.
    pub near_wall_density_error: f64,
    /// Largest particle speed at the end, m/s.
    pub max_speed: f64,
    /// Wall-clock seconds spent stepping.
    pub wall_seconds: f64,
}

/// Runs a hydrostatic tank and averages its profiles over the last 0.1 s (five snapshots).
///
/// # Errors
/// The solver's errors.
pub fn run_hydrostatic(case: &HydrostaticCase) -> Result<HydrostaticResult, SolverError> {
    let dx = case.spacing;
    let mut scene = Scene::default();
    scene.fluid.spacing = dx;
    scene.fluid.viscosity = case.viscosity;
    scene.fluid.artificial_viscosity = case.artificial_viscosity;
    scene.fluid.gravity = [0.0, -GRAVITY as f32, 0.0];
    scene.boundary.method = case.method;
    scene.boundary.weights = case.weights;
    scene.boundary.wall_density = case.wall_density;
    scene.solver.method = case.solver;
    scene.fluid_blocks.push(FluidBlock::new(
        [0.0; 3],
        [case.width, case.fill, case.width],
    ));
    scene.walls.push(Wall::cuboid(
        [0.0; 3],
        [case.width, 1.5 * case.fill, case.width],
        true,
    ));
    let mut sim = Simulation::new(&scene)?;
    let rho0 = f64::from(sim.parameters().rest_density);
    let support = f64::from(sim.parameters().support_radius);
    let n = sim.particle_count();
    let w = f64::from(case.width);
    let surface = n as f64 * f64::from(dx).powi(3) / (w * w);
    let layers = (surface / f64::from(dx)).ceil() as usize + 2;
    let bins = ((3.0 * support) / (0.5 * f64::from(dx))).ceil() as usize;
    let mut p_sum = vec![0.0; layers];
    let mut p_count = vec![0usize; layers];
    let mut rho_sum = vec![0.0; bins];
    let mut rho_count = vec![0usize; bins];
    let snapshots = 5;
    let start = Instant::now();
    let first = (case.settle_time - 0.1).max(0.0);
    let mut wall_seconds = 0.0;
    for s in 0..snapshots {
        let t = first + (case.settle_time - first) * f64::from(s) / f64::from(snapshots - 1);
        let step_start = Instant::now();
        sim.advance_to(t)?;
        wall_seconds += step_start.elapsed().as_secs_f64();
        // advance_to refreshes densities and pressures at the start of its last step.
        for (i, x) in sim.positions().iter().enumerate() {
            let xd = x.as_dvec3();
            let side = xd.x.min(w - xd.x).min(xd.z).min(w - xd.z);
            let depth = surface - xd.y;
            if side >= support && depth > 0.0 {
                let layer = (depth / f64::from(dx)) as usize;
                if layer < layers {
                    p_sum[layer] += f64::from(sim.pressures()[i]);
                    p_count[layer] += 1;
                }
            }
            let d = f64::from(sim.wall_distance(*x));
            if depth >= support && d >= 0.0 {
                let bin = (d / (0.5 * f64::from(dx))) as usize;
                if bin < bins {
                    rho_sum[bin] += f64::from(sim.densities()[i]) / rho0 - 1.0;
                    rho_count[bin] += 1;
                }
            }
        }
    }
    let _ = start;
    let g = GRAVITY;
    let pressure_profile: Vec<[f64; 3]> = (0..layers)
        .filter(|l| p_count[*l] > 0)
        .map(|l| {
            let mean_depth = (l as f64 + 0.5) * f64::from(dx);
            [
                mean_depth,
                p_sum[l] / p_count[l] as f64,
                rho0 * g * mean_depth,
            ]
        })
        .collect();
    let density_profile: Vec<[f64; 3]> = (0..bins)
        .filter(|b| rho_count[*b] > 0)
        .map(|b| {
            [
                (b as f64 + 0.5) * 0.5 * f64::from(dx),
                rho_sum[b] / rho_count[b] as f64,
                rho_count[b] as f64 / f64::from(snapshots),
            ]
        })
        .collect();
    // The floor layer: the deepest populated layer.
    let floor_pressure_ratio = pressure_profile
        .iter()
        .max_by(|a, b| a[0].total_cmp(&b[0]))
        .map_or(f64::NAN, |p| p[1] / p[2]);
    let deep: Vec<f64> = pressure_profile
        .iter()
        .filter(|p| p[0] >= support)
        .map(|p| (p[1] - p[2]) / (rho0 * g * surface))
        .collect();
    let pressure_rms_error =
        (deep.iter().map(|e| e * e).sum::<f64>() / deep.len().max(1) as f64).sqrt();
    let near_wall_density_error = density_profile
        .iter()
        .filter(|d| d[0] <= support)
        .fold(0.0f64, |m, d| m.max(d[1].abs()));
    let max_speed = sim
        .velocities()
        .iter()
        .fold(0.0f32, |m, v| m.max(v.length()));
    Ok(HydrostaticResult {
        particles: n,
        surface,
        pressure_profile,
        density_profile,
        floor_pressure_ratio,
        pressure_rms_error,
        near_wall_density_error,
        max_speed: f64::from(max_speed),
        wall_seconds,
    })
}

/// Fluid released on a 30° slope (y = y0 − tan 30° · x, normal (sin 30°, cos 30°, 0)) that ends
/// in a tank, as `scenes/slope.toml`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlopeCase {
    /// Particle spacing Δx, m.
    pub spacing: f32,
    /// Boundary model.
    pub method: BoundaryMethod,
    /// Dynamic viscosity μ, Pa·s.
    pub viscosity: f32,
    /// Simulated time, s.
    pub end_time: f64,
}

/// What a slope run measured.
#[derive(Clone, Debug)]
pub struct SlopeResult {
    /// Fluid particles.
    pub particles: usize,
    /// RMS of the wall-normal velocity v·n over particles within one support radius of the slope
    /// (and above the tank floor), over the samples after [`SLOPE_SETTLE`], m/s.
    pub normal_velocity_rms: f64,
    /// RMS of the along-slope speed of the same particles, m/s (for scale).
    pub tangential_speed_rms: f64,
    /// (t, s) of the bulk's furthest point along the slope, m, measured from the slope's top.
    pub front: Vec<[f64; 2]>,
    /// Least-squares acceleration of the front along the slope over the sampled window, m/s²
    /// (frictionless sliding: g sin 30° = 4.905 m/s²).
    pub front_acceleration: f64,
    /// Mean front speed over the window, m/s.
    pub front_speed: f64,
    /// Wall-clock seconds spent stepping.
    pub wall_seconds: f64,
}

/// Start-up time excluded from the slope's measures, s: the block is cut from a lattice by the
/// inclined plane, so its particles start at arbitrary distances from the wall and the first
/// steps push them to the wall's rest distance; the flow measures start after that transient.
pub const SLOPE_SETTLE: f64 = 0.1;

/// Runs the slope case, sampling every 10 ms.
///
/// # Errors
/// The solver's errors.
pub fn run_slope(case: &SlopeCase) -> Result<SlopeResult, SolverError> {
    let angle = 30f32.to_radians();
    // Plain arrays (no glam in this file's dependencies): n, the down-slope tangent, a point.
    let normal = [angle.sin(), angle.cos(), 0.0];
    let down_slope = [angle.cos(), -angle.sin(), 0.0];
    let top = [0.0, 0.6, 0.0];
    let along = |x: [f32; 3], axis: [f32; 3]| {
        (x[0] - top[0]) * axis[0] + (x[1] - top[1]) * axis[1] + (x[2] - top[2]) * axis[2]
    };
    let depth = 0.2;
    let mut scene = Scene::default();
    scene.fluid.spacing = case.spacing;
    scene.fluid.viscosity = case.viscosity;
    scene.fluid.gravity = [0.0, -GRAVITY as f32, 0.0];
    scene.boundary.method = case.method;
    scene
        .fluid_blocks
        .push(FluidBlock::new([0.02, 0.5, 0.0], [0.26, 0.74, depth]));
    scene.walls.push(Wall::plane(top, normal));
    scene
        .walls
        .push(Wall::cuboid([0.0; 3], [1.6, 1.0, depth], true));
    let mut sim = Simulation::new(&scene)?;
    let support = sim.parameters().support_radius;
    let dt_sample = 0.01;
    let samples = (case.end_time / dt_sample).round() as u32;
    let mut vn2 = 0.0;
    let mut vt2 = 0.0;
    let mut count = 0usize;
    let mut front = Vec::new();
    let mut wall_seconds = 0.0;
    let mut buffer = Vec::new();
    // The slope meets the floor at x = 0.6 / tan 30°; stay a support radius clear of that corner
    // and of the tank's side walls.
    let x_end = 0.6 / angle.tan() - 2.0 * support;
    for k in 1..=samples {
        let start = Instant::now();
        sim.advance_to(f64::from(k) * dt_sample)?;
        wall_seconds += start.elapsed().as_secs_f64();
        buffer.clear();
        buffer.extend(sim.positions().iter().map(|p| p.to_array()));
        let bulk = validate_data::bulk_membership(&buffer, support);
        let mut s_max = f32::NEG_INFINITY;
        for (i, x) in buffer.iter().enumerate() {
            let d = along(*x, normal);
            if bulk[i] {
                s_max = s_max.max(along(*x, down_slope));
            }
            let side = x[2].min(depth - x[2]);
            if sim.time() >= SLOPE_SETTLE && d < support && x[0] < x_end && side >= support {
                let v = sim.velocities()[i].to_array();
                let vn = v[0] * normal[0] + v[1] * normal[1];
                let vt = v[0] * down_slope[0] + v[1] * down_slope[1];
                vn2 += f64::from(vn).powi(2);
                vt2 += f64::from(vt).powi(2);
                count += 1;
            }
        }
        front.push([sim.time(), f64::from(s_max)]);
    }
    // Acceleration from a quadratic s = s0 + v0 t + ½ a t² fit through the front while it is on
    // the slope: fit (t, ds/dt) with centred differences instead, linear in t.
    let on_slope: Vec<[f64; 2]> = front
        .iter()
        .copied()
        .filter(|p| p[0] >= SLOPE_SETTLE && p[1] < f64::from(x_end / angle.cos()))
        .collect();
    let speeds: Vec<[f64; 2]> = on_slope
        .windows(3)
        .map(|w| [w[1][0], (w[2][1] - w[0][1]) / (w[2][0] - w[0][0])])
        .collect();
    let front_acceleration = validate_data::linear_fit(&speeds).map_or(f64::NAN, |(a, _)| a);
    let front_speed = if on_slope.len() >= 2 {
        let (a, b) = (on_slope[0], on_slope[on_slope.len() - 1]);
        (b[1] - a[1]) / (b[0] - a[0])
    } else {
        f64::NAN
    };
    let c = count.max(1) as f64;
    Ok(SlopeResult {
        particles: sim.particle_count(),
        normal_velocity_rms: (vn2 / c).sqrt(),
        tangential_speed_rms: (vt2 / c).sqrt(),
        front,
        front_acceleration,
        front_speed,
        wall_seconds,
    })
}
