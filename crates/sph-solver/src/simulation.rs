//! The simulation: particle state as struct-of-arrays, the WCSPH step (density, equation of
//! state, pressure, viscosity, wall terms, gravity), the adaptive CFL time step and the
//! symplectic kick-drift integrator; the DFSPH step in `dfsph`.

use glam::Vec3;
use rayon::prelude::*;
use sph_grid::{NeighborGrid, NeighborLists};
use sph_kernels::{Kernel, Poly6, Spiky, Viscosity};
use wall_weights::{ArtificialViscosityTable, EdgeCorrections, WallWeightTable, WeightMethod};

use crate::boundary::{
    Boundary, FluidConstants, FluidState, ParticleBoundary, WallGradients, WallWeightBoundary,
    artificial_viscosity_scale, artificial_viscosity_softening,
};
use crate::error::SolverError;
use crate::initial_state;
use crate::lattice::{self, EmitterState};
use crate::pair_sums::{CheckedRow, ForceConstants, NeighborRecord, PairSums};
use crate::scene::{
    BoundaryMethod, DensityMethod, Scene, SolverMethod, SpeedOfSound, WallCombination, WallDensity,
    WallPressure, WeightTabulation,
};
use crate::walls;

mod continuity;
mod dfsph;
mod phases;
mod workers;

use phases::PhaseClock;
pub use phases::PhaseTimes;
use workers::on_worker;

/// Particles per rayon task of the light per-particle passes (the finite check, the
/// integrator, the kinetic energy, the equation of state, the records' positions): plain loops
/// over runs instead of rayon's per-item iterators. Measured on the peer scene (22 k,
/// t = 0.3 s, alternating binaries): one thread, the finite check 116 → 90 µs per step, the
/// integrator and the kinetic energy unchanged (64–66 and 18–19 µs: these passes are bound by
/// memory traffic); two threads, the step's integrate phase 0.163–0.194 → 0.099–0.128 ms.
/// Bitwise the same results. DFSPH's per-iteration updates keep rayon's iterators: as run
/// loops its pressure phase took longer (one thread, 11.19–11.48 → 11.69–13.13 ms per step).
const LIGHT_RUN: usize = 1024;

/// Particles per rayon task of the passes over the neighbour lists ([`for_each_particle`]).
const PARTICLES_PER_TASK: usize = 256;

/// `work(state, i, &mut out[i])` for every particle `i`, in parallel over runs of
/// [`PARTICLES_PER_TASK`] particles, each run a plain loop with its own `init()` state (the
/// walls' cursor). Measured on the peer scene (22 k, t = 0.5 s, alternating binaries) against
/// rayon's per-item `enumerate().for_each`: force pass 2.05 → 1.56 ms on one thread (the
/// same on two), density pass 0.475 → 0.436 ms on two threads.
pub(super) fn for_each_particle<T: Send, S>(
    out: &mut [T],
    init: impl Fn() -> S + Sync,
    work: impl Fn(&mut S, usize, &mut T) + Sync,
) {
    out.par_chunks_mut(PARTICLES_PER_TASK)
        .enumerate()
        .for_each(|(c, run)| {
            let mut state = init();
            let first = c * PARTICLES_PER_TASK;
            for (k, x) in run.iter_mut().enumerate() {
                work(&mut state, first + k, x);
            }
        });
}

/// [`for_each_particle`] writing two per-particle outputs, `work(state, i, &mut a[i], &mut
/// b[i])` (`a` and `b` as long).
pub(super) fn for_each_particle_pair<A: Send, B: Send, S>(
    a: &mut [A],
    b: &mut [B],
    init: impl Fn() -> S + Sync,
    work: impl Fn(&mut S, usize, &mut A, &mut B) + Sync,
) {
    debug_assert_eq!(a.len(), b.len());
    a.par_chunks_mut(PARTICLES_PER_TASK)
        .zip(b.par_chunks_mut(PARTICLES_PER_TASK))
        .enumerate()
        .for_each(|(c, (run_a, run_b))| {
            let mut state = init();
            let first = c * PARTICLES_PER_TASK;
            for (k, (x, y)) in run_a.iter_mut().zip(run_b.iter_mut()).enumerate() {
                work(&mut state, first + k, x, y);
            }
        });
}

/// [`for_each_particle`] that also sums what `work` returns: in f64, per run, then the runs'
/// sums in order — the same bits on any number of threads (a parallel reduction's grouping
/// follows the work stealing), so that DFSPH's iteration counts, and with them its results, do
/// not depend on the thread count.
pub(super) fn sum_over_particles<T: Send, S>(
    out: &mut [T],
    init: impl Fn() -> S + Sync,
    work: impl Fn(&mut S, usize, &mut T) -> f64 + Sync,
) -> f64 {
    let runs: Vec<f64> = out
        .par_chunks_mut(PARTICLES_PER_TASK)
        .enumerate()
        .map(|(c, run)| {
            let mut state = init();
            let first = c * PARTICLES_PER_TASK;
            let mut sum = 0.0;
            for (k, x) in run.iter_mut().enumerate() {
                sum += work(&mut state, first + k, x);
            }
            sum
        })
        .collect();
    runs.iter().sum()
}

/// The Verlet skin of the neighbour lists, as a fraction of the support radius r_e: the grid's
/// cells and the lists' radius are r_e (1 + this), and the lists are rebuilt (with the grid, and
/// the particle arrays reordered along it) only once some particle may have moved half the skin
/// since the last build relative to the fluid's common drift (`moved_since_lists`). Chosen by
/// measurement on the peer scene (`examples/step_timing.rs`, 2 threads): of 0, 0.05, 0.075, 0.1, 0.125, 0.15, 0.2 and 0.3, skins 0.05–0.1 were fastest in
/// bursts at 0.05, 0.4 and 0.6 s, and over the whole first second 0.1 took 20.1 s of wall time
/// per simulated second, 0.05 22.4 s and 0 (rebuild every step) 25.8 s; larger skins lose more
/// to the extra pairs (≈ (1 + skin)³) than they save in rebuilds. Measured again once the
/// rebuilds followed the displacement relative to a common drift (first second, 2 threads,
/// two runs each): 0.1 2.46–2.53 ms per step (0.25 builds per step), 0.15 2.41–2.44 (0.17),
/// 0.2 2.37–2.53 (0.13) — even within the noise, so the skin stays. Again with the pool's
/// threads kept polling (`workers`; the whole first second, two alternating rounds): 0.1 /
/// 0.15 / 0.2 / 0.3 took 8.02–8.24 / 8.02–8.17 / 8.06–8.18 / 8.73–9.03 s at 0.25 / 0.17 /
/// 0.13 / 0.09 builds per step, holding at most 198 / 220 / 234 / 274 B per particle.
const LIST_SKIN_RATIO: f32 = 0.1;

/// DFSPH's steps move the fastest particles ≈ cfl · Δx = 0.2 r_e each, so the lists are rebuilt
/// every step whatever the skin: it runs without one (peer scene, first second, 2 threads:
/// 4.9 s of wall time with no skin, 5.6 s with [`LIST_SKIN_RATIO`]).
const DFSPH_LIST_SKIN_RATIO: f32 = 0.0;

/// The Verlet skin the method runs with.
fn list_skin_ratio(method: SolverMethod) -> f32 {
    match method {
        SolverMethod::Wcsph => LIST_SKIN_RATIO,
        SolverMethod::Dfsph => DFSPH_LIST_SKIN_RATIO,
    }
}

/// How far one step's drift moved the particles, m.
#[derive(Clone, Copy, Debug)]
struct Drift {
    /// The largest displacement |Δx_i|.
    largest: f32,
    /// The largest |Δx_i − c Δt| for the step's common velocity c.
    relative: f32,
    /// The centre of the box of the step's velocities, m/s: the next step's c.
    center: Vec3,
}

/// One pass's running extremes of the drift (see [`Drift`]): squared lengths and the box of
/// the velocities.
#[derive(Clone, Copy, Debug)]
struct DriftExtent {
    largest2: f32,
    relative2: f32,
    low: Vec3,
    high: Vec3,
}

impl DriftExtent {
    const EMPTY: DriftExtent = DriftExtent {
        largest2: 0.0,
        relative2: 0.0,
        low: Vec3::INFINITY,
        high: Vec3::NEG_INFINITY,
    };

    /// Adds a particle that moved by `step` at velocity `v`, `common` being c Δt.
    #[inline(always)]
    fn add(&mut self, v: Vec3, step: Vec3, common: Vec3) {
        self.largest2 = self.largest2.max(step.length_squared());
        self.relative2 = self.relative2.max((step - common).length_squared());
        self.low = self.low.min(v);
        self.high = self.high.max(v);
    }

    fn merge(a: DriftExtent, b: DriftExtent) -> DriftExtent {
        DriftExtent {
            largest2: a.largest2.max(b.largest2),
            relative2: a.relative2.max(b.relative2),
            low: a.low.min(b.low),
            high: a.high.max(b.high),
        }
    }
}

/// The [`Drift`] of a pass's extremes (no particles: nothing moved, c = 0).
fn extent_drift(extent: DriftExtent) -> Drift {
    let center = 0.5 * (extent.low + extent.high);
    Drift {
        largest: extent.largest2.sqrt(),
        relative: extent.relative2.sqrt(),
        center: if center.is_finite() {
            center
        } else {
            Vec3::ZERO
        },
    }
}

/// Samples per support radius for the wall weight tables.
const WEIGHT_SAMPLES: usize = 1000;

