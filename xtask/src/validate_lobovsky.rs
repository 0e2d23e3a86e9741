//! The dam break of Lobovský et al. 2014 (H = 0.3 m) against its wall-pressure record: the scene
//! (`scenes/lobovsky_2014.toml`, embedded), the tank and sensor geometry read from a scene's walls,
//! the pressure probe on the downstream wall, the run loop that samples it, and the metrics
//! compared with the experiment (impact time, mean pressure after the impact, peak).
//!
//! Uses `std`, `sph-solver`, `sph-kernels` and `validate_data` only, so a test can include it by
//! path like `validate_scenes.rs`; the command line and the report are in `lobovsky.rs`.
//!
//! # The probe
//!
//! The experiment's sensors sit flush in the wall, where the wall-weight boundary has no particles
//! (fluid is kept at the rest distance from the wall). The pressure at a sensor point x_s is the
//! Shepard-normalised kernel average of the fluid particles' pressures, each carried
//! hydrostatically from the particle to the sensor (as Adami et al. 2012 extrapolate a wall
//! particle's pressure):
//!
//! p(x_s) = Σ_j V_j W(x_s − x_j) (p_j + ρ_j g·(x_s − x_j)) / Σ_j V_j W(x_s − x_j),
//!
//! with V_j = m/ρ_j, W the poly6 kernel (eq. 18) of the simulation's support radius r_e, g the
//! gravity vector (so a particle above the sensor adds ρ_j |g| (y_j − y_s)). The sensor is *dry*
//! (p = 0) when Σ_j V_j W is below [`DRY_FRACTION`] of the sum of a fluid-filled half-space, which
//! for a normalised kernel is ½. Under `fluid.clamp_negative_pressure` (the default) the probe is
//! clamped at 0 like the particles' pressures: the hydrostatic term of particles below the sensor
//! would otherwise read a suction of up to ρ g r_e where the particles carry p = 0.
//!
//! The kernel average smears the sensor over r_e (2Δx by default: 20 mm at Δx = 1 cm, against
//! P1–P3 spaced 12–15 mm apart), so peaks are flattened at coarse spacings; the mean after the
//! impact is not. The pressures are those of the last step's start (`Simulation::pressures`), the
//! positions those of its end: one step (≈ 0.001 in T) apart.

use std::time::Instant;

use sph_kernels::Poly6;
use sph_solver::glam::Vec3;
use sph_solver::{Scene, Simulation, SolverError};

use crate::validate_data::{DataError, Table};

/// Initial column height H, m: the length scale of the normalisation.
pub const COLUMN_HEIGHT: f32 = 0.3;
/// Initial column length (x), m.
pub const COLUMN_LENGTH: f32 = 0.6;
/// Tank length (x): the downstream wall's distance from the back wall, m.
pub const TANK_LENGTH: f32 = 1.61;
/// Tank width (z) of the experiment, m.
pub const TANK_WIDTH: f32 = 0.15;
/// Sensor heights above the floor, m (P1–P4).
pub const SENSOR_HEIGHTS: [f32; 4] = [0.003, 0.015, 0.030, 0.080];
/// Sensor names.
pub const SENSOR_NAMES: [&str; 4] = ["P1", "P2", "P3", "P4"];
/// Probe sample interval in normalised time T = t√(g/H) (0.52 ms at H = 0.3 m).
pub const SAMPLE_T: f64 = 0.003;
/// The impact: the first T at which P = p/(ρ0 g H) exceeds this.
pub const IMPACT_LEVEL: f64 = 0.5;
/// The window of the mean pressure after the impact, in T.
pub const MEAN_WINDOW: (f64, f64) = (3.0, 5.0);
/// The peak is the largest P before this T (the impact and the first run-up).
pub const PEAK_BEFORE: f64 = 3.5;
/// Goal: impact time within this much T of the experiment's.
pub const IMPACT_GOAL: f64 = 0.1;
/// Goal: mean pressure within this fraction of the experiment's.
pub const MEAN_GOAL: f64 = 0.10;
/// Width check: 5 cm slab against 15 cm tank, impact time and mean within this fraction.
pub const WIDTH_GOAL: f64 = 0.05;
/// A sensor is dry when its kernel sum Σ V_j W is below this fraction of a full half-space's (½).
pub const DRY_FRACTION: f32 = 0.1;

