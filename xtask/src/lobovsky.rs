//! `cargo xtask lobovsky [SCENE.toml]`: runs a scene of the Lobovský et al. 2014 dam break as
//! given and prints its wall pressure against the experiment (impact time, mean after the impact,
//! peak per sensor, pass/fail against the goals) and the wall time: the quick loop for solver
//! changes. Also the `lobovsky` part of `cargo xtask validate` (several spacings and the 5 cm slab,
//! a plot and a section of VALIDATION.md). The scene, probe and metrics are in
//! `validate_lobovsky.rs`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, ensure};
use sph_solver::Scene;

use crate::validate_lobovsky::{
    self as lob, IMPACT_GOAL, LobovskyRun, MEAN_GOAL, SENSOR_NAMES, SensorComparison, Tank,
    WIDTH_GOAL,
};
use crate::validate_plot::{self, Chart, Series, Style};
use crate::validate_report::table;

/// The slab of the width check, m.
pub const SLAB_WIDTH: f32 = 0.05;

/// Options of `cargo xtask lobovsky`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene file (TOML): the Lobovský tank with any settings. The tank is the first box wall with
    /// `container = true`; the sensors are on its max-x wall at 3, 15, 30, 80 mm above its floor,
    /// mid-width. Default: scenes/lobovsky_2014.toml (embedded copy).
    pub scene: Option<PathBuf>,
    /// Override the scene's fluid.spacing, m (0.02: H/Δx = 15, about 10 s on 2 cores).
    #[arg(long, value_name = "DX")]
    pub spacing: Option<f32>,
    /// Stop at this normalised time T = t√(g/H) instead of the scene's time.end (the mean over
    /// T = 3–5 is then taken over T = 3 to the end when that is at least T = 4).
    #[arg(long, value_name = "T")]
    pub until: Option<f64>,
    /// Also run the scene cut to a 5 cm slab (tank and column along z) and compare its impact
    /// times and mean pressures with the full width's (goal: within 5 %).
    #[arg(long)]
    pub width_check: bool,
    /// Worker threads for the solver (default: one per core).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Write the probe record here as CSV (T, P1..P4; a second file `*-slab.csv` with
    /// --width-check).
    #[arg(long, value_name = "FILE.csv")]
    pub csv: Option<PathBuf>,
    /// Draw P1 and P3 against the experiment to this PNG.
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<PathBuf>,
}