/// Parameters resolved from a scene: what the simulation actually uses, all SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResolvedParameters {
    /// Initial particle spacing Δx, m.
    pub spacing: f32,
    /// Support radius r_e, m.
    pub support_radius: f32,
    /// Particle mass m (calibrated so the initial lattice has ρ0), kg.
    pub mass: f32,
    /// Rest density ρ0, kg/m³.
    pub rest_density: f32,
    /// Speed of sound c, m/s.
    pub speed_of_sound: f32,
    /// Stiffness k = c² of eq. 12, m²/s² (Pa per kg/m³).
    pub stiffness: f32,
    /// The v_max used for `speed_of_sound = "auto"`, m/s.
    pub reference_speed: f32,
    /// Dynamic viscosity μ, Pa·s.
    pub viscosity: f32,
    /// Monaghan's artificial viscosity α (0: off).
    pub artificial_viscosity: f32,
    /// Gravity, m/s².
    pub gravity: Vec3,
    /// Rest distance d_rest of eq. 26 (wall-weight boundary; 0 for boundary particles), m.
    pub rest_distance: f32,
    /// 1/λ: the factor on pressure gradients that makes the rest lattice's gradient moment
    /// exact (1.056 for the paper's kernels at r_e = 2Δx).
    pub gradient_correction: f32,
    /// DFSPH: the relaxation ω of its Jacobi solves, from the rest lattice's spectrum
    /// (1 up to r_e ≈ 2.6Δx, 0.67 at 3Δx, 0.31 at 4Δx: see `solver.method`); 1 with WCSPH,
    /// which does not solve.
    pub pressure_solve_relaxation: f32,
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepStats {
    /// Steps taken so far (this one included).
    pub step: u64,
    /// Simulated time after the step, s.
    pub time: f64,
    /// The step taken, s: the CFL step, or shorter where the step was cut to land on a
    /// requested time ([`Simulation::advance_to`]'s output frames).
    pub dt: f32,
    /// The step the time-step conditions allowed (CFL, viscous, `time.max_dt`) before any
    /// cut to land on a requested time, s: the solver's own time step.
    pub cfl_dt: f32,
    /// Fluid particles after the step.
    pub particle_count: usize,
    /// Σ ½ m |v|² after the step, J.
    pub kinetic_energy: f64,
    /// max_i max(ρ_i − ρ0, 0)/ρ0 at the start of the step: the worst compression. Expansion is
    /// not counted because free-surface particles always have a deficient density sum.
    pub max_density_error: f32,
    /// The mean over particles of max(ρ_i − ρ0, 0)/ρ0.
    pub mean_density_error: f32,
    /// DFSPH: iterations of the divergence solve in this step (0 with WCSPH).
    pub divergence_iterations: u32,
    /// DFSPH: iterations of the density solve in this step (0 with WCSPH).
    pub density_iterations: u32,
}

/// A running simulation of one scene.
///
/// One step (Harada et al. 2007, DESIGN.md §1): keep the Verlet lists valid (rebuilt, with the
/// grid and the particle arrays reordered along it, once the particles may have moved half the
/// lists' skin since the last build, relative to their common drift); density
/// ρ_i = Σ_j m W_poly6 plus the boundary's wall term (eqs. 5, 21–22); p_i = k (ρ_i − ρ0), k = c² (eq. 12), clamped at 0 by default; pressure,
/// viscosity (eq. 17, skipped when μ = 0) and wall viscosity (eqs. 24–25); gravity; Δt from the
/// CFL condition; kick-drift; then the wall push of eq. 26 for the Δt taken.
///
/// With `solver.method = "dfsph"` the pressure is solved for instead (Bender & Koschier's
/// divergence-free SPH, module `dfsph`): the same densities, wall terms and eq. 26, but Δt is
/// bound by the flow's speed rather than by the speed of sound.
///
/// Where this differs from the paper as printed, and why (each measured in the tests):
/// - The pressure force uses Monaghan's symmetric form −Σ_j m (p_i/ρ_i² + p_j/ρ_j²) ∇W: eq. 11
///   (Müller 2003) yields only ½∇p inside uniform fluid, i.e. twice the hydrostatic pressure.
/// - Eq. 26 moves the particle back to d_rest but only cancels its velocity into the wall; the
///   literal acceleration also leaves an outward velocity (d_rest − d)/Δt that launches particles
///   whenever Δt shrinks (see [`WallWeightBoundary`]).
/// - Several walls within the support (tank edges and corners) each contribute, combined as
///   covered shares of the support (`boundary.combine = "sum"`); `"nearest"` is the paper's.
/// - With the paper's kernels (poly6 density, spiky gradient) the force is not the gradient of
///   an energy, and a collision at μ = 0 gains ≈ 5 % kinetic energy in 0.25 s at any CFL number.
///   Monaghan's artificial viscosity (`fluid.artificial_viscosity`, α = 0.05 by default) damps
///   approaching pairs only; α = 0 is the paper.
/// - The pressure gradient is divided by the rest lattice's gradient moment λ (0.947 for spiky
///   over poly6 volumes at r_e = 2Δx): without it a tank at rest settles at 1/λ ≈ 1.06 times
///   the hydrostatic pressure.
/// - The wall also joins the pressure force with a hydrostatically extrapolated pressure
///   (`boundary.wall_pressure = "mirrored"`, the default; see [`WallWeightBoundary`]); eq. 26
///   alone (`"paper"`) lets a particle's own pressure pull it into the wall, so fluid clings to
///   and climbs walls.
pub struct Simulation {
    scene: Scene,
    params: ResolvedParameters,
    density_kernel: Poly6,
    pressure_kernel: Spiky,
    viscosity_kernel: Viscosity,
    boundary: Box<dyn Boundary>,
    /// The grid the lists are built from: filled, used and [cleared](NeighborGrid::clear) within
    /// each list build, so it holds nothing between steps.
    grid: NeighborGrid,
    /// Verlet lists: every fluid pair within r_e (1 + [`LIST_SKIN_RATIO`]) at the last build, as
    /// CSR lists; they hold every pair now within r_e while no particle has moved more than half
    /// the skin since (`moved_since_lists` bounds that). The density and force passes read them
    /// and skip pairs at r ≥ r_e.
    lists: NeighborLists,
    /// A bound on how far any particle has moved *relative to a common drift* since the lists
    /// were built, m: the sum over the steps since of each step's largest |Δx_i − c Δt| (the
    /// drift less the step's common velocity c, [`Simulation::drift_center`], plus eq. 26's
    /// push). A pair's distance changes by at most |D_i − D_j| ≤ 2 × this (the common part
    /// cancels), so the lists hold every pair within r_e while it stays below half the skin:
    /// where the whole fluid moves one way (a collapsing column's front runs at +x while its
    /// top falls), this is well below the largest displacement itself. Infinite when the lists
    /// must be rebuilt whatever the motion (before the first step, after particles were added
    /// or the state restored).
    moved_since_lists: f32,
    /// A bound on how far any particle has moved since the boundary model's last
    /// [`Boundary::refresh_candidates`], m: the sum over the steps of each step's largest
    /// displacement (drift plus push). Exact for a particle that is the fastest in every step,
    /// larger otherwise (an earlier refresh, never a missed wall contact).
    moved_since_candidates: f32,
    /// The common velocity c of the next step's relative bound (`moved_since_lists`), m/s: the
    /// centre of the box of the last step's velocities (any c gives a valid bound; the box's
    /// centre keeps the largest |v_i − c| near its least where the velocities change slowly).
    drift_center: Vec3,
    /// Whether `densities` hold the lists' build's poly6 sums of the current positions
    /// (WCSPH, on a step that rebuilt the lists; [`Simulation::compute_densities`] scales them
    /// instead of a pass over the lists). Cleared when positions change.
    density_sums_fresh: bool,
    walls: walls::Walls,
    positions: Vec<Vec3>,
    velocities: Vec<Vec3>,
    accelerations: Vec<Vec3>,
    densities: Vec<f32>,
    pressures: Vec<f32>,
    /// What the force pass reads of each neighbour, one record per particle.
    neighbor_records: Vec<NeighborRecord>,
    /// The scalar or the eight-lane form of the pair sums, as this CPU allows.
    pair_sums: PairSums,
    ids: Vec<u32>,
    emitters: Vec<EmitterState>,
    next_id: u32,
    /// Emitters have poured for every instant before this time, s.
    emitted_until: f64,
    time: f64,
    step_count: u64,
    removed_inside_walls: usize,
    /// Particles the emitters did not place because fluid already held their spot.
    emissions_blocked: usize,
    clamp_negative_pressure: bool,
    /// WCSPH or DFSPH (`solver.method`).
    method: SolverMethod,
    /// Whether the density is advanced with the continuity equation (WCSPH with
    /// `solver.density = "continuity"`; see `continuity.rs`) instead of summed each step.
    continuity: bool,
    /// The step over which the next step's start advances the continuity density, s (the last
    /// step's Δt; 0 before the first step and after a restore).
    density_step: f32,
    /// The walls' share of each particle's continuity density at the last step's start, kg/m³
    /// (NaN where not known yet; empty with the summed density; see `continuity.rs`).
    wall_densities: Vec<f32>,
    /// Scratch for the walls' share at the current positions (continuity density).
    wall_densities_now: Vec<f32>,
    /// DFSPH's per-particle arrays (empty with WCSPH).
    dfsph: dfsph::DfsphState,
    /// Wall time per phase of the steps so far.
    phase_times: PhaseTimes,
}