/// The validation scene, `scenes/lobovsky_2014.toml` (spacing 0.01 m, T = 6, default settings).
pub const SCENE_TOML: &str = include_str!("../../scenes/lobovsky_2014.toml");

/// The experiment's record (impact event 5): one CSV per sensor, `T,P`.
const EXPERIMENT_FILES: [(&str, &str); 4] = [
    (
        "lobovsky_2014_H300_pressure_P1.csv",
        include_str!("../../assets/validation/lobovsky_2014_H300_pressure_P1.csv"),
    ),
    (
        "lobovsky_2014_H300_pressure_P2.csv",
        include_str!("../../assets/validation/lobovsky_2014_H300_pressure_P2.csv"),
    ),
    (
        "lobovsky_2014_H300_pressure_P3.csv",
        include_str!("../../assets/validation/lobovsky_2014_H300_pressure_P3.csv"),
    ),
    (
        "lobovsky_2014_H300_pressure_P4.csv",
        include_str!("../../assets/validation/lobovsky_2014_H300_pressure_P4.csv"),
    ),
];

/// The experimental P(T) series of P1–P4 (T = t√(g/H), P = p/(ρ g H)).
///
/// # Errors
/// A malformed embedded CSV.
pub fn experiment() -> Result<[Vec<[f64; 2]>; 4], DataError> {
    let mut out: [Vec<[f64; 2]>; 4] = Default::default();
    for (series, (file, text)) in out.iter_mut().zip(EXPERIMENT_FILES) {
        *series = Table::parse(text, file)?.pairs(file, "T", "P", None)?;
    }
    Ok(out)
}

/// The validation scene at `spacing` (m) in a tank `width` (m) wide: [`SCENE_TOML`] with the
/// spacing replaced and the tank and column cut to the width ([`with_width`]).
///
/// # Errors
/// The embedded scene does not parse (a bug), or the result is not a valid scene.
pub fn scene(spacing: f32, width: f32) -> Result<Scene, String> {
    let mut scene = Scene::from_toml_str(SCENE_TOML, std::path::Path::new("."))
        .map_err(|e| format!("scenes/lobovsky_2014.toml: {e}"))?;
    scene.fluid.spacing = spacing;
    let tank = Tank::from_scene(&scene)?;
    let scene = with_width(&scene, &tank, width);
    scene.validate().map_err(|e| e.to_string())?;
    Ok(scene)
}

/// `scene` with its tank (the container box of [`Tank::from_scene`]) and every fluid block cut to
/// `width` along z from the tank's side z = min: the thin-slab variant of the same tank.
#[must_use]
pub fn with_width(scene: &Scene, tank: &Tank, width: f32) -> Scene {
    let mut out = scene.clone();
    let z0 = tank.z_range[0];
    let z1 = z0 + width;
    if let Some(b) = out
        .walls
        .get_mut(tank.wall_index)
        .and_then(|w| w.cuboid.as_mut())
    {
        b.max[2] = z1;
    }
    for block in &mut out.fluid_blocks {
        block.min[2] = block.min[2].max(z0);
        block.max[2] = block.max[2].min(z1);
    }
    out
}

/// The tank of a scene, where the sensors are, and the normalisation.
#[derive(Clone, Debug, PartialEq)]
pub struct Tank {
    /// Index in `scene.walls` of the container box.
    pub wall_index: usize,
    /// The downstream wall x (the box's max x), m.
    pub wall_x: f32,
    /// The floor y, m.
    pub floor_y: f32,
    /// The box's z extent, m; the sensors are at its middle.
    pub z_range: [f32; 2],
    /// The tank length (downstream wall x − back wall x), m.
    pub length: f32,
    /// |g|, m/s².
    pub gravity: f32,
}