/// Runs `cargo xtask lobovsky`.
///
/// # Errors
/// An unreadable or unusable scene, bad options, a solver failure, unwritable outputs.
pub fn run(args: Args) -> Result<()> {
    let (mut scene, label) = match &args.scene {
        Some(path) => (
            Scene::from_file(path)
                .with_context(|| format!("scene `{}` is not usable", path.display()))?,
            path.display().to_string(),
        ),
        None => (
            Scene::from_toml_str(lob::SCENE_TOML, Path::new("."))
                .context("the embedded scenes/lobovsky_2014.toml")?,
            "scenes/lobovsky_2014.toml (embedded)".to_string(),
        ),
    };
    if let Some(dx) = args.spacing {
        ensure!(
            dx.is_finite() && dx > 0.0,
            "--spacing {dx}: give a particle spacing in m, > 0"
        );
        scene.fluid.spacing = dx;
    }
    let tank = Tank::from_scene(&scene).map_err(|e| anyhow!("{label}: {e}"))?;
    if let Some(t) = args.until {
        ensure!(
            t.is_finite() && t > 0.0,
            "--until {t}: give a normalised end time T = t√(g/H), > 0"
        );
        scene.time.end = t / tank.time_scale();
    }
    scene
        .validate()
        .context("the scene with the command-line overrides is not valid")?;
    if let Some(threads) = args.threads {
        ensure!(threads >= 1, "--threads 0: give at least one thread");
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build_global()
            .context("cannot start the solver's thread pool")?;
    }
    for note in tank.differences(&scene) {
        eprintln!("note: {note}; the sensors and the normalisation are the experiment's");
    }
    let experiment = lob::experiment()?;
    let started = std::time::Instant::now();
    let full = run_case(&scene, &tank, &label)?;
    let mut runs = vec![(format!("{:.0} cm", 100.0 * tank.width()), full)];
    if args.width_check {
        let slab = lob::with_width(&scene, &tank, SLAB_WIDTH);
        let slab_tank = Tank::from_scene(&slab).map_err(|e| anyhow!(e))?;
        let run = run_case(&slab, &slab_tank, &format!("{label}, 5 cm slab"))?;
        runs.push(("5 cm slab".to_string(), run));
    }
    let compared: Vec<[SensorComparison; 4]> = runs
        .iter()
        .map(|(_, r)| lob::compare(r, &experiment))
        .collect();
    println!("\nLobovský et al. 2014, H = 0.3 m: {label}\n");
    let mut rows = Vec::new();
    for ((name, run), cmp) in runs.iter().zip(&compared) {
        rows.extend(metric_rows(&case_name(name, run), cmp));
    }
    print!("{}", table(&METRIC_HEADER, &rows));
    let t_end = runs[0].1.series[0].last().map_or(0.0, |p| p[0]);
    match lob::mean_window(t_end) {
        Some((a, b)) if b < lob::MEAN_WINDOW.1 => {
            println!("\n(the run ends at T = {t_end:.2}: means over T = {a}–{b:.2}, both sides)");
        }
        None => println!("\n(the run ends at T = {t_end:.2}: no mean; it needs T ≥ 4)"),
        Some(_) => {}
    }
    println!("\n{}", goal_summary(&compared[0]));
    if compared.len() == 2 {
        println!("\nWidth check (5 cm slab against the full width):\n");
        print!("{}", width_table(&compared[1], &compared[0]));
    }
    println!();
    print!("{}", runs_table(&runs));
    println!(
        "\ntotal wall time {:.1} s ({} threads)",
        started.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    if let Some(path) = &args.csv {
        write_csv(path, &runs[0].1)?;
        if let Some((_, slab)) = runs.get(1) {
            write_csv(&path.with_file_name(slab_csv_name(path)), slab)?;
        }
    }
    if let Some(path) = &args.plot {
        let cases: Vec<(String, &LobovskyRun)> =
            runs.iter().map(|(n, r)| (case_name(n, r), r)).collect();
        plot(path, &cases, &experiment)?;
    }
    Ok(())
}

/// Runs one scene with progress on stderr.
fn run_case(scene: &Scene, tank: &Tank, label: &str) -> Result<LobovskyRun> {
    eprint!(
        "{label}: Δx = {} m (H/Δx = {:.0}), {:.0} cm wide, to T = {:.2}:",
        scene.fluid.spacing,
        lob::COLUMN_HEIGHT / scene.fluid.spacing,
        100.0 * tank.width(),
        scene.time.end * tank.time_scale()
    );
    let run = lob::run_lobovsky(scene, tank, |t, s| eprint!(" T {t:.1} ({s:.0} s)"));
    eprintln!();
    let run = run.with_context(|| format!("{label}: the simulation failed"))?;
    eprintln!(
        "{label}: {} particles, {} steps, {:.1} s",
        run.particles, run.steps, run.wall_seconds
    );
    Ok(run)
}

/// "15 cm, H/Δx = 30".
fn case_name(name: &str, run: &LobovskyRun) -> String {
    format!("{name}, H/Δx = {:.0}", lob::COLUMN_HEIGHT / run.spacing)
}

/// The columns of [`metric_rows`].
pub const METRIC_HEADER: [&str; 7] = [
    "case",
    "sensor",
    "T_imp sim / exp (Δ)",
    "mean P, T = 3–5, sim / exp (rel.)",
    "peak P, T < 3.5, sim / exp",
    "impact ±0.1",
    "mean ±10 %",
];

fn pass(ok: bool) -> String {
    if ok { "pass" } else { "**fail**" }.to_string()
}

/// One row per sensor: the measures of the simulation and the experiment and the goals.
#[must_use]
pub fn metric_rows(case: &str, cmp: &[SensorComparison; 4]) -> Vec<Vec<String>> {
    let impact = |t: Option<f64>| t.map_or("never".to_string(), |t| format!("{t:.3}"));
    let mean = |m: Option<f64>| m.map_or("—".to_string(), |m| format!("{m:.3}"));
    cmp.iter()
        .zip(SENSOR_NAMES)
        .map(|(c, sensor)| {
            vec![
                case.to_string(),
                sensor.to_string(),
                format!(
                    "{} / {} ({})",
                    impact(c.sim.impact),
                    impact(c.exp.impact),
                    c.impact_error()
                        .map_or("—".to_string(), |e| format!("{e:+.3}"))
                ),
                format!(
                    "{} / {} ({})",
                    mean(c.sim.mean),
                    mean(c.exp.mean),
                    c.mean_error()
                        .map_or("—".to_string(), |e| format!("{:+.1} %", 100.0 * e))
                ),
                format!("{:.2} / {:.2}", c.sim.peak, c.exp.peak),
                pass(c.impact_pass()),
                pass(c.mean_pass()),
            ]
        })
        .collect()
}

/// "goals met: impact 3/4, mean 2/4 (…)".
fn goal_summary(cmp: &[SensorComparison; 4]) -> String {
    let impact = cmp.iter().filter(|c| c.impact_pass()).count();
    let mean = cmp.iter().filter(|c| c.mean_pass()).count();
    format!(
        "goals met: impact {impact}/4 (within {IMPACT_GOAL} in T), mean {mean}/4 (within {:.0} %)",
        100.0 * MEAN_GOAL
    )
}

/// The width check as a Markdown table: the slab against the full tank, per sensor.
fn width_table(slab: &[SensorComparison; 4], full: &[SensorComparison; 4]) -> String {
    let header = [
        "sensor",
        "T_imp 5 cm / full (rel.)",
        "mean P 5 cm / full (rel.)",
        "within 5 %",
    ];
    let opt = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.3}"));
    let rel = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{:+.1} %", 100.0 * v));
    let rows: Vec<Vec<String>> = lob::width_differences(slab, full)
        .iter()
        .enumerate()
        .map(|(k, (di, dm))| {
            let ok = [di, dm]
                .iter()
                .all(|d| d.is_some_and(|d| d.abs() <= WIDTH_GOAL));
            vec![
                SENSOR_NAMES[k].to_string(),
                format!(
                    "{} / {} ({})",
                    opt(slab[k].sim.impact),
                    opt(full[k].sim.impact),
                    rel(*di)
                ),
                format!(
                    "{} / {} ({})",
                    opt(slab[k].sim.mean),
                    opt(full[k].sim.mean),
                    rel(*dm)
                ),
                pass(ok),
            ]
        })
        .collect();
    table(&header, &rows)
}