impl Simulation {
    /// Builds the particles, walls and boundary model of `scene`.
    ///
    /// Particles generated inside a wall (φ < 0) are removed and counted
    /// ([`Simulation::removed_inside_walls`]); those within d_rest of a wall (wall weights) are
    /// kept and moved out to d_rest along the wall normal before the first step.
    ///
    /// # Errors
    /// The scene's validation errors, wall errors, and an empty fluid once particles inside walls
    /// are removed.
    pub fn new(scene: &Scene) -> Result<Simulation, SolverError> {
        scene.validate()?;
        let f = &scene.fluid;
        let spacing = f.spacing;
        let support_radius = f.support_ratio * spacing;
        let density_kernel = Poly6::new(f64::from(support_radius));
        let pressure_kernel = Spiky::new(f64::from(support_radius));
        let viscosity_kernel = Viscosity::new(f64::from(support_radius));
        // m = ρ0 / Σ_j W over the rest lattice: the initial lattice interior has exactly ρ0.
        let lattice_sum = wall_weights::interior_density_sum(&density_kernel, f64::from(spacing))
            .map_err(|e| SolverError::WallWeights(e.to_string()))?;
        let mass = (f64::from(f.rest_density) / lattice_sum) as f32;

        let walls = walls::build(scene)?;
        check_precision(walls.extent, spacing)?;

        // Initial particles.
        let mut positions = Vec::new();
        let mut velocities = Vec::new();
        for block in &scene.fluid_blocks {
            let before = positions.len();
            lattice::block_points(block, spacing, &mut positions);
            velocities.resize(positions.len(), Vec3::from(block.velocity));
            debug_assert!(positions.len() >= before);
        }
        for sphere in &scene.fluid_spheres {
            lattice::sphere_points(sphere, spacing, &mut positions);
            velocities.resize(positions.len(), Vec3::from(sphere.velocity));
        }
        let generated = positions.len();
        let mut keep = positions.iter().map(|x| walls.distance(*x) >= 0.0);
        let mut kept_v = velocities.iter();
        let (positions, velocities): (Vec<Vec3>, Vec<Vec3>) = positions
            .iter()
            .filter_map(|x| {
                let v = *kept_v.next().expect("one velocity per position");
                keep.next()
                    .expect("one flag per position")
                    .then_some((*x, v))
            })
            .unzip();
        let removed_inside_walls = generated - positions.len();
        if positions.is_empty() && scene.emitters.is_empty() {
            return Err(SolverError::invalid(
                "fluid_block",
                format!("{generated} particles, all inside walls"),
                "every fluid particle starts inside a wall: move the fluid into the fluid side",
            ));
        }

        // Speed of sound and stiffness (eq. 12).
        let gravity = Vec3::from(f.gravity);
        let reference_speed = reference_speed(scene, &positions, &walls, gravity);
        let speed_of_sound = match f.speed_of_sound {
            SpeedOfSound::Auto => 10.0 * reference_speed.max(1e-3),
            SpeedOfSound::MetresPerSecond(c) => c,
        };
        // λ = F/S: the rest lattice's gradient moment Σ_j V x_ji ⊗ ∇W_ij = λ I with the volume
        // V = m/ρ0 = 1/S. SPH's ∇p is exact for a linear pressure field only when λ = 1; for
        // spiky gradients over poly6 volumes λ = 0.947 at r_e = 2Δx (0.954 at 2.5Δx, 0.987 at
        // 3Δx), and a tank at rest would settle at 1/λ times the hydrostatic pressure.
        let gradient_moment =
            wall_weights::interior_gradient_moment(&pressure_kernel, f64::from(spacing))
                .map_err(|e| SolverError::WallWeights(e.to_string()))?;
        let gradient_correction = (lattice_sum / gradient_moment) as f32;
        let constants = FluidConstants {
            mass,
            rest_density: f.rest_density,
            viscosity: f.viscosity,
            support_radius,
            gradient_correction,
            gravity,
            artificial_viscosity_scale: if scene.boundary.wall_artificial_viscosity() {
                artificial_viscosity_scale(f.artificial_viscosity, speed_of_sound, support_radius)
            } else {
                0.0
            },
        };

        let (boundary, rest_distance): (Box<dyn Boundary>, f32) =
            match (&walls.field, scene.boundary.method) {
                (None, _) => (Box::new(NoWalls), 0.0),
                (Some(field), BoundaryMethod::WallWeights) => {
                    let method = match scene.boundary.weights {
                        WeightTabulation::Lattice => WeightMethod::Lattice,
                        WeightTabulation::Continuous => WeightMethod::Continuous,
                        WeightTabulation::AlignedLattice => WeightMethod::AlignedLattice,
                    };
                    let table = WallWeightTable::build_with_gradient(
                        &density_kernel,
                        &viscosity_kernel,
                        &pressure_kernel,
                        f64::from(spacing),
                        method,
                        WEIGHT_SAMPLES,
                    )
                    .map_err(|e| SolverError::WallWeights(e.to_string()))?;
                    let rest = table.rest_distance();
                    let field = std::sync::Arc::clone(field);
                    let parts = match scene.boundary.combine {
                        WallCombination::Sum => walls.parts.clone(),
                        WallCombination::Nearest => vec![std::sync::Arc::clone(&field)],
                    };
                    let mut boundary = WallWeightBoundary::new(
                        field,
                        parts,
                        table,
                        constants,
                        scene.boundary.wall_pressure == WallPressure::Mirrored,
                    );
                    if constants.artificial_viscosity_scale != 0.0 {
                        let artificial = ArtificialViscosityTable::build(
                            &density_kernel,
                            &pressure_kernel,
                            f64::from(spacing),
                            f64::from(artificial_viscosity_softening(support_radius)),
                        )
                        .map_err(|e| SolverError::WallWeights(e.to_string()))?;
                        boundary = boundary.with_artificial_viscosity(artificial);
                    }
                    // Not under DFSPH (measured on the DFSPH tank of `solver_hydrostatic.rs`:
                    // 99th-percentile speed after 1 s 0.041 m/s without the corrections, 0.147
                    // with them, 0.115 with their gradient in the density solve's wall
                    // gradient too): its solve drives every compressed particle to ρ0, and the
                    // corrected edges sit with the one-wall particles 0.19 % above it (the
                    // offset-averaged table), where the uncorrected edges were below it and
                    // left alone.
                    if boundary.has_orthogonal_planes()
                        && scene.solver.method == SolverMethod::Wcsph
                    {
                        // With the mirrored wall pressure, also the pressure gradient's (the
                        // pressure kernel's overlap behind two or three walls, counted twice or
                        // three times by the parts' sum).
                        let corrections = if scene.boundary.wall_pressure == WallPressure::Mirrored
                        {
                            EdgeCorrections::build_with_gradient(
                                &density_kernel,
                                &pressure_kernel,
                                f64::from(spacing),
                                method,
                            )
                        } else {
                            EdgeCorrections::build(&density_kernel, f64::from(spacing), method)
                        }
                        .map_err(|e| SolverError::WallWeights(e.to_string()))?;
                        boundary = boundary.with_edge_corrections(corrections);
                    }
                    if scene.boundary.wall_density == WallDensity::Mirrored
                        && scene.solver.method == SolverMethod::Wcsph
                        && scene.solver.density == DensityMethod::Summation
                    {
                        boundary = boundary.with_mirrored_density();
                    }
                    (Box::new(boundary), rest)
                }
                (Some(field), BoundaryMethod::Particles) => {
                    let origin = lattice_origin(scene);
                    let samples = ParticleBoundary::sample(
                        field.as_ref(),
                        walls.bounds,
                        origin,
                        spacing,
                        scene.boundary.layers,
                    );
                    (Box::new(ParticleBoundary::new(samples, constants)?), 0.0)
                }
            };

        let params = ResolvedParameters {
            spacing,
            support_radius,
            mass,
            rest_density: f.rest_density,
            speed_of_sound,
            stiffness: speed_of_sound * speed_of_sound,
            reference_speed,
            viscosity: f.viscosity,
            artificial_viscosity: f.artificial_viscosity,
            gravity,
            rest_distance,
            gradient_correction,
            pressure_solve_relaxation: match scene.solver.method {
                SolverMethod::Wcsph => 1.0,
                SolverMethod::Dfsph => {
                    dfsph::jacobi_relaxation(&pressure_kernel, f64::from(spacing))
                }
            },
        };
        let continuity = scene.solver.method == SolverMethod::Wcsph
            && scene.solver.density == DensityMethod::Continuity;
        let mut boundary = boundary;
        if scene.solver.method == SolverMethod::Dfsph {
            boundary.prepare_density_gradient();
        }
        let mut positions = positions;
        move_out_to_rest_distance(&mut positions, &walls, rest_distance);
        let n = positions.len();
        let densities = if continuity {
            initial_state::hydrostatic_densities(
                &positions,
                spacing,
                support_radius,
                gravity,
                f.rest_density,
                speed_of_sound,
                |x| walls.distance(x),
            )
        } else {
            vec![f.rest_density; n]
        };
        let emitters = scene
            .emitters
            .iter()
            .map(|e| EmitterState::new(e, spacing))
            .collect();
        Ok(Simulation {
            scene: scene.clone(),
            params,
            density_kernel,
            pressure_kernel,
            viscosity_kernel,
            boundary,
            grid: NeighborGrid::new(support_radius * (1.0 + list_skin_ratio(scene.solver.method)))
                .map_err(grid_error)?,
            lists: NeighborLists::new(),
            moved_since_lists: f32::INFINITY,
            moved_since_candidates: f32::INFINITY,
            drift_center: Vec3::ZERO,
            density_sums_fresh: false,
            walls,
            accelerations: vec![Vec3::ZERO; n],
            densities,
            pressures: vec![0.0; n],
            neighbor_records: vec![NeighborRecord::default(); n],
            pair_sums: PairSums::detect(),
            ids: (0..n as u32).collect(),
            positions,
            velocities,
            emitters,
            next_id: n as u32,
            emitted_until: 0.0,
            time: 0.0,
            step_count: 0,
            removed_inside_walls,
            emissions_blocked: 0,
            clamp_negative_pressure: f.clamp_negative_pressure,
            method: scene.solver.method,
            continuity,
            density_step: 0.0,
            wall_densities: if continuity {
                vec![f32::NAN; n]
            } else {
                Vec::new()
            },
            wall_densities_now: Vec::new(),
            dfsph: dfsph::DfsphState::default(),
            phase_times: PhaseTimes::default(),
        })
    }

    /// One adaptive step: Δt from the CFL condition, capped at `time.max_dt`.
    ///
    /// # Errors
    /// [`SolverError::NonFinite`] when a value stops being finite (the state is left as it was
    /// before the step), [`SolverError::TimeStepTooSmall`] when the CFL step falls below
    /// `time.min_dt`.
    pub fn step(&mut self) -> Result<StepStats, SolverError> {
        on_worker(|_| self.step_limited(f64::INFINITY))
    }

    /// Steps until `time` is reached exactly (the last step is shortened), then returns the last
    /// step's statistics. A `time` at or before the current time takes no step and returns the
    /// statistics of the current state.
    ///
    /// # Errors
    /// As [`Simulation::step`].
    pub fn advance_to(&mut self, time: f64) -> Result<StepStats, SolverError> {
        on_worker(|awake| {
            let mut last = None;
            while self.time < time {
                awake.rearm();
                last = Some(self.step_limited(time)?);
            }
            Ok(last.unwrap_or_else(|| self.current_stats(0.0)))
        })
    }