impl Tank {
    /// The first `[[wall]]` that is a box with `container = true`, taken as the tank (flow along
    /// +x, gravity along −y). The sensors are on its max-x face at [`SENSOR_HEIGHTS`] above its
    /// floor, at the middle of its z extent.
    ///
    /// # Errors
    /// No container box, or gravity not along −y.
    pub fn from_scene(scene: &Scene) -> Result<Tank, String> {
        let (wall_index, b) = scene
            .walls
            .iter()
            .enumerate()
            .find_map(|(i, w)| w.cuboid.as_ref().filter(|_| w.container).map(|b| (i, b)))
            .ok_or("the scene has no `[[wall]]` box with `container = true` (the tank)")?;
        let g = scene.fluid.gravity;
        if !(g[1] < 0.0 && g[0] == 0.0 && g[2] == 0.0) {
            return Err(format!(
                "gravity {g:?}: this validation needs gravity along −y, e.g. [0, -9.81, 0]"
            ));
        }
        Ok(Tank {
            wall_index,
            wall_x: b.max[0],
            floor_y: b.min[1],
            z_range: [b.min[2], b.max[2]],
            length: b.max[0] - b.min[0],
            gravity: -g[1],
        })
    }

    /// The tank width (z), m.
    #[must_use]
    pub fn width(&self) -> f32 {
        self.z_range[1] - self.z_range[0]
    }

    /// The sensor points P1–P4 on the downstream wall.
    #[must_use]
    pub fn sensors(&self) -> [Vec3; 4] {
        let z = 0.5 * (self.z_range[0] + self.z_range[1]);
        SENSOR_HEIGHTS.map(|h| Vec3::new(self.wall_x, self.floor_y + h, z))
    }

    /// Normalised time per second, √(g/H), 1/s.
    #[must_use]
    pub fn time_scale(&self) -> f64 {
        (f64::from(self.gravity) / f64::from(COLUMN_HEIGHT)).sqrt()
    }

    /// Where `scene` departs from the experiment's geometry (tank length, column size), as
    /// sentences for the user; empty when it matches.
    #[must_use]
    pub fn differences(&self, scene: &Scene) -> Vec<String> {
        let mut notes = Vec::new();
        let close = |a: f32, b: f32| (a - b).abs() <= 1e-4;
        if !close(self.length, TANK_LENGTH) {
            notes.push(format!(
                "the tank is {} m long, the experiment's {TANK_LENGTH} m",
                self.length
            ));
        }
        match scene.fluid_blocks.as_slice() {
            [b] => {
                let (l, h) = (b.max[0] - b.min[0], b.max[1] - b.min[1]);
                if !close(l, COLUMN_LENGTH) || !close(h, COLUMN_HEIGHT) {
                    notes.push(format!(
                        "the column is {l} × {h} m (x × y), the experiment's \
                         {COLUMN_LENGTH} × {COLUMN_HEIGHT} m"
                    ));
                }
            }
            blocks => notes.push(format!(
                "{} fluid blocks; the experiment is one column",
                blocks.len()
            )),
        }
        if !scene.emitters.is_empty() || !scene.fluid_spheres.is_empty() {
            notes.push("the scene has emitters or fluid spheres".to_string());
        }
        notes
    }
}