/// The runs' sizes and costs as a Markdown table.
fn runs_table(runs: &[(String, LobovskyRun)]) -> String {
    let header = [
        "case",
        "Δx, m",
        "particles",
        "steps",
        "end T",
        "max (ρ−ρ0)/ρ0",
        "wall s",
    ];
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|(name, r)| {
            vec![
                case_name(name, r),
                format!("{:.4}", r.spacing),
                r.particles.to_string(),
                r.steps.to_string(),
                format!("{:.2}", r.series[0].last().map_or(0.0, |p| p[0])),
                format!("{:.4}", r.max_density_error),
                format!("{:.1}", r.wall_seconds),
            ]
        })
        .collect();
    table(&header, &rows)
}

/// `out.csv` → `out-slab.csv`.
fn slab_csv_name(path: &Path) -> String {
    let stem = path
        .file_stem()
        .map_or("lobovsky".into(), |s| s.to_string_lossy());
    format!("{stem}-slab.csv")
}

/// The probe record as CSV: `T,P1,P2,P3,P4`.
fn write_csv(path: &Path, run: &LobovskyRun) -> Result<()> {
    let mut text = String::from("T,P1,P2,P3,P4\n");
    for (i, p) in run.series[0].iter().enumerate() {
        let _ = write!(text, "{:.5}", p[0]);
        for s in &run.series {
            let _ = write!(text, ",{:.5}", s.get(i).map_or(f64::NAN, |q| q[1]));
        }
        text.push('\n');
    }
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    println!("wrote {}", path.display());
    Ok(())
}