    fn step_limited(&mut self, target: f64) -> Result<StepStats, SolverError> {
        match self.method {
            SolverMethod::Wcsph => self.step_wcsph(target),
            SolverMethod::Dfsph => self.step_dfsph(target),
        }
    }

    /// What both solvers' steps start with: the emitters' inflow, the neighbour lists, the
    /// boundary's wall data and the densities of the current positions (with `densities`;
    /// DFSPH computes them in its factor pass instead). Returns the step's phase clock.
    fn start_step(&mut self, densities: bool) -> Result<PhaseClock, SolverError> {
        let mut clock = PhaseClock::start();
        self.phase_times.steps += 1;
        self.emit();
        self.update_neighbor_lists()?;
        clock.lap(&mut self.phase_times.neighbor_lists);
        self.boundary.update(&self.positions);
        clock.lap(&mut self.phase_times.boundary);
        if densities {
            self.compute_densities();
            clock.lap(&mut self.phase_times.density);
            self.boundary
                .add_density(&self.positions, &mut self.densities);
            clock.lap(&mut self.phase_times.boundary);
        }
        Ok(clock)
    }

    /// One WCSPH step (see [`Simulation`]).
    fn step_wcsph(&mut self, target: f64) -> Result<StepStats, SolverError> {
        let mut clock = self.start_step(!self.continuity)?;
        if self.continuity {
            self.advance_densities(self.density_step);
            clock.lap(&mut self.phase_times.density);
        }
        let density_errors = self.compute_pressures();
        clock.lap(&mut self.phase_times.pressure);
        self.fluid_pair_forces();
        clock.lap(&mut self.phase_times.forces);
        self.add_wall_accelerations();
        clock.lap(&mut self.phase_times.boundary);
        let (v2_max, a2_max) = self.finite_extremes()?;
        let (dt, cfl_dt) = self.time_step(target, v2_max, a2_max)?;
        let drift = self.integrate(dt);
        clock.lap(&mut self.phase_times.integrate);
        let push = self
            .boundary
            .constrain_to_walls(dt, &mut self.positions, &mut self.velocities);
        clock.lap(&mut self.phase_times.boundary);
        self.moved_since_lists += drift.relative + push;
        self.moved_since_candidates += drift.largest + push;
        self.drift_center = drift.center;
        self.advance_clock(target, dt);
        self.density_step = dt;
        // The densities are still those of the step's start: the statistics describe them.
        let mut stats = self.stats(dt, density_errors);
        stats.cfl_dt = cfl_dt;
        clock.lap(&mut self.phase_times.integrate);
        Ok(stats)
    }

    /// Wall time per phase of the steps taken since the simulation was built or
    /// [`Simulation::reset_phase_times`] was last called.
    #[must_use]
    pub fn phase_times(&self) -> &PhaseTimes {
        &self.phase_times
    }

    /// Starts [`Simulation::phase_times`] again from zero (e.g. after a warm-up).
    pub fn reset_phase_times(&mut self) {
        self.phase_times = PhaseTimes::default();
    }

    /// Moves the clock by the step `dt` taken (landing exactly on `target` when the step was
    /// shortened to it) and counts the step.
    fn advance_clock(&mut self, target: f64, dt: f32) {
        self.time = if (target - self.time) <= f64::from(dt) * (1.0 + 1e-6) && target.is_finite() {
            target
        } else {
            self.time + f64::from(dt)
        };
        self.step_count += 1;
    }

    fn current_stats(&self, dt: f32) -> StepStats {
        self.stats(dt, self.density_errors())
    }

    /// The statistics of the current state, with the density errors already computed (by
    /// [`Simulation::compute_pressures`] in a step, which reads the same densities).
    fn stats(&self, dt: f32, density_errors: (f32, f32)) -> StepStats {
        let (max_density_error, mean_density_error) = density_errors;
        StepStats {
            step: self.step_count,
            time: self.time,
            dt,
            cfl_dt: dt,
            particle_count: self.positions.len(),
            kinetic_energy: self.kinetic_energy(),
            max_density_error,
            mean_density_error,
            divergence_iterations: 0,
            density_iterations: 0,
        }
    }

    /// Σ ½ m |v|², J.
    #[must_use]
    pub fn kinetic_energy(&self) -> f64 {
        let m = f64::from(self.params.mass);
        0.5 * m
            * self
                .velocities
                .par_chunks(LIGHT_RUN)
                .map(|vs| {
                    vs.iter()
                        .map(|v| f64::from(v.length_squared()))
                        .sum::<f64>()
                })
                .sum::<f64>()
    }

    /// Σ −m g·x, J (zero at the origin).
    #[must_use]
    pub fn potential_energy(&self) -> f64 {
        let m = f64::from(self.params.mass);
        let g = self.params.gravity.as_dvec3();
        -m * self
            .positions
            .par_iter()
            .map(|x| g.dot(x.as_dvec3()))
            .sum::<f64>()
    }