/// The probe of the module docs at every sensor, P = p/(ρ0 g H) (0 where dry).
#[must_use]
pub fn probe(sim: &Simulation, tank: &Tank) -> [f64; 4] {
    let params = sim.parameters();
    let re = params.support_radius;
    let kernel = Poly6::new(f64::from(re));
    let sensors = tank.sensors();
    let gravity = params.gravity;
    let mass = params.mass;
    let (re2, x_min) = (re * re, tank.wall_x - re);
    let mut weight = [0.0f32; 4];
    let mut weighted = [0.0f32; 4];
    let (rho, p) = (sim.densities(), sim.pressures());
    for (j, x) in sim.positions().iter().enumerate() {
        if x.x < x_min {
            continue;
        }
        for (k, s) in sensors.iter().enumerate() {
            let offset = *s - *x;
            let r2 = offset.length_squared();
            if r2 < re2 {
                let w = mass / rho[j] * kernel.value_from_squared(r2);
                weight[k] += w;
                weighted[k] += w * (p[j] + rho[j] * gravity.dot(offset));
            }
        }
    }
    let scale = f64::from(params.rest_density) * f64::from(tank.gravity) * f64::from(COLUMN_HEIGHT);
    let floor = if sim.scene().fluid.clamp_negative_pressure {
        0.0
    } else {
        f32::NEG_INFINITY
    };
    std::array::from_fn(|k| {
        if weight[k] < DRY_FRACTION * 0.5 {
            0.0
        } else {
            f64::from((weighted[k] / weight[k]).max(floor)) / scale
        }
    })
}

/// A run's probe record and cost.
#[derive(Clone, Debug)]
pub struct LobovskyRun {
    /// Fluid particles.
    pub particles: usize,
    /// The spacing Δx, m.
    pub spacing: f32,
    /// The tank width, m.
    pub width: f32,
    /// Steps taken.
    pub steps: u64,
    /// Wall-clock seconds of the whole run (stepping and probing).
    pub wall_seconds: f64,
    /// Largest compression (ρ − ρ0)/ρ0 of any step.
    pub max_density_error: f32,
    /// (T, P) per sensor, P1–P4.
    pub series: [Vec<[f64; 2]>; 4],
}

/// Simulates `scene` to its `time.end`, probing the sensors of `tank` about every [`SAMPLE_T`].
/// `progress` is called about every 0.5 in T with (T, wall seconds so far).
///
/// Plain steps, not `advance_to`: each probe is taken at the time a step reaches (at most one
/// step, ≈ 0.001 in T, past the sample time, and recorded at the time reached), so the run takes
/// the same steps as an unprobed one; cutting a step at every sample would add about one step in
/// four at Δx = 1 cm.
///
/// # Errors
/// The solver's errors.
pub fn run_lobovsky(
    scene: &Scene,
    tank: &Tank,
    mut progress: impl FnMut(f64, f64),
) -> Result<LobovskyRun, SolverError> {
    let start = Instant::now();
    let mut sim = Simulation::new(scene)?;
    let t_scale = tank.time_scale();
    let end = scene.time.end;
    let mut series: [Vec<[f64; 2]>; 4] = Default::default();
    let record = |sim: &Simulation, series: &mut [Vec<[f64; 2]>; 4]| {
        let t = sim.time() * t_scale;
        for (s, p) in series.iter_mut().zip(probe(sim, tank)) {
            s.push([t, p]);
        }
    };
    record(&sim, &mut series);
    let mut max_density_error: f32 = 0.0;
    let mut next_report = 0.5;
    let mut k = 1u32;
    while sim.time() < end {
        let target = (f64::from(k) * SAMPLE_T / t_scale).min(end);
        while sim.time() < target {
            let stats = sim.step()?;
            max_density_error = max_density_error.max(stats.max_density_error);
        }
        // One step can pass several sample times.
        while f64::from(k) * SAMPLE_T / t_scale <= sim.time() {
            k += 1;
        }
        record(&sim, &mut series);
        let t = sim.time() * t_scale;
        if t >= next_report {
            progress(t, start.elapsed().as_secs_f64());
            next_report += 0.5;
        }
    }
    Ok(LobovskyRun {
        particles: sim.particle_count(),
        spacing: sim.parameters().spacing,
        width: tank.width(),
        steps: sim.step_count(),
        wall_seconds: start.elapsed().as_secs_f64(),
        max_density_error,
        series,
    })
}

/// The measures of one P(T) series.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorMetrics {
    /// First T with P > [`IMPACT_LEVEL`]; `None` if it never does.
    pub impact: Option<f64>,
    /// Time-averaged P over the window (trapezoids); `None` if the series does not cover it.
    pub mean: Option<f64>,
    /// Largest P before [`PEAK_BEFORE`].
    pub peak: f64,
}

