//! The still-water tanks' section of `cargo xtask validate` (`--only still-tanks`): runs every
//! container × boundary model × solver of [`crate::validate_still`], writes the table of the
//! still-water goals and one plot per container of the 99 % and largest speeds over time
//! (`still_tanks_speed_<container>.png`, log10 of speed / √(g H)).
//!
//! To measure without touching `VALIDATION.md`:
//! `cargo xtask validate --only still-tanks --quick --out /tmp/still` (Δx = 2 cm, 1 s, under a
//! minute on 2 cores) or without `--quick` (Δx = 1 cm, 2 s); the table is also printed.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use sph_solver::{BoundaryMethod, SolverMethod};

use crate::validate_plot::{self, Chart, Series, Style};
use crate::validate_report::table;
use crate::validate_still::{
    Container, MAX_SPEED_GOAL, P99_SPEED_GOAL, PRESSURE_RMS_GOAL, StillMeasures, StillTankCase,
    StillTankResult, WALL_DENSITY_GOAL, run_still_tank,
};

/// The boundary models and solvers of every container, in table order.
const CONFIGS: [(BoundaryMethod, SolverMethod); 4] = [
    (BoundaryMethod::WallWeights, SolverMethod::Wcsph),
    (BoundaryMethod::Particles, SolverMethod::Wcsph),
    (BoundaryMethod::WallWeights, SolverMethod::Dfsph),
    (BoundaryMethod::Particles, SolverMethod::Dfsph),
];

/// Every case: Δx = 2 cm for 1 s with `quick`, else Δx = 1 cm for 2 s.
#[must_use]
pub fn still_cases(quick: bool) -> Vec<StillTankCase> {
    let (spacing, end_time) = if quick { (0.02, 1.0) } else { (0.01, 2.0) };
    Container::ALL
        .iter()
        .flat_map(|&container| {
            CONFIGS.iter().map(move |&(method, solver)| StillTankCase {
                end_time,
                ..StillTankCase::new(container, spacing, method, solver)
            })
        })
        .collect()
}

fn verdict(ok: bool) -> String {
    if ok { "pass" } else { "**fail**" }.to_string()
}

/// "0.0171 (0.0250)": the value at 1 s and, in parentheses, at 2 s when measured.
fn at_times(r: &StillTankResult, value: impl Fn(&StillMeasures) -> f64) -> String {
    let one = r
        .at(1.0)
        .map_or("—".to_string(), |m| format!("{:.4}", value(m)));
    match r.at(2.0) {
        Some(m) => format!("{one} ({:.4})", value(m)),
        None => one,
    }
}

fn row(case: &StillTankCase, result: &Result<StillTankResult, String>) -> Vec<String> {
    let mut row = vec![
        case.container.name().to_string(),
        case.model_key().to_string(),
        case.solver_name().to_string(),
        format!("{}", case.spacing),
    ];
    let r = match result {
        Ok(r) => r,
        Err(e) => {
            row.push(format!("failed: {e}"));
            row.resize(18, "—".to_string());
            return row;
        }
    };
    row.extend([
        format!("{} ({})", r.particles, r.removed),
        r.boundary_particles.to_string(),
        format!("{:.3}", r.depth),
        at_times(r, |m| m.p99_speed_ratio),
        at_times(r, |m| m.max_speed_ratio),
        at_times(r, |m| m.pressure_rms),
        at_times(r, |m| m.wall_density_error),
        at_times(r, |m| m.wall_density_mean_error),
        r.at(1.0)
            .map_or("—".to_string(), |m| format!("{:.2e}", m.kinetic_energy)),
    ]);
    match r.at(1.0) {
        Some(m) => row.extend([
            verdict(m.p99_speed_ok()),
            verdict(m.max_speed_ok()),
            match case.solver {
                SolverMethod::Wcsph => verdict(m.pressure_ok()),
                SolverMethod::Dfsph => "n/a".to_string(),
            },
            verdict(m.wall_density_ok()),
        ]),
        None => row.extend(std::iter::repeat_n("—".to_string(), 4)),
    }
    row.push(format!("{:.1}", r.wall_seconds));
    row
}