    fn density_errors(&self) -> (f32, f32) {
        if self.densities.is_empty() {
            return (0.0, 0.0);
        }
        let rho0 = self.params.rest_density;
        let (max, sum) = self
            .densities
            .par_iter()
            .map(|rho| {
                let e = ((rho - rho0) / rho0).max(0.0);
                (e, f64::from(e))
            })
            .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1 + b.1));
        (max, (sum / self.densities.len() as f64) as f32)
    }

    /// Pours every emitter's inflow since the last call (the steps actually taken).
    fn emit(&mut self) {
        if self.emitters.is_empty() {
            return;
        }
        let since = self.emitted_until;
        let elapsed = self.time - since;
        self.emitted_until = self.time;
        let before = self.positions.len();
        for e in &mut self.emitters {
            e.emit(
                since,
                elapsed,
                self.params.spacing,
                &mut self.positions,
                &mut self.velocities,
            );
        }
        let added = self.positions.len() - before;
        if added == 0 {
            return;
        }
        // Drop emitted particles that land inside a wall or on fluid already there.
        let blocked = blocked_emissions(
            &self.positions[..before],
            &self.positions[before..],
            EMITTER_CLEARANCE * self.params.spacing,
        );
        let mut kept = before;
        for i in before..self.positions.len() {
            if !blocked[i - before] && self.walls.distance(self.positions[i]) >= 0.0 {
                self.positions[kept] = self.positions[i];
                self.velocities[kept] = self.velocities[i];
                kept += 1;
            }
        }
        self.emissions_blocked += blocked.iter().filter(|b| **b).count();
        self.positions.truncate(kept);
        self.velocities.truncate(kept);
        let n = self.positions.len();
        self.accelerations.resize(n, Vec3::ZERO);
        self.densities.resize(n, self.params.rest_density);
        self.pressures.resize(n, 0.0);
        self.neighbor_records.resize(n, NeighborRecord::default());
        for _ in before..n {
            self.ids.push(self.next_id);
            self.next_id += 1;
        }
    }

    /// Keeps the Verlet lists valid: when some particle may have moved half the skin or more
    /// since the last build relative to the common drift (`moved_since_lists`; or particles were
    /// added, or a position is not finite), rebuilds the grid with the current positions,
    /// reorders the particle arrays along it and rebuilds the lists with radius r_e + skin.
    /// Otherwise the lists still hold every pair within r_e, and the boundary's candidates are
    /// refreshed when the absolute displacement (`moved_since_candidates`) reaches the same
    /// bound.
    fn update_neighbor_lists(&mut self) -> Result<(), SolverError> {
        // The lists' radius is the grid's cell size, r_e (1 + LIST_SKIN_RATIO): the fast path
        // of the grid's query (a radius above the cell size would scan more cells).
        let radius = self.grid.cell_size();
        let skin = radius - self.params.support_radius;
        // A relative margin of 2⁻¹⁰ covers the f32 rounding of positions and distances.
        let limit = 0.5 * skin * (1.0 - 1.0 / 1024.0);
        if self.lists.len() == self.positions.len() && self.moved_since_lists < limit {
            if self.moved_since_candidates >= limit {
                // The lists hold (relative motion), but a particle may have drifted `limit`
                // towards a wall since the boundary's candidates were chosen.
                self.boundary.refresh_candidates(&self.positions, limit);
                self.moved_since_candidates = 0.0;
            }
            return Ok(());
        }
        self.phase_times.list_builds += 1;
        self.grid.rebuild(&self.positions).map_err(grid_error)?;
        self.reorder()?;
        if self.method == SolverMethod::Wcsph && !self.continuity {
            // The density pass's sums come with the build (its walk has every r² of the
            // lists), so a step that rebuilds skips that pass. Measured on the peer scene
            // (22 k, t = 0.3 s, one thread, alternating binaries): density phase 0.86–1.02 →
            // 0.50–0.53 ms per step, each build 4.7–5.0 → 5.0–5.2 ms (AVX-512 walk).
            self.densities.resize(self.positions.len(), 0.0);
            self.lists.build_with_poly6_sums(
                &self.grid,
                radius,
                self.params.support_radius,
                &mut self.densities,
            );
            self.density_sums_fresh = true;
        } else {
            self.lists.build(&self.grid, radius);
        }
        self.boundary.refresh_candidates(&self.positions, limit);
        // The lists are all the step needs of the grid; the displacement bound replaces its
        // copy of the positions (`moved_since_lists`): ≈ 20 bytes per particle not held.
        self.grid.clear();
        self.moved_since_lists = 0.0;
        self.moved_since_candidates = 0.0;
        Ok(())
    }

    /// Permutes every per-particle array into the order of the grid just rebuilt, so that
    /// neighbours sit close in memory, and tells the grid.
    fn reorder(&mut self) -> Result<(), SolverError> {
        self.grid.reorder(&mut self.positions).map_err(grid_error)?;
        self.grid
            .reorder(&mut self.velocities)
            .map_err(grid_error)?;
        self.grid.reorder(&mut self.ids).map_err(grid_error)?;
        if self.continuity {
            self.grid.reorder(&mut self.densities).map_err(grid_error)?;
            self.wall_densities.resize(self.positions.len(), f32::NAN);
            self.grid
                .reorder(&mut self.wall_densities)
                .map_err(grid_error)?;
        }
        self.grid.mark_reordered();
        Ok(())
    }

    /// The positions into the records (p/ρ² set to 0): aligned 16-byte loads for the pair sums
    /// (the pressure pass, or DFSPH's factor pass, fills in the rest of each record).
    fn positions_into_records(&mut self) {
        self.neighbor_records
            .par_chunks_mut(LIGHT_RUN)
            .zip(self.positions.par_chunks(LIGHT_RUN))
            .for_each(|(records, xs)| {
                for (record, x) in records.iter_mut().zip(xs) {
                    record.position_term = x.extend(0.0);
                }
            });
    }

    /// The density sum's constants: m W_poly6(0) (kg/m³) and 1/r_e² (1/m²).
    fn density_constants(&self) -> (f32, f32) {
        let support = f64::from(self.params.support_radius);
        (
            self.params.mass * self.density_kernel.value_from_squared(0.0),
            (1.0 / (support * support)) as f32,
        )
    }

    /// Eq. 5 (the fluid's part; [`Boundary::add_density`] adds eq. 21's wall term after it):
    /// ρ_i = Σ_j m W_poly6(x_i − x_j).
    ///
    /// Without branches: W_poly6 = W(0) t³ with t = max(1 − r²/r_e², 0) (eq. 18), so the pairs
    /// in the lists' skin (r ≥ r_e) add exactly 0.
    fn compute_densities(&mut self) {
        let (scale, inv_support2) = self.density_constants();
        self.positions_into_records();
        if std::mem::take(&mut self.density_sums_fresh) {
            self.densities.par_chunks_mut(LIGHT_RUN).for_each(|rhos| {
                for rho in rhos {
                    *rho *= scale;
                }
            });
            return;
        }
        let lists = &self.lists;
        let sums = self.pair_sums;
        let records = &self.neighbor_records[..];
        for_each_particle(
            &mut self.densities,
            || (),
            |(), i, rho| {
                *rho = scale * sums.density(records, i, CheckedRow::of(lists, i), inv_support2);
            },
        );
    }

    /// Eq. 12: p_i = k (ρ_i − ρ0), optionally clamped at 0; also completes each particle's
    /// [`NeighborRecord`] for the force pass (p/ρ², velocity, ρ). Returns the step's density errors (max and mean of
    /// max(ρ_i − ρ0, 0)/ρ0, as [`Simulation::density_errors`]), computed in the same pass.
    fn compute_pressures(&mut self) -> (f32, f32) {
        let k = self.params.stiffness;
        let rho0 = self.params.rest_density;
        let clamp = self.clamp_negative_pressure;
        let n = self.densities.len();
        let runs: Vec<(f32, f64)> = self
            .pressures
            .par_chunks_mut(LIGHT_RUN)
            .zip(self.neighbor_records.par_chunks_mut(LIGHT_RUN))
            .zip(self.densities.par_chunks(LIGHT_RUN))
            .zip(self.velocities.par_chunks(LIGHT_RUN))
            .map(|(((ps, records), rhos), vs)| {
                let (mut max, mut sum) = (0.0f32, 0.0f64);
                for (((p, record), rho), v) in ps.iter_mut().zip(records).zip(rhos).zip(vs) {
                    let value = k * (rho - rho0);
                    *p = if clamp { value.max(0.0) } else { value };
                    // The position half was written by the density pass (positions unchanged
                    // since).
                    record.position_term.w = *p / (rho * rho);
                    record.velocity_density = v.extend(*rho);
                    let e = ((rho - rho0) / rho0).max(0.0);
                    max = max.max(e);
                    sum += f64::from(e);
                }
                (max, sum)
            })
            .collect();
        // The runs' sums in order: the same mean on any number of threads.
        let (max, sum) = runs
            .iter()
            .fold((0.0f32, 0.0f64), |a, b| (a.0.max(b.0), a.1 + b.1));
        if n == 0 {
            (0.0, 0.0)
        } else {
            (max, (sum / n as f64) as f32)
        }
    }

    /// The boundary's step-independent wall accelerations, added to the fluid pass's
    /// ([`Simulation::fluid_pair_forces`]): the second half of the force computation.
    fn add_wall_accelerations(&mut self) {
        let fluid = FluidState {
            positions: &self.positions,
            velocities: &self.velocities,
            densities: &self.densities,
            pressures: &self.pressures,
        };
        self.boundary
            .add_acceleration(fluid, &mut self.accelerations);
    }

    /// The fluid pass of the forces: the pressure force (eq. 11's role), eq. 17 (viscosity,
    /// skipped when μ = 0) and gravity, with the viscosity terms the scene uses compiled in
    /// ([`Simulation::fluid_forces`]); the boundary's wall terms follow
    /// ([`Simulation::add_wall_accelerations`]).
    ///
    /// Pressure: a_i = −Σ_j m (p_i/ρ_i² + p_j/ρ_j²) ∇W_spiky(x_i − x_j) (Monaghan 1992), not
    /// eq. 11 as printed. Eq. 11 (Müller 2003) reproduces only half the pressure gradient inside
    /// uniform fluid: there Σ_j (m/ρ_j) ∇W_ij = 0, so −Σ_j m (p_i + p_j)/(2ρ_j) ∇W_ij ≈ −½∇p,
    /// and a tank at rest settles at twice the hydrostatic pressure (measured: 1.8–3.8 × ρ g H
    /// on the floor of the hydrostatic test tank). Both forms are antisymmetric in i, j (momentum
    /// is conserved); Monaghan's gives ∇p/ρ.
    ///
    /// Viscosity (eq. 17 divided by ρ_i): a_i = (μ/ρ_i) Σ_j m (v_j − v_i)/ρ_j ∇²W_visc.
    fn fluid_pair_forces(&mut self) {
        match (
            self.params.viscosity > 0.0,
            self.params.artificial_viscosity > 0.0,
        ) {
            (false, false) => self.fluid_forces::<false, false>(),
            (true, false) => self.fluid_forces::<true, false>(),
            (false, true) => self.fluid_forces::<false, true>(),
            (true, true) => self.fluid_forces::<true, true>(),
        }
    }

    /// The fluid–fluid pair terms of [`Simulation::fluid_pair_forces`] plus gravity, with
    /// the viscosity (eq. 17) and Monaghan's artificial viscosity compiled in only when used.
    ///
    /// Artificial viscosity (Monaghan 1992, eq. 4.1 there): for approaching pairs
    /// (v_ij · x_ij < 0) Π_ij = −α c h (v_ij · x_ij) / (ρ̄_ij (|x_ij|² + 0.01 h²)), h = r_e/2,
    /// ρ̄_ij = (ρ_i + ρ_j)/2, added to the pressure factor: a_i −= Σ_j m Π_ij ∇W_spiky.
    fn fluid_forces<const VISCOUS: bool, const ARTIFICIAL: bool>(&mut self) {
        let m = self.params.mass;
        // The pressure (and artificial viscosity) sum is scaled by 1/λ, the viscosity sum is not.
        let m_pressure = m * self.params.gradient_correction;
        let mu = self.params.viscosity;
        let g = self.params.gravity;
        let artificial_scale = artificial_viscosity_scale(
            self.params.artificial_viscosity,
            self.params.speed_of_sound,
            self.params.support_radius,
        );
        let softening = artificial_viscosity_softening(self.params.support_radius);
        let lists = &self.lists;
        let records = &self.neighbor_records[..];
        let sums = self.pair_sums;
        // Without branches (eqs. 19, 20): ∇W_spiky = W'(0) t² r̂ and ∇²W_visc = ∇²W(0) t with
        // t = max(1 − r/r_e, 0), so the pairs in the lists' skin (r ≥ r_e) add exactly 0. The
        // constant factors are applied once per particle.
        let constants = ForceConstants {
            inv_support: (1.0 / f64::from(self.params.support_radius)) as f32,
            artificial_scale,
            softening,
        };
        let pressure_scale = -self.pressure_kernel.derivative(0.0) * m_pressure;
        let viscosity_scale = self.viscosity_kernel.laplacian(0.0) * mu * m;
        for_each_particle(
            &mut self.accelerations,
            || (),
            |(), i, a| {
                let f = sums.forces::<VISCOUS, ARTIFICIAL>(
                    records,
                    i,
                    CheckedRow::of(lists, i),
                    &constants,
                );
                *a = if VISCOUS {
                    let rho_i = records[i].velocity_density.w;
                    f.pressure * pressure_scale + f.viscosity * (viscosity_scale / rho_i) + g
                } else {
                    f.pressure * pressure_scale + g
                };
            },
        );
    }

    /// One pass before the integrator: checks that every acceleration, velocity, position and
    /// density is finite and returns (max_i |v_i|², max_i |a_i|²) for the time step.
    ///
    /// # Errors
    /// [`SolverError::NonFinite`] naming the first particle with a non-finite value, and which.
    fn finite_extremes(&self) -> Result<(f32, f32), SolverError> {
        let (v2, a2, all_finite) = self
            .velocities
            .par_chunks(LIGHT_RUN)
            .zip(self.accelerations.par_chunks(LIGHT_RUN))
            .zip(self.positions.par_chunks(LIGHT_RUN))
            .zip(self.densities.par_chunks(LIGHT_RUN))
            .map(|(((v, a), x), rho)| {
                let (mut v2, mut a2) = (0.0f32, 0.0f32);
                // Any non-finite value makes the sum non-finite (NaN stays NaN, ±∞ stays ±∞ or
                // meets ∓∞ in a NaN); finite values whose sum overflows only send the exact
                // search below to find none.
                let mut sum = 0.0f32;
                for k in 0..v.len() {
                    v2 = v2.max(v[k].length_squared());
                    a2 = a2.max(a[k].length_squared());
                    sum += (v[k] + a[k] + x[k]).element_sum() + rho[k];
                }
                (v2, a2, sum.is_finite())
            })
            .reduce(
                || (0.0f32, 0.0f32, true),
                |x, y| (x.0.max(y.0), x.1.max(y.1), x.2 && y.2),
            );
        if all_finite {
            return Ok((v2, a2));
        }
        let x = &self.positions;
        let rho = &self.densities;
        let Some(i) = (0..x.len()).into_par_iter().find_first(|&i| {
            !(self.accelerations[i].is_finite()
                && self.velocities[i].is_finite()
                && x[i].is_finite()
                && rho[i].is_finite())
        }) else {
            return Ok((v2, a2));
        };
        let cause = if !self.densities[i].is_finite() {
            format!("density {}", self.densities[i])
        } else if !self.accelerations[i].is_finite() {
            format!(
                "acceleration {} (pressure {}, density {})",
                self.accelerations[i], self.pressures[i], self.densities[i]
            )
        } else if !self.velocities[i].is_finite() {
            format!("velocity {}", self.velocities[i])
        } else {
            format!("position {}", self.positions[i])
        };
        Err(SolverError::NonFinite {
            step: self.step_count,
            particle: i,
            cause,
        })
    }

    /// CFL: Δt = cfl · min(Δx / (c + v_max), √(Δx / a_max), ρ0 Δx² / (2 μ)), within
    /// [min_dt, max_dt], shortened to land on `target`; `v2` and `a2` are max |v|² and max |a|².
    /// Returns the step to take and the unshortened one.
    fn time_step(&self, target: f64, v2: f32, a2: f32) -> Result<(f32, f32), SolverError> {
        let dx = self.params.spacing;
        let (v_max, a_max) = (v2.sqrt(), a2.sqrt());
        let mut dt = dx / (self.params.speed_of_sound + v_max);
        if a_max > 0.0 {
            dt = dt.min((dx / a_max).sqrt());
        }
        let cfl_dt = self.bounded_time_step(dt, v_max, a_max)?;
        let remaining = target - self.time;
        let dt = if remaining < f64::from(cfl_dt) {
            remaining.max(0.0) as f32
        } else {
            cfl_dt
        };
        Ok((dt, cfl_dt))
    }

    /// The step `dt` of the speed and acceleration conditions (s, +∞ for none) bounded by the
    /// viscous condition ρ0 Δx² / (2 μ), times the Courant number, within [min_dt, max_dt].
    fn bounded_time_step(&self, mut dt: f32, v_max: f32, a_max: f32) -> Result<f32, SolverError> {
        let t = &self.scene.time;
        let dx = self.params.spacing;
        if self.params.viscosity > 0.0 {
            dt = dt.min(self.params.rest_density * dx * dx / (2.0 * self.params.viscosity));
        }
        dt = (dt * t.cfl).min(t.max_dt);
        if !dt.is_finite() || dt < t.min_dt {
            return Err(SolverError::TimeStepTooSmall {
                step: self.step_count,
                dt,
                min_dt: t.min_dt,
                max_speed: v_max,
                max_acceleration: a_max,
            });
        }
        Ok(dt)
    }

    /// Symplectic Euler (kick-drift): v ← v + a Δt, then x ← x + v Δt. Every value was checked
    /// finite by [`Simulation::finite_extremes`] first, so a non-finite one leaves the state
    /// untouched. Returns how far the drift moved the particles ([`Drift`], with the common
    /// velocity [`Simulation::drift_center`]).
    fn integrate(&mut self, dt: f32) -> Drift {
        self.density_sums_fresh = false;
        let common = self.drift_center * dt;
        let drift = self
            .velocities
            .par_chunks_mut(LIGHT_RUN)
            .zip(self.positions.par_chunks_mut(LIGHT_RUN))
            .zip(self.accelerations.par_chunks(LIGHT_RUN))
            .map(|((vs, xs), accelerations)| {
                let mut extent = DriftExtent::EMPTY;
                for ((v, x), a) in vs.iter_mut().zip(xs.iter_mut()).zip(accelerations) {
                    *v += *a * dt;
                    let step = *v * dt;
                    *x += step;
                    extent.add(*v, step, common);
                }
                extent
            })
            .reduce(|| DriftExtent::EMPTY, DriftExtent::merge);
        extent_drift(drift)
    }

    /// Replaces the particle state (to resume a recorded run): `positions` and `velocities` must
    /// have equal lengths and finite values. Particle ids restart from 0 in the given order.
    ///
    /// # Errors
    /// [`SolverError::Restore`] for mismatched lengths, non-finite values or a negative time.
    pub fn restore_state(
        &mut self,
        time: f64,
        positions: &[Vec3],
        velocities: &[Vec3],
    ) -> Result<(), SolverError> {
        if positions.len() != velocities.len() {
            return Err(SolverError::Restore(format!(
                "{} positions but {} velocities",
                positions.len(),
                velocities.len()
            )));
        }
        if !(time.is_finite() && time >= 0.0) {
            return Err(SolverError::Restore(format!("time {time} must be ≥ 0")));
        }
        if let Some(i) = positions
            .iter()
            .zip(velocities)
            .position(|(x, v)| !(x.is_finite() && v.is_finite()))
        {
            return Err(SolverError::Restore(format!(
                "particle {i} has a non-finite position or velocity"
            )));
        }
        let n = positions.len();
        self.positions = positions.to_vec();
        self.velocities = velocities.to_vec();
        self.accelerations = vec![Vec3::ZERO; n];
        self.densities = vec![self.params.rest_density; n];
        self.pressures = vec![0.0; n];
        self.neighbor_records = vec![NeighborRecord::default(); n];
        self.ids = (0..n as u32).collect();
        self.next_id = n as u32;
        self.moved_since_lists = f32::INFINITY;
        self.moved_since_candidates = f32::INFINITY;
        self.density_sums_fresh = false;
        self.density_step = 0.0;
        if self.continuity {
            self.wall_densities = vec![f32::NAN; n];
        }
        // Emitters resume from the restored time as if they had run until then.
        for e in &mut self.emitters {
            e.advanced = 0.0;
        }
        self.emitted_until = time;
        self.time = time;
        Ok(())
    }

    /// Replaces the densities after [`Simulation::restore_state`] (kg/m³, one per restored
    /// particle, in the same order): the continuity density (`solver.density = "continuity"`)
    /// is part of the state, so a resumed run continues from the recorded densities. The
    /// summed densities are recomputed every step whatever this sets.
    ///
    /// # Errors
    /// [`SolverError::Restore`] for a length other than the particle count or a density that
    /// is not finite and positive.
    pub fn restore_densities(&mut self, densities: &[f32]) -> Result<(), SolverError> {
        if densities.len() != self.positions.len() {
            return Err(SolverError::Restore(format!(
                "{} densities for {} particles",
                densities.len(),
                self.positions.len()
            )));
        }
        if let Some(i) = densities.iter().position(|r| !(r.is_finite() && *r > 0.0)) {
            return Err(SolverError::Restore(format!(
                "particle {i} has density {}: must be finite and > 0",
                densities[i]
            )));
        }
        self.densities.copy_from_slice(densities);
        Ok(())
    }

    /// Simulated time, s.
    #[must_use]
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Steps taken.
    #[must_use]
    pub fn step_count(&self) -> u64 {
        self.step_count
    }
    /// Fluid particles.
    #[must_use]
    pub fn particle_count(&self) -> usize {
        self.positions.len()
    }
    /// Positions, m. The order changes when arrays are reordered for locality; use
    /// [`Simulation::particle_ids`] to follow particles.
    #[must_use]
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }
    /// Velocities, m/s.
    #[must_use]
    pub fn velocities(&self) -> &[Vec3] {
        &self.velocities
    }
    /// Densities at the start of the last step (fluid and wall terms), kg/m³.
    #[must_use]
    pub fn densities(&self) -> &[f32] {
        &self.densities
    }
    /// Pressures at the start of the last step, Pa.
    #[must_use]
    pub fn pressures(&self) -> &[f32] {
        &self.pressures
    }
    /// A stable id per particle (creation order), following reordering.
    #[must_use]
    pub fn particle_ids(&self) -> &[u32] {
        &self.ids
    }
    /// The scene being simulated.
    #[must_use]
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    /// The parameters actually used (mass, stiffness, support radius, …).
    #[must_use]
    pub fn parameters(&self) -> &ResolvedParameters {
        &self.params
    }
    /// Particles generated inside a wall at start-up and removed.
    #[must_use]
    pub fn removed_inside_walls(&self) -> usize {
        self.removed_inside_walls
    }
    /// Particles the emitters did not place so far because fluid already held their spot (a
    /// particle closer than [`EMITTER_CLEARANCE`] Δx): an inlet under the surface, e.g. of a
    /// closed container that has filled up.
    #[must_use]
    pub fn emissions_blocked(&self) -> usize {
        self.emissions_blocked
    }
    /// Boundary particles of the particle boundary model (0 for wall weights).
    #[must_use]
    pub fn boundary_particle_count(&self) -> usize {
        self.boundary.boundary_particle_count()
    }
    /// The boundary model's name.
    #[must_use]
    pub fn boundary_name(&self) -> &'static str {
        self.boundary.name()
    }
    /// The walls' signed distance at `p` (m, > 0 in the fluid; +∞ without walls).
    #[must_use]
    pub fn wall_distance(&self, p: Vec3) -> f32 {
        self.walls.distance(p)
    }
    /// Heap bytes the simulation holds: the particle arrays, the neighbour lists, the grid (with
    /// the buffers both keep for their next rebuild) and the boundary model (its samples or
    /// near-wall caches). The walls' fields are not counted (a baked field is shared, and
    /// reported by `wall-sdf`).
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        let vec3 = size_of::<Vec3>();
        let per = self.positions.capacity() * vec3
            + self.velocities.capacity() * vec3
            + self.accelerations.capacity() * vec3
            + self.densities.capacity() * 4
            + (self.wall_densities.capacity() + self.wall_densities_now.capacity()) * 4
            + self.pressures.capacity() * 4
            + self.neighbor_records.capacity() * size_of::<NeighborRecord>()
            + self.ids.capacity() * 4
            + self.dfsph.memory_bytes();
        // The neighbour lists and the grid they are built from, with their kept buffers.
        per + self.lists.memory_bytes() + self.grid.memory_bytes() + self.boundary.memory_bytes()
    }
}