/// The plot's smoothing of the simulated P(T): a centred moving mean over this span of T (the
/// raw record swings between 0 and several ρgH at the speed of sound's period, hiding the trend).
const PLOT_SMOOTHING: f64 = 0.05;

/// `series` averaged over a centred window `span` wide in T.
fn moving_mean(series: &[[f64; 2]], span: f64) -> Vec<[f64; 2]> {
    let (mut lo, mut hi, mut sum) = (0, 0, 0.0);
    series
        .iter()
        .map(|p| {
            while hi < series.len() && series[hi][0] <= p[0] + 0.5 * span {
                sum += series[hi][1];
                hi += 1;
            }
            while series[lo][0] < p[0] - 0.5 * span {
                sum -= series[lo][1];
                lo += 1;
            }
            [p[0], sum / (hi - lo) as f64]
        })
        .collect()
}

/// P1 and P3 against T for each case (moving mean over [`PLOT_SMOOTHING`]) and the experiment
/// (every 5th sample: 1 ms).
fn plot(
    path: &Path,
    cases: &[(String, &LobovskyRun)],
    experiment: &[Vec<[f64; 2]>; 4],
) -> Result<()> {
    let t_end = cases
        .iter()
        .filter_map(|(_, r)| r.series[0].last().map(|p| p[0]))
        .fold(0.0, f64::max);
    let mut series = Vec::new();
    for k in [0, 2] {
        let points = experiment[k]
            .iter()
            .step_by(5)
            .filter(|p| p[0] <= t_end)
            .copied()
            .collect();
        series.push(Series::new(
            format!("{} experiment (event 5)", SENSOR_NAMES[k]),
            points,
            Style::Line,
        ));
    }
    for (name, run) in cases {
        for k in [0, 2] {
            series.push(Series::new(
                format!("{} {name}", SENSOR_NAMES[k]),
                moving_mean(&run.series[k], PLOT_SMOOTHING),
                Style::Line,
            ));
        }
    }
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    validate_plot::draw(
        path,
        &Chart {
            title: "Lobovsky 2014 dam break: wall pressure (simulation: moving mean over T 0.05)",
            x_label: "T = t sqrt(g/H)",
            y_label: "P = p/(rho g H)",
            log: false,
        },
        &series,
    )?;
    println!("wrote {}", path.display());
    Ok(())
}

/// One case of the validation: a name, H/Δx and the tank width.
#[derive(Clone, Copy, Debug)]
struct Case {
    name: &'static str,
    resolution: u32,
    width: f32,
}

/// The validation's cases: the 15 cm tank at two resolutions, the 5 cm slab at the coarser one's
/// (H/Δx = 30 and 60, slab at 30; `--quick`: 15 and 20, slab at 20).
fn cases(quick: bool) -> [Case; 3] {
    let (coarse, fine) = if quick { (15, 20) } else { (30, 60) };
    let full = |resolution| Case {
        name: "15 cm tank",
        resolution,
        width: lob::TANK_WIDTH,
    };
    [
        full(coarse),
        full(fine),
        Case {
            name: "5 cm slab",
            resolution: if quick { fine } else { coarse },
            width: SLAB_WIDTH,
        },
    ]
}

