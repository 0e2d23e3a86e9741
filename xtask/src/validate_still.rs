//! Still-water tanks: fluid that starts at rest in a container must stay at rest. Three
//! containers (a box, the lower half of a hollow sphere, a cylindrical cup given as a mesh wall),
//! each filled from a lattice, run for 1 s (or 2 s) with water's viscosity, and measured against
//! these goals:
//!
//! - after 1 s, 99 % of the particles move slower than [`P99_SPEED_GOAL`] · √(g H) and every
//!   particle slower than [`MAX_SPEED_GOAL`] · √(g H), H the fluid depth;
//! - under WCSPH the per-particle pressure's RMS difference from ρ0 g depth is at most
//!   [`PRESSURE_RMS_GOAL`] · ρ0 g H (depth below the initial free surface);
//! - the density of particles within one support radius of a wall (and at least one below the
//!   free surface) is within [`WALL_DENSITY_GOAL`] of ρ0.
//!
//! Shared by `cargo xtask validate --only still-tanks` and `tests/tests/validation_still_tanks.rs`
//! (included by path), so it uses `std` and `sph-solver` only.

use std::path::{Path, PathBuf};
use std::time::Instant;

use sph_solver::{BoundaryMethod, FluidBlock, Scene, Simulation, SolverError, SolverMethod, Wall};

/// Gravity of every still-water tank, m/s².
pub const STILL_GRAVITY: f64 = 9.81;
/// At most this fraction of √(g H) for 99 % of the particles' speeds at 1 s.
pub const P99_SPEED_GOAL: f64 = 0.01;
/// At most this fraction of √(g H) for every particle's speed at 1 s.
pub const MAX_SPEED_GOAL: f64 = 0.03;
/// At most this RMS of (p − ρ0 g depth) / (ρ0 g H) over the particles, under WCSPH.
pub const PRESSURE_RMS_GOAL: f64 = 0.02;
/// At most this |ρ/ρ0 − 1| for every particle within one support radius of a wall (the 1 % the
/// hydrostatic tank's tests hold the near-wall density to).
pub const WALL_DENSITY_GOAL: f64 = 0.01;

/// Side of the cubic box tank and the sphere's and cup's bounding box, m.
const TANK: f32 = 0.3;
/// Fluid depth in the box and in the cup, m.
const FILL: f32 = 0.2;
/// Radius of the hollow sphere, m (centre at (0.15, 0.15, 0.15): its bottom is at y = 0).
const SPHERE_RADIUS: f32 = 0.15;
/// Radius of the cup, m (axis x = z = 0.15, floor y = 0, lid y = 0.3).
const CUP_RADIUS: f32 = 0.12;
/// Facets around the cup: the polygon's flats lie R (1 − cos(π/n)) ≈ 0.15 mm inside the circle.
const CUP_SEGMENTS: usize = 64;

/// The container of a still-water tank. Every container's lowest point is at y = 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Container {
    /// A 0.3 m cube (`Wall::cuboid`, `container = true`) holding 0.2 m of water.
    Box,
    /// A hollow sphere of radius 0.15 m (`Wall::sphere`, `container = true`), its lower half full:
    /// a block over the lower half of its bounding box, the particles outside the sphere removed
    /// by `Simulation::new`.
    HalfSphere,
    /// A closed cylinder of radius 0.12 m and height 0.3 m written as a watertight OBJ with
    /// outward normals (a `mesh` wall with `container = true`, baked on first use), holding
    /// 0.2 m of water.
    MeshCup,
}

impl Container {
    /// Every container, in table order.
    pub const ALL: [Container; 3] = [Container::Box, Container::HalfSphere, Container::MeshCup];

    /// A short name for tables.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Container::Box => "box",
            Container::HalfSphere => "half sphere",
            Container::MeshCup => "mesh cup",
        }
    }

    /// A file-name-safe key (plots).
    #[must_use]
    pub fn key(self) -> &'static str {
        match self {
            Container::Box => "box",
            Container::HalfSphere => "half_sphere",
            Container::MeshCup => "mesh_cup",
        }
    }
}