/// Runs the cases and returns the Markdown section (table and plots); also prints the table.
///
/// # Errors
/// A plot that cannot be written. A case whose run fails is reported in its row instead.
pub fn section(quick: bool, plot_dir: &Path, plot_link: &str) -> Result<String> {
    let cases = still_cases(quick);
    let mut results = Vec::new();
    for case in &cases {
        eprint!("still tank: {} … ", case.label());
        let r = run_still_tank(case).map_err(|e| e.to_string());
        match &r {
            Ok(r) => eprintln!(
                "{} particles, {} steps, {:.1} s",
                r.particles, r.steps, r.wall_seconds
            ),
            Err(e) => eprintln!("failed: {e}"),
        }
        results.push(r);
    }
    let mut s = String::new();
    let _ = writeln!(s, "## Still water stays still\n");
    let c0 = cases.first().copied();
    let (dx, end) = c0.map_or((0.0, 0.0), |c| (c.spacing, c.end_time));
    let _ = writeln!(
        s,
        "Water starting at rest on the lattice (Δx = {dx} m, water's μ = 0.001 Pa·s, α = 0.05, \
         c = 10 √(2 g H): the scene defaults), simulated for {end} s in three containers: a \
         0.3 m cubic **box** holding 0.2 m, the lower half of a hollow **sphere** of radius \
         0.15 m (a block over the lower half of its bounding box, particles outside the sphere \
         removed), and a **mesh cup**, a closed 64-facet cylinder of radius 0.12 m and height \
         0.3 m generated as an OBJ (`validate_still::cup_obj`, watertight, outward normals) and \
         baked on first use, holding 0.2 m. H is the depth from the container's bottom to the \
         top of the lattice's layers (where the fluid block was cut; 0.14 m for the sphere at \
         Δx = 2 cm, whose 0.15 m holds 7 layers). Goals at 1 s (the still-water issue): 99 % of \
         the particles slower than {P99_SPEED_GOAL} √(gH) and all slower than \
         {MAX_SPEED_GOAL} √(gH); under WCSPH the RMS over every particle of \
         (p − ρ0 g depth)/(ρ0 g H) at most {PRESSURE_RMS_GOAL} (depth below that surface, \
         pressures clamped at 0 as by default); every particle within one support radius of a \
         wall and at least one below the surface within {WALL_DENSITY_GOAL} of ρ0. Values at \
         1 s, in parentheses at 2 s where run. Asserted per case in \
         `tests/tests/validation_still_tanks.rs` at Δx = 2 cm (the failing ones `#[ignore]`d \
         with their numbers; `-- --include-ignored` runs them).\n"
    );
    let header = [
        "container",
        "boundary.method",
        "solver",
        "Δx, m",
        "particles (removed)",
        "boundary particles",
        "H, m",
        "99 % speed / √(gH)",
        "max speed / √(gH)",
        "pressure RMS / ρ0gH",
        "near-wall max |ρ/ρ0 − 1|",
        "near-wall mean |ρ/ρ0 − 1|",
        "kinetic energy, J",
        "99 % speed",
        "max speed",
        "pressure",
        "wall density",
        "wall s",
    ];
    let rows: Vec<Vec<String>> = cases.iter().zip(&results).map(|(c, r)| row(c, r)).collect();
    let markdown = table(&header, &rows);
    eprintln!("{markdown}");
    s += &markdown;
    let _ = writeln!(s);
    for container in Container::ALL {
        let mut series = Vec::new();
        let mut wave_speed = None;
        for (case, r) in cases.iter().zip(&results) {
            let (true, Ok(r)) = (case.container == container, r) else {
                continue;
            };
            wave_speed = Some(r.wave_speed);
            let name = format!("{} {}", case.model_key(), case.solver_name());
            let ratio = |f: fn(&crate::validate_still::SpeedSample) -> f64| {
                r.samples
                    .iter()
                    // log10 on a linear axis (the plot helper's log is log-log); a speed of 0
                    // (t = 0) gives −∞, which the helper skips.
                    .map(|p| [p.time, (f(p) / r.wave_speed).log10()])
                    .collect::<Vec<_>>()
            };
            series.push(Series::new(
                format!("{name} 99 %"),
                ratio(|p| p.p99),
                Style::Line,
            ));
            series.push(Series::new(
                format!("{name} max"),
                ratio(|p| p.max),
                Style::Line,
            ));
        }
        let Some(_) = wave_speed else { continue };
        let t_end = series
            .iter()
            .flat_map(|s| s.points.last())
            .fold(0.0f64, |m, p| m.max(p[0]));
        for goal in [P99_SPEED_GOAL, MAX_SPEED_GOAL] {
            series.push(Series::new(
                format!("goal {goal}"),
                vec![[0.0, goal.log10()], [t_end, goal.log10()]],
                Style::Reference,
            ));
        }
        let file = format!("still_tanks_speed_{}.png", container.key());
        let title = format!(
            "Still water, {}: 99 % and largest speed / sqrt(g H)",
            container.name()
        );
        validate_plot::draw(
            &plot_dir.join(&file),
            &Chart {
                title: &title,
                x_label: "t, s",
                y_label: "log10(speed / sqrt(g H))",
                log: false,
            },
            &series,
        )?;
        let _ = writeln!(
            s,
            "![still water, {}]({plot_link}/{file})\n",
            container.name()
        );
    }
    Ok(s)
}