/// The `lobovsky` part of `cargo xtask validate`: runs the cases, draws
/// `lobovsky_pressure.png` into `plot_dir` and returns the Markdown section.
///
/// # Errors
/// The embedded experiment or scene is broken, or the plot cannot be written (a failed run is
/// reported in the table instead).
pub fn section(quick: bool, plot_dir: &Path, plot_link: &str) -> Result<String> {
    let experiment = lob::experiment()?;
    let mut results = Vec::new();
    for case in cases(quick) {
        let spacing = lob::COLUMN_HEIGHT / case.resolution as f32;
        eprint!("lobovsky: {} H/Δx = {} …", case.name, case.resolution);
        let r = lob::scene(spacing, case.width).and_then(|scene| {
            let tank = Tank::from_scene(&scene)?;
            lob::run_lobovsky(&scene, &tank, |_, _| {}).map_err(|e| e.to_string())
        });
        match &r {
            Ok(run) => eprintln!(
                " {} particles, {} steps, {:.1} s",
                run.particles, run.steps, run.wall_seconds
            ),
            Err(e) => eprintln!(" failed: {e}"),
        }
        results.push((case, r));
    }
    let mut s = String::new();
    let _ = writeln!(s, "## Dam-break wall pressure (Lobovský et al. 2014)\n");
    let _ = writeln!(
        s,
        "A water column {l} m long (x) and H = {h} m high spanning the width of a closed tank \
         {tl} m long and 0.6 m high collapses along +x (`scenes/lobovsky_2014.toml`, solver \
         defaults otherwise; run to T = t√(g/H) = 6). The pressure is probed on the downstream \
         wall x = {tl} m at 3, 15, 30 and 80 mm above the floor (P1–P4), mid-width, every \
         ΔT = {dt} (0.5 ms), and compared with the experiment's impact event 5 (P = p/(ρgH)). \
         **Probe**: the Shepard-normalised poly6 average (radius r_e = 2Δx) of the fluid \
         particles' pressures, each carried hydrostatically to the sensor, \
         Σ V_j W (p_j + ρ_j g·(x_s − x_j)) / Σ V_j W with V_j = m/ρ_j, and 0 (dry) when \
         Σ V_j W is below {dry:.0} % of a fluid-filled half-space's ½; the average spans r_e, more \
         than the sensors' spacing, so peaks at coarse spacings are smeared. **Measures**: the \
         impact time, the first T with P > {lvl}; the time-averaged P over T = 3–5 (after the \
         impact, where the experiment's repetitions agree); the peak over T < 3.5, which scatters \
         by about a factor of two between the experiment's repetitions (compare it only with \
         that in mind). Goals: impact within {ig} in T, mean within {mg:.0} %; a 5 cm slab \
         within {wg:.0} % of the 15 cm tank in both.\n",
        l = lob::COLUMN_LENGTH,
        h = lob::COLUMN_HEIGHT,
        tl = lob::TANK_LENGTH,
        dt = lob::SAMPLE_T,
        dry = 100.0 * lob::DRY_FRACTION,
        lvl = lob::IMPACT_LEVEL,
        ig = IMPACT_GOAL,
        mg = 100.0 * MEAN_GOAL,
        wg = 100.0 * WIDTH_GOAL,
    );
    let mut rows = Vec::new();
    let mut ok_runs = Vec::new();
    let mut compared = Vec::new();
    for (case, r) in &results {
        match r {
            Ok(run) => {
                let cmp = lob::compare(run, &experiment);
                rows.extend(metric_rows(&case_name(case.name, run), &cmp));
                ok_runs.push((case.name.to_string(), run.clone()));
                compared.push((*case, cmp));
            }
            Err(e) => {
                let name = format!("{}, H/Δx = {}", case.name, case.resolution);
                let mut row = vec![name, "—".to_string(), format!("failed: {e}")];
                row.resize(METRIC_HEADER.len(), "—".to_string());
                rows.push(row);
            }
        }
    }
    s += &table(&METRIC_HEADER, &rows);
    let _ = writeln!(s);
    let slab = compared.iter().find(|(c, _)| c.width == SLAB_WIDTH);
    let full = slab.and_then(|(sc, _)| {
        compared
            .iter()
            .find(|(c, _)| c.width != SLAB_WIDTH && c.resolution == sc.resolution)
    });
    if let (Some((sc, slab)), Some((_, full))) = (slab, full) {
        let _ = writeln!(
            s,
            "Width check at H/Δx = {}: the 5 cm slab against the 15 cm tank.\n",
            sc.resolution
        );
        s += &width_table(slab, full);
        let _ = writeln!(s);
    }
    if !ok_runs.is_empty() {
        s += &runs_table(&ok_runs);
        let _ = writeln!(s);
        let plotted: Vec<(String, &LobovskyRun)> = ok_runs
            .iter()
            .filter(|(_, r)| (r.width - lob::TANK_WIDTH).abs() < 1e-4)
            .map(|(n, r)| (case_name(n, r), r))
            .collect();
        if !plotted.is_empty() {
            plot(
                &plot_dir.join("lobovsky_pressure.png"),
                &plotted,
                &experiment,
            )?;
            let _ = writeln!(
                s,
                "P1 and P3 of the 15 cm tank against the experiment; the simulated records are \
                 drawn as a moving mean over ΔT = {PLOT_SMOOTHING} (raw, they swing between 0 \
                 and several ρgH at the acoustic period; the table's measures use the raw \
                 record):\n\n\
                 ![Lobovský wall pressure]({plot_link}/lobovsky_pressure.png)\n"
            );
        }
    }
    s += &still_section(cases(quick)[0].resolution);
    let _ = writeln!(
        s,
        "Run one scene of this tank with any settings: `cargo xtask lobovsky [SCENE.toml] \
         [--spacing DX] [--width-check]` (prints these tables).\n"
    );
    Ok(s)
}