/// One still-water run: a container, a resolution, a boundary model and a solver, with the
/// scene's defaults otherwise (water's μ = 0.001 Pa·s, α = 0.05, c = 10 √(2 g H)).
#[derive(Clone, Copy, Debug)]
pub struct StillTankCase {
    /// The container.
    pub container: Container,
    /// Particle spacing Δx, m (CI: 0.02, validation: 0.01).
    pub spacing: f32,
    /// Boundary model (`boundary.method`).
    pub method: BoundaryMethod,
    /// Pressure solver (`solver.method`).
    pub solver: SolverMethod,
    /// Simulated time, s; the full measures are taken at every whole second up to it.
    pub end_time: f64,
    /// The speed percentiles are sampled every this many seconds.
    pub sample_interval: f64,
    /// Edits to the scene after it is built (e.g. another viscosity or wall table), or `None`.
    pub tweak: Option<fn(&mut Scene)>,
}

impl StillTankCase {
    /// A 1 s run sampled every 20 ms, without tweaks.
    #[must_use]
    pub fn new(
        container: Container,
        spacing: f32,
        method: BoundaryMethod,
        solver: SolverMethod,
    ) -> Self {
        StillTankCase {
            container,
            spacing,
            method,
            solver,
            end_time: 1.0,
            sample_interval: 0.02,
            tweak: None,
        }
    }

    /// The scene. The cup's OBJ is written to (and its field cached in) `mesh_dir`.
    ///
    /// # Errors
    /// [`SolverError::Wall`] when the cup's OBJ cannot be written.
    pub fn scene(&self, mesh_dir: &Path) -> Result<Scene, SolverError> {
        let mut scene = Scene::default();
        scene.fluid.spacing = self.spacing;
        scene.fluid.gravity = [0.0, -STILL_GRAVITY as f32, 0.0];
        scene.boundary.method = self.method;
        scene.solver.method = self.solver;
        scene.time.end = self.end_time;
        let c = 0.5 * TANK;
        match self.container {
            Container::Box => {
                scene
                    .fluid_blocks
                    .push(FluidBlock::new([0.0; 3], [TANK, FILL, TANK]));
                scene.walls.push(Wall::cuboid([0.0; 3], [TANK; 3], true));
            }
            Container::HalfSphere => {
                let r = SPHERE_RADIUS;
                scene.fluid_blocks.push(FluidBlock::new(
                    [c - r, 0.0, c - r],
                    [c + r, SPHERE_RADIUS, c + r],
                ));
                scene
                    .walls
                    .push(Wall::sphere([c, SPHERE_RADIUS, c], r, true));
            }
            Container::MeshCup => {
                let r = CUP_RADIUS;
                scene
                    .fluid_blocks
                    .push(FluidBlock::new([c - r, 0.0, c - r], [c + r, FILL, c + r]));
                let obj = write_cup_obj(mesh_dir).map_err(|e| SolverError::Wall {
                    index: 0,
                    what: "mesh cup".into(),
                    reason: format!("cannot write the cup's OBJ in {}: {e}", mesh_dir.display()),
                })?;
                // `Wall::default()` has scale 0 (serde fills 1 from TOML): set it.
                scene.walls.push(Wall {
                    mesh: Some(obj),
                    container: true,
                    scale: 1.0,
                    ..Wall::default()
                });
                scene.base_dir = mesh_dir.to_path_buf();
                scene.sdf_cache_dir = Some(mesh_dir.join(".sdf-cache"));
            }
        }
        if let Some(tweak) = self.tweak {
            tweak(&mut scene);
        }
        Ok(scene)
    }

    /// "wall-weights" or "particles" (the `boundary.method` key).
    #[must_use]
    pub fn model_key(&self) -> &'static str {
        match self.method {
            BoundaryMethod::WallWeights => "wall-weights",
            BoundaryMethod::Particles => "particles",
        }
    }

    /// "WCSPH" or "DFSPH".
    #[must_use]
    pub fn solver_name(&self) -> &'static str {
        match self.solver {
            SolverMethod::Wcsph => "WCSPH",
            SolverMethod::Dfsph => "DFSPH",
        }
    }

    /// "box, wall-weights, WCSPH, Δx = 0.02 m".
    #[must_use]
    pub fn label(&self) -> String {
        format!(
            "{}, {}, {}, Δx = {} m",
            self.container.name(),
            self.model_key(),
            self.solver_name(),
            self.spacing
        )
    }
}