/// The mean window a series ending at `t_end` covers: [`MEAN_WINDOW`], cut at `t_end`; `None`
/// when less than half of it is covered.
#[must_use]
pub fn mean_window(t_end: f64) -> Option<(f64, f64)> {
    let (a, b) = MEAN_WINDOW;
    let b = b.min(t_end);
    (b - a >= 0.5 * (MEAN_WINDOW.1 - a)).then_some((a, b))
}

/// The measures of `series` (sorted by T), the mean over `window`.
#[must_use]
pub fn metrics(series: &[[f64; 2]], window: Option<(f64, f64)>) -> SensorMetrics {
    let impact = series.iter().find(|p| p[1] > IMPACT_LEVEL).map(|p| p[0]);
    let peak = series
        .iter()
        .filter(|p| p[0] < PEAK_BEFORE)
        .map(|p| p[1])
        .fold(0.0, f64::max);
    let mean = window.and_then(|(a, b)| {
        let (mut area, mut span) = (0.0, 0.0);
        for w in series.windows(2) {
            let (t0, t1) = (w[0][0].max(a), w[1][0].min(b));
            if t1 > t0 {
                // The trapezoid's part inside the window, at the interpolated ends.
                let at = |t: f64| {
                    let f = (t - w[0][0]) / (w[1][0] - w[0][0]);
                    w[0][1] + f * (w[1][1] - w[0][1])
                };
                area += 0.5 * (at(t0) + at(t1)) * (t1 - t0);
                span += t1 - t0;
            }
        }
        (span >= 0.9 * (b - a)).then(|| area / span)
    });
    SensorMetrics { impact, mean, peak }
}

/// One sensor's simulation against the experiment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorComparison {
    /// The simulation's measures.
    pub sim: SensorMetrics,
    /// The experiment's measures (same window).
    pub exp: SensorMetrics,
}

impl SensorComparison {
    /// Simulated − experimental impact time, when both impact.
    #[must_use]
    pub fn impact_error(&self) -> Option<f64> {
        Some(self.sim.impact? - self.exp.impact?)
    }

    /// (simulated − experimental) / experimental mean.
    #[must_use]
    pub fn mean_error(&self) -> Option<f64> {
        Some(self.sim.mean? / self.exp.mean? - 1.0)
    }

    /// Impact within [`IMPACT_GOAL`] (a sensor that never impacts in the simulation while the
    /// experiment's does fails).
    #[must_use]
    pub fn impact_pass(&self) -> bool {
        match (self.sim.impact, self.exp.impact) {
            (None, None) => true,
            _ => self.impact_error().is_some_and(|e| e.abs() <= IMPACT_GOAL),
        }
    }

    /// Mean within [`MEAN_GOAL`].
    #[must_use]
    pub fn mean_pass(&self) -> bool {
        self.mean_error().is_some_and(|e| e.abs() <= MEAN_GOAL)
    }
}

/// Each sensor of `run` against the experiment, the mean over the window the run covers.
#[must_use]
pub fn compare(run: &LobovskyRun, experiment: &[Vec<[f64; 2]>; 4]) -> [SensorComparison; 4] {
    let t_end = run.series[0].last().map_or(0.0, |p| p[0]);
    let window = mean_window(t_end);
    std::array::from_fn(|k| SensorComparison {
        sim: metrics(&run.series[k], window),
        exp: metrics(&experiment[k], window),
    })
}

/// The width check per sensor: the slab's relative difference from the full tank in impact time
/// and in mean pressure, `None` where either lacks the measure.
#[must_use]
pub fn width_differences(
    slab: &[SensorComparison; 4],
    full: &[SensorComparison; 4],
) -> [(Option<f64>, Option<f64>); 4] {
    std::array::from_fn(|k| {
        let (s, f) = (slab[k].sim, full[k].sim);
        (
            s.impact.zip(f.impact).map(|(s, f)| s / f - 1.0),
            s.mean.zip(f.mean).map(|(s, f)| s / f - 1.0),
        )
    })
}