/// An emitted particle closer than this many spacings to a fluid particle is not placed: its
/// spot is taken. The inflow's own previous layer sits one spacing downstream, so an open inlet
/// is never blocked. Without the check an inlet under the surface kept adding particles onto the
/// fluid (measured: a 10 m/s jet filling a closed 0.4 m box, worst compression 38 % under
/// WCSPH, 42 % under DFSPH by 0.5 s).
pub const EMITTER_CLEARANCE: f32 = 0.75;

/// For each of `new` (m), whether some particle of `existing` lies closer than `clearance`
/// (m): one parallel pass over the existing particles, testing only those in the box around
/// the new ones.
fn blocked_emissions(existing: &[Vec3], new: &[Vec3], clearance: f32) -> Vec<bool> {
    let mut blocked = vec![false; new.len()];
    let Some(first) = new.first() else {
        return blocked;
    };
    let (lo, hi) = new
        .iter()
        .fold((*first, *first), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let (lo, hi) = (lo - Vec3::splat(clearance), hi + Vec3::splat(clearance));
    let clearance2 = clearance * clearance;
    let hits: Vec<u32> = existing
        .par_iter()
        .filter(|p| p.cmpge(lo).all() && p.cmple(hi).all())
        .flat_map_iter(|p| {
            new.iter()
                .enumerate()
                .filter(move |(_, q)| p.distance_squared(**q) < clearance2)
                .map(|(k, _)| k as u32)
        })
        .collect();
    for k in hits {
        blocked[k as usize] = true;
    }
    blocked
}

/// The largest step of the f32 positions anywhere in the scene, as a share of the spacing.
/// Measured (the embedded dam break, Δx = 2 cm, 0.3 s, translated by (d, d/2, d/4); f32 step at
/// the far corner / Δx, worst compression, kinetic energy): at the origin 1.2 %, 212.2 J;
/// d = 1 km (0.003) 1.7 %, 211.8 J; 2 km (0.006) 2.6 %, 211.1 J; 3 km (0.012) 5 % of the
/// particles lost at the start (the lattice rounds into the walls), 3.4 %; 5 km (0.024) 5.8 %,
/// 249 J; 10 km (0.049) 8 % lost, 10.6 %, 357 J.
const MAX_POSITION_STEP_SHARE: f32 = 0.005;

/// Refuses a scene placed so far from the origin (relative to its spacing) that f32 positions
/// cannot resolve the particles' motion: `extent` is the box of the fluid, the emitters and the
/// finite walls, m.
fn check_precision(extent: (Vec3, Vec3), spacing: f32) -> Result<(), SolverError> {
    let far = extent.0.abs().max(extent.1.abs()).max_element();
    if !far.is_finite() {
        return Ok(());
    }
    // The gap from `far` to the next f32: the coarsest step of any coordinate in the box.
    let step = f32::from_bits(far.to_bits() + 1) - far;
    if step > MAX_POSITION_STEP_SHARE * spacing {
        return Err(SolverError::invalid(
            "fluid.spacing",
            spacing,
            format!(
                "the scene reaches {far} m from the origin, where f32 positions step by \
                 {step:.2e} m, more than {MAX_POSITION_STEP_SHARE} of the spacing: translate \
                 the fluid, emitters and walls towards the origin (or coarsen the spacing)"
            ),
        ));
    }
    Ok(())
}

/// Moves the particles that start closer than `rest` (m) to a wall out to `rest` along the
/// field's normal (three passes, for edges and corners; `rest = 0` does nothing): the start-up
/// counterpart of eq. 26's push, which during the run acts only on deep penetrations when the
/// wall's mirrored pressure holds the fluid (`boundary::MIRRORED_PUSH_SHARE`).
fn move_out_to_rest_distance(positions: &mut [Vec3], walls: &walls::Walls, rest: f32) {
    let Some(field) = &walls.field else {
        return;
    };
    if rest <= 0.0 {
        return;
    }
    positions.par_iter_mut().for_each(|x| {
        for _ in 0..3 {
            let (d, n) = field.distance_and_normal(*x);
            if d >= rest || d.is_nan() {
                break;
            }
            *x += n * (rest - d);
        }
    });
}

fn grid_error(e: sph_grid::GridError) -> SolverError {
    SolverError::Grid(e.to_string())
}

/// The lattice origin shared by fluid blocks and boundary particles: the first block's corner
/// plus half a spacing (so a container wall flush with the block has its first boundary layer
/// half a spacing behind the wall, mirroring the first fluid layer).
fn lattice_origin(scene: &Scene) -> Vec3 {
    let corner = scene
        .fluid_blocks
        .first()
        .map_or(Vec3::ZERO, |b| Vec3::from(b.min));
    corner + Vec3::splat(0.5 * scene.fluid.spacing)
}

/// v_max for `speed_of_sound = "auto"`: the largest of √(2 g H), the initial fluid speeds and the
/// emitter speeds. H runs along gravity from the lowest point (fluid, emitter or wall surface near
/// the fluid) to the highest fluid or emitter point.
fn reference_speed(scene: &Scene, positions: &[Vec3], walls: &walls::Walls, gravity: Vec3) -> f32 {
    let g = gravity.length();
    let mut v_max: f32 = 0.0;
    if g > 0.0 {
        let up = -gravity / g;
        let mut top = f32::NEG_INFINITY;
        let mut bottom = f32::INFINITY;
        for x in positions {
            top = top.max(up.dot(*x));
        }
        for e in &scene.emitters {
            top = top.max(up.dot(Vec3::from(e.center)));
        }
        // The lowest corner of the box around the fluid, emitters and finite walls.
        let (lo, hi) = walls.extent;
        for corner in 0..8u32 {
            let pick = |bit: u32, a: f32, b: f32| if corner & bit == 0 { a } else { b };
            let c = Vec3::new(
                pick(1, lo.x, hi.x),
                pick(2, lo.y, hi.y),
                pick(4, lo.z, hi.z),
            );
            bottom = bottom.min(up.dot(c));
        }
        let height = (top - bottom).max(0.0);
        v_max = (2.0 * g * height).sqrt();
    }
    for b in &scene.fluid_blocks {
        v_max = v_max.max(Vec3::from(b.velocity).length());
    }
    for s in &scene.fluid_spheres {
        v_max = v_max.max(Vec3::from(s.velocity).length());
    }
    for e in &scene.emitters {
        v_max = v_max.max(e.speed);
    }
    v_max
}

/// The boundary of a scene without walls: contributes nothing.
struct NoWalls;

impl Boundary for NoWalls {
    fn name(&self) -> &'static str {
        "none"
    }
    fn boundary_particle_count(&self) -> usize {
        0
    }
    fn memory_bytes(&self) -> usize {
        0
    }
    fn update(&mut self, _positions: &[Vec3]) {}
    fn add_density(&self, _positions: &[Vec3], _densities: &mut [f32]) {}
    fn add_acceleration(&self, _fluid: FluidState<'_>, _accelerations: &mut [Vec3]) {}
    fn density_gradients(&self) -> WallGradients<'_> {
        WallGradients::default()
    }
    fn add_non_pressure_acceleration(&self, _fluid: FluidState<'_>, _accelerations: &mut [Vec3]) {}
    fn pressure_gradient_share(&self) -> f32 {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{FluidBlock, Wall};

    /// A block of fluid from the origin to `block_max` at Δx = 2 cm in a 0.6 × 0.4 × 0.1 m tank,
    /// stepped by `method`: a small dam break.
    fn dam_break(block_max: [f32; 3], method: SolverMethod) -> Scene {
        let mut scene = Scene::default();
        scene.fluid.spacing = 0.02;
        scene.solver.method = method;
        scene
            .fluid_blocks
            .push(FluidBlock::new([0.0; 3], block_max));
        scene
            .walls
            .push(Wall::cuboid([0.0; 3], [0.6, 0.4, 0.1], true));
        scene
    }

    /// A non-finite value stops the step before it changes the state, naming the step, the
    /// first such particle and what was not finite; finite values whose check sum overflows
    /// (the finite check's fast path) are not reported.
    #[test]
    fn a_non_finite_value_stops_the_step_naming_it() {
        for method in [SolverMethod::Wcsph, SolverMethod::Dfsph] {
            let scene = dam_break([0.16, 0.16, 0.1], method);
            let mut sim = Simulation::new(&scene).expect("scene builds");
            sim.step().expect("stable step");
            // Finite, but the fast check's sum of the components overflows to +∞.
            let k = sim.particle_count() / 3;
            let (x_k, v_k) = (sim.positions[k], sim.velocities[k]);
            sim.positions[k].x = f32::MAX;
            sim.velocities[k].x = f32::MAX;
            assert!(sim.finite_extremes().is_ok(), "{method:?}");
            (sim.positions[k], sim.velocities[k]) = (x_k, v_k);
            // Two NaN velocities: the step stops before it moves anything.
            let (first, second) = (sim.particle_count() / 2, sim.particle_count() - 1);
            sim.velocities[second].y = f32::NAN;
            sim.velocities[first].z = f32::NAN;
            let steps = sim.step_count();
            let before = sim.positions.clone();
            let err = sim.step().expect_err("a NaN velocity stops the step");
            match &err {
                SolverError::NonFinite {
                    step,
                    particle,
                    cause,
                } => {
                    assert_eq!(*step, steps, "{method:?}");
                    // The NaN velocities reach their neighbours' accelerations in the force
                    // pass: the first particle with any non-finite value is named.
                    let expected = (0..sim.particle_count())
                        .find(|&i| {
                            !(sim.positions[i].is_finite()
                                && sim.velocities[i].is_finite()
                                && sim.accelerations[i].is_finite()
                                && sim.densities[i].is_finite())
                        })
                        .expect("a non-finite value");
                    assert!(expected <= first, "{method:?}");
                    assert_eq!(*particle, expected, "{method:?}: {err}");
                    assert!(
                        cause.starts_with("acceleration") || cause.starts_with("velocity"),
                        "{method:?}: {err}"
                    );
                }
                other => panic!("{method:?}: {other}"),
            }
            assert_eq!(sim.step_count(), steps, "{method:?}: no step counted");
            assert_eq!(sim.positions, before, "{method:?}: positions untouched");
        }
    }

    /// The phase times count every step of both solvers, cover the steps' wall time (the
    /// phases are consecutive laps of one clock, so their sum is at most the time the steps
    /// took), charge every phase of a walled dam break, and start again from zero on reset.
    #[test]
    fn phase_times_cover_the_steps() {
        for method in [SolverMethod::Wcsph, SolverMethod::Dfsph] {
            let scene = dam_break([0.16, 0.16, 0.1], method);
            let mut sim = Simulation::new(&scene).expect("scene builds");
            assert_eq!(*sim.phase_times(), PhaseTimes::default());
            let started = std::time::Instant::now();
            for _ in 0..8 {
                sim.step().expect("stable step");
            }
            let elapsed = started.elapsed();
            let t = *sim.phase_times();
            assert_eq!(t.steps, 8, "{method:?}");
            assert!(
                t.list_builds >= 1 && t.list_builds <= 8,
                "{method:?}: {t:?}"
            );
            assert!(t.total() <= elapsed, "{method:?}: {t:?} in {elapsed:?}");
            for (name, phase) in [
                ("lists", t.neighbor_lists),
                ("boundary", t.boundary),
                ("density", t.density),
                ("pressure", t.pressure),
                ("forces", t.forces),
                ("integrate", t.integrate),
            ] {
                assert!(
                    phase > std::time::Duration::ZERO,
                    "{method:?}: {name} {t:?}"
                );
            }
            sim.reset_phase_times();
            assert_eq!(*sim.phase_times(), PhaseTimes::default());
            sim.step().expect("stable step");
            assert_eq!(sim.phase_times().steps, 1);
        }
    }

    /// A run's state does not depend on the number of threads: the passes write each
    /// particle's own values, the wall scatters run in particle order, the reductions that steer
    /// the run are maxima or ordered sums. Checked bit for bit on pools of 1, 2 and 3 threads
    /// for both solvers and both boundary models (a step called inside `ThreadPool::install`
    /// runs on that pool).
    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        for method in [SolverMethod::Wcsph, SolverMethod::Dfsph] {
            for boundary in [BoundaryMethod::WallWeights, BoundaryMethod::Particles] {
                let mut scene = dam_break([0.16, 0.16, 0.1], method);
                scene.boundary.method = boundary;
                let run = |threads: usize| {
                    let pool = rayon::ThreadPoolBuilder::new()
                        .num_threads(threads)
                        .build()
                        .expect("a thread pool");
                    pool.install(|| {
                        assert_eq!(rayon::current_num_threads(), threads);
                        let mut sim = Simulation::new(&scene).expect("scene builds");
                        for _ in 0..12 {
                            sim.step().expect("stable step");
                        }
                        let bits = |v: &[Vec3]| -> Vec<[u32; 3]> {
                            v.iter()
                                .map(|x| [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()])
                                .collect()
                        };
                        (
                            bits(sim.positions()),
                            bits(sim.velocities()),
                            sim.particle_ids().to_vec(),
                            sim.time().to_bits(),
                        )
                    })
                };
                let one = run(1);
                for threads in [2, 3] {
                    assert!(
                        run(threads) == one,
                        "{method:?}, {boundary:?}: {threads} threads differ from 1"
                    );
                }
            }
        }
    }

    /// The lists' displacement bound is reset by what moves particles outside the steps: after
    /// `restore_state` (here with the particles in reverse order and shifted by 1.5 skins, so
    /// the old lists are wrong in both index and distance) the next list update rebuilds them,
    /// and they hold every pair within r_e again.
    #[test]
    fn restored_state_rebuilds_the_lists() {
        let scene = dam_break([0.16, 0.16, 0.1], SolverMethod::Wcsph);
        let mut sim = Simulation::new(&scene).expect("scene builds");
        for _ in 0..5 {
            sim.step().expect("stable step");
        }
        let skin = sim.grid.cell_size() - sim.params.support_radius;
        let shift = Vec3::new(1.5 * skin, 0.0, 0.0);
        let positions: Vec<Vec3> = sim.positions.iter().rev().map(|x| *x + shift).collect();
        let velocities: Vec<Vec3> = sim.velocities.iter().rev().copied().collect();
        sim.restore_state(sim.time(), &positions, &velocities)
            .expect("valid state");
        assert_eq!(sim.moved_since_lists, f32::INFINITY);
        sim.update_neighbor_lists().expect("lists update");
        assert_eq!(sim.moved_since_lists, 0.0, "rebuilt");
        let support = sim.params.support_radius;
        let x = &sim.positions;
        for i in 0..x.len() {
            let row = sim.lists.neighbors(i);
            for j in 0..x.len() {
                if x[i].distance_squared(x[j]) < support * support {
                    assert!(row.contains(j as u32), "pair ({i}, {j}) is missing");
                }
            }
        }
        sim.step().expect("stable step after the restore");
    }

    /// The lists' bound is on relative motion: a block coasting at 1.5 m/s (no gravity) keeps
    /// the lists of its first step while it moves several skins (the largest displacement
    /// alone would rebuild them every few steps), and every pair within r_e stays in them
    /// (brute force). As it goes on into the tank's wall the walls' candidates follow it
    /// (refreshed on the absolute displacement, also between list builds): each step's wall
    /// density terms equal a full lookup's, bit for bit.
    #[test]
    fn a_coasting_block_keeps_its_lists_and_its_wall_terms() {
        let mut scene = Scene::default();
        scene.fluid.spacing = 0.02;
        scene.fluid.gravity = [0.0; 3];
        let mut block = FluidBlock::new([0.7, 0.1, 0.1], [0.9, 0.3, 0.3]);
        block.velocity = [1.5, 0.0, 0.0];
        scene.fluid_blocks.push(block);
        scene
            .walls
            .push(Wall::cuboid([0.0; 3], [1.0, 0.4, 0.4], true));
        let mut sim = Simulation::new(&scene).expect("scene builds");
        // Never stepped: its wall weights hold no candidates and look at every particle.
        let mut full_lookup = Simulation::new(&scene).expect("scene builds");
        let support = sim.params.support_radius;
        let skin = sim.grid.cell_size() - support;
        let n = sim.particle_count();
        sim.step().expect("stable step");
        let start = sim.positions.clone();
        let mut travelled = 0.0f32;
        let (mut rebuilt, mut coasting_rebuilds, mut refreshed_alone, mut wall_steps) =
            (0, 0, 0, 0);
        while wall_steps < 30 {
            sim.step().expect("stable step");
            sim.update_neighbor_lists().expect("lists update");
            let x = &sim.positions;
            if sim.moved_since_lists == 0.0 {
                rebuilt += 1;
            } else if sim.moved_since_candidates == 0.0 {
                refreshed_alone += 1;
            }
            if rebuilt == 0 {
                travelled = x
                    .iter()
                    .zip(&start)
                    .map(|(a, b)| a.distance(*b))
                    .fold(0.0, f32::max);
            }
            if travelled < 6.0 * skin {
                coasting_rebuilds = rebuilt;
            }
            for i in 0..n {
                let row = sim.lists.neighbors(i);
                for j in 0..n {
                    if x[i].distance_squared(x[j]) < support * support {
                        assert!(row.contains(j as u32), "pair ({i}, {j}) is missing");
                    }
                }
            }
            let wall_terms = |boundary: &mut dyn Boundary| {
                boundary.update(x);
                let mut terms = vec![0.0; n];
                boundary.add_density(x, &mut terms);
                terms
            };
            let want = wall_terms(&mut *full_lookup.boundary);
            assert!(wall_terms(&mut *sim.boundary) == want, "wall terms differ");
            wall_steps += usize::from(want.iter().any(|&t| t > 0.0));
        }
        assert!(travelled >= 6.0 * skin, "coasted {travelled} m");
        assert_eq!(coasting_rebuilds, 0, "rebuilt while coasting {travelled} m");
        assert!(
            refreshed_alone > 0,
            "the candidates were refreshed between builds"
        );
    }

    /// The Verlet lists' contract, over a dam break's first 120 steps: after each step's list
    /// update, every pair now closer than r_e (brute force over all pairs) is in the lists, and
    /// the lists are reused for most steps (the point of the skin); at the end the densities
    /// equal the brute-force sum Σ_j m W_poly6 plus the wall term, to f32 rounding.
    #[test]
    fn verlet_lists_hold_every_pair_within_the_support() {
        let scene = dam_break([0.2, 0.3, 0.1], SolverMethod::Wcsph);
        let mut sim = Simulation::new(&scene).expect("scene builds");
        let support = sim.params.support_radius;
        let n = sim.particle_count();
        let (mut rebuilt, steps) = (0, 120);
        for _ in 0..steps {
            sim.step().expect("stable step");
            sim.update_neighbor_lists().expect("lists update");
            let x = &sim.positions;
            // Just rebuilt (and reordered).
            if sim.moved_since_lists == 0.0 {
                rebuilt += 1;
            }
            for i in 0..n {
                let row = sim.lists.neighbors(i);
                for j in 0..n {
                    if x[i].distance_squared(x[j]) < support * support {
                        assert!(row.contains(j as u32), "pair ({i}, {j}) is missing");
                    }
                }
            }
        }
        assert!(
            rebuilt < steps / 2,
            "rebuilt {rebuilt} times in {steps} steps"
        );
        assert!(
            rebuilt > 0,
            "the column moves more than the skin: lists are rebuilt"
        );

        sim.boundary.update(&sim.positions);
        sim.compute_densities();
        sim.boundary.add_density(&sim.positions, &mut sim.densities);
        let mut wall_terms = vec![0.0; n];
        sim.boundary.add_density(&sim.positions, &mut wall_terms);
        let x = &sim.positions;
        for i in 0..n {
            let fluid: f32 = (0..n)
                .map(|j| {
                    sim.density_kernel
                        .value_from_squared(x[i].distance_squared(x[j]))
                })
                .sum();
            let want = sim.params.mass * fluid + wall_terms[i];
            let got = sim.densities[i];
            assert!(
                (got - want).abs() <= 1e-4 * want,
                "particle {i}: density {got} from the lists, {want} by brute force"
            );
        }
    }
}