/// The speeds at one sample time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedSample {
    /// Simulated time, s.
    pub time: f64,
    /// Median speed, m/s.
    pub p50: f64,
    /// 99th-percentile speed, m/s.
    pub p99: f64,
    /// Largest speed, m/s.
    pub max: f64,
    /// Kinetic energy, J.
    pub kinetic_energy: f64,
}

/// The full measures at one whole second.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StillMeasures {
    /// Simulated time, s.
    pub time: f64,
    /// 99th-percentile speed / √(g H).
    pub p99_speed_ratio: f64,
    /// Largest speed / √(g H).
    pub max_speed_ratio: f64,
    /// RMS over all particles of (p − ρ0 g max(depth, 0)) / (ρ0 g H).
    pub pressure_rms: f64,
    /// Largest |ρ/ρ0 − 1| of the particles closer than one support radius to a wall and at
    /// least one support radius below the free surface (whose density sum is short by
    /// construction).
    pub wall_density_error: f64,
    /// Mean |ρ/ρ0 − 1| of the same particles.
    pub wall_density_mean_error: f64,
    /// Kinetic energy, J.
    pub kinetic_energy: f64,
}

impl StillMeasures {
    /// 99 % of the particles slower than [`P99_SPEED_GOAL`] √(g H).
    #[must_use]
    pub fn p99_speed_ok(&self) -> bool {
        self.p99_speed_ratio <= P99_SPEED_GOAL
    }
    /// Every particle slower than [`MAX_SPEED_GOAL`] √(g H).
    #[must_use]
    pub fn max_speed_ok(&self) -> bool {
        self.max_speed_ratio <= MAX_SPEED_GOAL
    }
    /// The pressure RMS within [`PRESSURE_RMS_GOAL`] (the goal is asked of WCSPH only).
    #[must_use]
    pub fn pressure_ok(&self) -> bool {
        self.pressure_rms <= PRESSURE_RMS_GOAL
    }
    /// The near-wall density within [`WALL_DENSITY_GOAL`].
    #[must_use]
    pub fn wall_density_ok(&self) -> bool {
        self.wall_density_error <= WALL_DENSITY_GOAL
    }
}

/// What a still-water run measured.
#[derive(Clone, Debug)]
pub struct StillTankResult {
    /// Fluid particles (after the ones outside the container were removed).
    pub particles: usize,
    /// Boundary particles (0 for wall weights).
    pub boundary_particles: usize,
    /// Lattice particles removed because they started inside a wall.
    pub removed: usize,
    /// Fluid depth H, m: the free surface's height above the container's lowest point (y = 0).
    /// The free surface is the top of the fluid block's lattice layers (its highest layer +
    /// Δx/2, i.e. where the block was cut; below the block's top when its height is not a whole
    /// number of spacings, as the half sphere's 0.15 m at Δx = 2 cm).
    pub depth: f64,
    /// √(g H), m/s.
    pub wave_speed: f64,
    /// The speeds every `sample_interval`, from t = 0.
    pub samples: Vec<SpeedSample>,
    /// The full measures at 1 s, 2 s, … up to the end time.
    pub measures: Vec<StillMeasures>,
    /// Steps taken.
    pub steps: u64,
    /// Wall-clock seconds spent stepping (measurements excluded).
    pub wall_seconds: f64,
}

impl StillTankResult {
    /// The measures at `time` (a whole second the run reached), if taken.
    #[must_use]
    pub fn at(&self, time: f64) -> Option<&StillMeasures> {
        self.measures.iter().find(|m| (m.time - time).abs() < 1e-9)
    }
}

