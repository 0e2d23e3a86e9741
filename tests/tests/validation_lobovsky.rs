//! The Lobovský et al. 2014 dam break (H = 0.3 m) at a CI-sized resolution (H/Δx = 24, to
//! T = t√(g/H) = 5): the default settings' wall pressure against the experiment's impact times,
//! and the width independence the walls' physics must give — the same tank cut to a 5 cm slab
//! (4 particles across) hits the wall at the same time with the same mean pressure as the 15 cm
//! tank (12 across). The scene, probe and measures are those of `cargo xtask lobovsky` and
//! `cargo xtask validate` (the same source files, included by path).

#[allow(dead_code)]
#[path = "../../xtask/src/validate_data.rs"]
mod validate_data;
#[allow(dead_code)]
#[path = "../../xtask/src/validate_lobovsky.rs"]
mod validate_lobovsky;

use validate_lobovsky::{
    SENSOR_NAMES, SensorComparison, Tank, compare, experiment, run_lobovsky, scene,
    width_differences,
};

/// H/Δx = 24.
const SPACING: f32 = 0.0125;
/// The end of the runs in T: the mean pressure is taken over T = 3–5.
const END_T: f64 = 5.0;

fn run(width: f32) -> [SensorComparison; 4] {
    let mut scene = scene(SPACING, width).expect("the embedded Lobovský scene");
    let tank = Tank::from_scene(&scene).expect("the tank");
    scene.time.end = END_T / tank.time_scale();
    let run = run_lobovsky(&scene, &tank, |_, _| {}).expect("the dam break runs");
    let comparison = compare(&run, &experiment().expect("embedded CSVs parse"));
    for (name, c) in SENSOR_NAMES.iter().zip(&comparison) {
        eprintln!(
            "{width} m wide, {name}: impact {:?} (experiment {:?}), mean {:?} (experiment {:?})",
            c.sim.impact, c.exp.impact, c.sim.mean, c.exp.mean
        );
    }
    comparison
}

/// Measured (continuity density, walls without artificial viscosity): impact at P1–P3 within
/// 0.02–0.07 in T of the experiment in both widths (bound 0.1); the slab's impact 2.2–2.3 %
/// after the full tank's (bound 5 %) and its mean pressure +5.2 / +3.5 / +0.2 % at P1–P3 (bound
/// 6 % at this resolution, where the slab is 4 particles across: the 5 % holds at
/// H/Δx = 30, 1.5 % and 2.2–2.7 % in `cargo xtask validate`). With the walls' artificial
/// viscosity, at H/Δx = 30, the slab hit the wall 10 % later with 31–47 % less mean pressure.
/// P4 (80 mm) is not asserted: its record barely passes the impact level (0.5 ρgH), so its
/// impact time is ill-defined. The mean pressures themselves are 21–30 % above the
/// experiment's at P1–P3 (VALIDATION.md): not asserted.
#[test]
fn the_wall_pressure_does_not_depend_on_the_tank_width() {
    let full = run(0.15);
    let slab = run(0.05);
    for (k, name) in SENSOR_NAMES.iter().enumerate().take(3) {
        for (width, c) in [("15 cm", &full[k]), ("5 cm", &slab[k])] {
            let error = c.impact_error().expect("sensor and experiment impact");
            assert!(
                error.abs() <= 0.1,
                "{width}, {name}: impact {error:+.3} in T"
            );
        }
    }
    for (k, (impact, mean)) in width_differences(&slab, &full)
        .into_iter()
        .enumerate()
        .take(3)
    {
        let (impact, mean) = (impact.expect("both impact"), mean.expect("both have means"));
        assert!(
            impact.abs() <= 0.05,
            "{}: slab impact {:+.1} % of the full tank's",
            SENSOR_NAMES[k],
            100.0 * impact
        );
        assert!(
            mean.abs() <= 0.06,
            "{}: slab mean pressure {:+.1} % of the full tank's",
            SENSOR_NAMES[k],
            100.0 * mean
        );
    }
}