/// Still water's depth in the probe check, m.
const STILL_DEPTH: f32 = 0.1;

/// The probe's own check: the tank filled {STILL_DEPTH} m deep over its whole length, run to the
/// same end; the sensors' mean over T = 3–5 against ρ0 g (surface − height), the surface from
/// volume conservation (N Δx³ / (length · width)).
fn still_section(resolution: u32) -> String {
    let spacing = lob::COLUMN_HEIGHT / resolution as f32;
    eprint!("lobovsky: probe check, still water H/Δx = {resolution} …");
    let r = lob::scene(spacing, lob::TANK_WIDTH).and_then(|mut scene| {
        scene.fluid_blocks[0] =
            sph_solver::FluidBlock::new([0.0; 3], [lob::TANK_LENGTH, STILL_DEPTH, lob::TANK_WIDTH]);
        let tank = Tank::from_scene(&scene)?;
        lob::run_lobovsky(&scene, &tank, |_, _| {}).map_err(|e| e.to_string())
    });
    let mut s = String::new();
    let run = match r {
        Ok(run) => run,
        Err(e) => {
            eprintln!(" failed: {e}");
            let _ = writeln!(s, "Probe check on still water: failed: {e}\n");
            return s;
        }
    };
    eprintln!(" {} particles, {:.1} s", run.particles, run.wall_seconds);
    let volume = run.particles as f64 * f64::from(run.spacing).powi(3);
    let surface = volume / f64::from(lob::TANK_LENGTH * lob::TANK_WIDTH);
    let window = run.series[0].last().and_then(|p| lob::mean_window(p[0]));
    let rows: Vec<Vec<String>> = run
        .series
        .iter()
        .zip(lob::SENSOR_HEIGHTS)
        .zip(SENSOR_NAMES)
        .map(|((series, h), name)| {
            let sim = lob::metrics(series, window).mean;
            let exact = (surface - f64::from(h)) / f64::from(lob::COLUMN_HEIGHT);
            vec![
                name.to_string(),
                sim.map_or("—".to_string(), |m| format!("{m:.4}")),
                format!("{exact:.4}"),
                sim.map_or("—".to_string(), |m| {
                    format!("{:+.1} %", 100.0 * (m / exact - 1.0))
                }),
            ]
        })
        .collect();
    let _ = writeln!(
        s,
        "**Probe check** on still water: the same tank filled {STILL_DEPTH} m deep over its \
         whole length (H/Δx = {resolution}, {} particles, free surface at {surface:.4} m by \
         volume), the sensors' mean over T = 3–5 against ρ0 g (surface − height) / (ρ0 g H). \
         P4 lies within r_e of the free surface, whose particles' density sums are deficient.\n",
        run.particles
    );
    s += &table(
        &["sensor", "probe P", "ρ0 g depth / (ρ0 g H)", "error"],
        &rows,
    );
    let _ = writeln!(s);
    s
}