/// The folder the cup's OBJ is written to and its baked field cached in:
/// `<temp dir>/wallsph-still-tanks`. The OBJ's content does not depend on the case, so every
/// run shares the file and, per spacing, the cached field.
#[must_use]
pub fn default_mesh_dir() -> PathBuf {
    std::env::temp_dir().join("wallsph-still-tanks")
}

/// Runs a still-water tank, writing the cup's OBJ to [`default_mesh_dir`] when needed.
///
/// # Errors
/// The solver's errors (invalid scene, non-finite state, collapsed time step), and
/// [`SolverError::Wall`] when the cup's OBJ cannot be written.
pub fn run_still_tank(case: &StillTankCase) -> Result<StillTankResult, SolverError> {
    run_still_tank_in(case, &default_mesh_dir())
}

/// [`run_still_tank`] with the cup's OBJ and field cache in `mesh_dir`.
///
/// # Errors
/// As [`run_still_tank`].
pub fn run_still_tank_in(
    case: &StillTankCase,
    mesh_dir: &Path,
) -> Result<StillTankResult, SolverError> {
    let scene = case.scene(mesh_dir)?;
    let surface = lattice_top(&scene);
    let mut sim = Simulation::new(&scene)?;
    let depth = surface;
    let wave_speed = (STILL_GRAVITY * depth).sqrt();
    let mut samples = vec![speed_sample(&sim)];
    let mut measures = Vec::new();
    let mut wall_seconds = 0.0;
    let count = (case.end_time / case.sample_interval).round().max(1.0) as u32;
    for k in 1..=count {
        let target = (f64::from(k) * case.sample_interval).min(case.end_time);
        let start = Instant::now();
        sim.advance_to(target)?;
        wall_seconds += start.elapsed().as_secs_f64();
        samples.push(speed_sample(&sim));
        let whole = target.round();
        if whole >= 1.0 && (target - whole).abs() < 1e-9 {
            measures.push(full_measures(&sim, surface, depth, wave_speed));
        }
    }
    Ok(StillTankResult {
        particles: sim.particle_count(),
        boundary_particles: sim.boundary_particle_count(),
        removed: sim.removed_inside_walls(),
        depth,
        wave_speed,
        samples,
        measures,
        steps: sim.step_count(),
        wall_seconds,
    })
}

/// The top of the fluid blocks' lattice layers (the highest layer's particles + Δx/2: where the
/// blocks were cut), before `Simulation::new` moves particles near walls, m.
fn lattice_top(scene: &Scene) -> f64 {
    let dx = scene.fluid.spacing;
    scene
        .fluid_blocks
        .iter()
        .map(|b| {
            // As the solver's lattice: whole layers, counted in f32 with its 1e-3 tolerance.
            let layers = ((b.max[1] - b.min[1]) / dx + 1e-3).floor();
            f64::from(b.min[1]) + f64::from(layers) * f64::from(dx)
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The speeds sorted ascending, m/s.
fn sorted_speeds(sim: &Simulation) -> Vec<f64> {
    let mut speeds: Vec<f64> = sim
        .velocities()
        .iter()
        .map(|v| f64::from(v.length()))
        .collect();
    speeds.sort_by(f64::total_cmp);
    speeds
}

/// The `q`-quantile (0 ≤ q ≤ 1) of ascending `sorted`: the smallest value that at least a
/// fraction q of the values do not exceed; 0 for no values.
#[must_use]
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

fn speed_sample(sim: &Simulation) -> SpeedSample {
    let speeds = sorted_speeds(sim);
    SpeedSample {
        time: sim.time(),
        p50: quantile(&speeds, 0.5),
        p99: quantile(&speeds, 0.99),
        max: speeds.last().copied().unwrap_or(0.0),
        kinetic_energy: sim.kinetic_energy(),
    }
}

/// Densities and pressures are those at the start of the last step (`advance_to`), positions
/// and velocities those at its end.
fn full_measures(sim: &Simulation, surface: f64, depth: f64, wave_speed: f64) -> StillMeasures {
    let params = sim.parameters();
    let rho0 = f64::from(params.rest_density);
    let support = f64::from(params.support_radius);
    let scale = rho0 * STILL_GRAVITY * depth;
    let mut p2 = 0.0;
    let (mut wall_max, mut wall_sum, mut wall_n) = (0.0f64, 0.0, 0usize);
    for (i, x) in sim.positions().iter().enumerate() {
        let below = surface - f64::from(x.y);
        let hydrostatic = rho0 * STILL_GRAVITY * below.max(0.0);
        p2 += ((f64::from(sim.pressures()[i]) - hydrostatic) / scale).powi(2);
        if f64::from(sim.wall_distance(*x)) < support && below >= support {
            let e = (f64::from(sim.densities()[i]) / rho0 - 1.0).abs();
            wall_max = wall_max.max(e);
            wall_sum += e;
            wall_n += 1;
        }
    }
    let n = sim.particle_count().max(1) as f64;
    let speeds = sorted_speeds(sim);
    StillMeasures {
        time: sim.time(),
        p99_speed_ratio: quantile(&speeds, 0.99) / wave_speed,
        max_speed_ratio: speeds.last().copied().unwrap_or(0.0) / wave_speed,
        pressure_rms: (p2 / n).sqrt(),
        wall_density_error: wall_max,
        wall_density_mean_error: wall_sum / wall_n.max(1) as f64,
        kinetic_energy: sim.kinetic_energy(),
    }
}

/// The cup as OBJ text: a closed cylinder (floor, side, lid) of [`CUP_SEGMENTS`] facets,
/// triangles wound counter-clockwise seen from outside (outward normals), every edge shared by
/// exactly two triangles (watertight).
#[must_use]
pub fn cup_obj() -> String {
    use std::fmt::Write as _;
    let c = 0.5 * f64::from(TANK);
    let (r, h) = (f64::from(CUP_RADIUS), f64::from(TANK));
    let n = CUP_SEGMENTS;
    let mut s = String::from(
        "# wallsph still-water cup: closed cylinder r = 0.12 m, y = 0 to 0.3 m, axis x = z = 0.15 m\n\
         # generated by xtask/src/validate_still.rs (cup_obj); outward normals, watertight\n",
    );
    // 1: floor centre, 2: lid centre, then floor ring 3..3+n, lid ring 3+n..3+2n.
    let _ = writeln!(s, "v {c} 0 {c}");
    let _ = writeln!(s, "v {c} {h} {c}");
    for y in [0.0, h] {
        for i in 0..n {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            let _ = writeln!(s, "v {:.9} {y} {:.9}", c + r * a.cos(), c + r * a.sin());
        }
    }
    let floor = |i: usize| 3 + i % n;
    let lid = |i: usize| 3 + n + i % n;
    for i in 0..n {
        let (b0, b1, t0, t1) = (floor(i), floor(i + 1), lid(i), lid(i + 1));
        // Floor (normal −y), lid (+y), side (outward radial).
        let _ = writeln!(s, "f 1 {b0} {b1}");
        let _ = writeln!(s, "f 2 {t1} {t0}");
        let _ = writeln!(s, "f {b0} {t0} {t1}");
        let _ = writeln!(s, "f {b0} {t1} {b1}");
    }
    s
}

/// Writes [`cup_obj`] to `dir/still_cup.obj` unless it already holds exactly that text
/// (a temporary name and a rename, so that concurrent runs never read half a file). Returns the
/// file name relative to `dir`.
fn write_cup_obj(dir: &Path) -> std::io::Result<PathBuf> {
    let name = PathBuf::from("still_cup.obj");
    let path = dir.join(&name);
    let text = cup_obj();
    if std::fs::read_to_string(&path).is_ok_and(|t| t == text) {
        return Ok(name);
    }
    std::fs::create_dir_all(dir)?;
    let unique = format!(
        "still_cup.obj.tmp-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    )
    .replace(
        |ch: char| !ch.is_ascii_alphanumeric() && ch != '.' && ch != '-',
        "",
    );
    let temporary = dir.join(unique);
    std::fs::write(&temporary, text)?;
    std::fs::rename(&temporary, &path).inspect_err(|_| {
        let _ = std::fs::remove_file(&temporary);
    })?;
    Ok(name)
}
