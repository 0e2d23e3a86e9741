//! Validation data and measures shared by `cargo xtask validate`, `cargo xtask bench`, the
//! validation tests (`tests/tests/validation_*.rs`) and the salva3d peer (`peers/salva`), which
//! include this file by path. It uses `std` only.
//!
//! - The experimental dam-break series of `assets/validation/` (embedded at compile time), parsed
//!   from their `#`-commented CSVs and kept in the experiments' own normalisation.
//! - The normalisations: Martin & Moyce 1952 front T = t√(2g/a), Z = z/a (n² = 2) and residual
//!   height τ = t√(g/a), H = η/(2a); Koshizuka & Oka 1996 T = t√(2g/L), Z = z/L.
//! - Linear interpolation of a simulated curve at the experiment's times, and RMS / max errors.
//! - The surge front and the residual column height of a particle set: the particles linked to
//!   the largest connected cluster (the *bulk*), the bulk's furthest particle along the flow, and
//!   its highest particle next to the back wall.

use std::collections::HashMap;
use std::fmt;

/// What an experimental series measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Measure {
    /// Surge-front distance from the back wall over time: (T, Z) with T = t√(2g/a), Z = z/a.
    Front,
    /// Residual column height at the back wall over time: (τ, H) with τ = t√(g/a), H = η/(2a).
    Height,
}

/// One experimental series, in the experiment's normalisation.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// Short key used in tables and file names, e.g. `mm-2.25in-front`.
    pub key: &'static str,
    /// Human-readable label for tables and plot legends.
    pub label: &'static str,
    /// File name under `assets/validation/`.
    pub file: &'static str,
    /// Width a (Martin & Moyce) or L (Koshizuka & Oka) of the initial column, m. The column is
    /// twice as high as wide (n² = 2) in every series.
    pub column_width: f64,
    /// What the series measures.
    pub measure: Measure,
    /// (normalised time, normalised value) pairs sorted by time.
    pub points: Vec<[f64; 2]>,
}

/// One inch, m.
const INCH: f64 = 0.0254;

impl Experiment {
    /// The normalised time of a dimensional time `t` (s) under gravity `g` (m/s²):
    /// T = t√(2g/a) for a front series, τ = t√(g/a) for a height series (Martin & Moyce 1952,
    /// with n² = 2; Koshizuka & Oka 1996 use the front form with L for a).
    #[must_use]
    pub fn normalised_time(&self, t: f64, g: f64) -> f64 {
        match self.measure {
            Measure::Front => t * (2.0 * g / self.column_width).sqrt(),
            Measure::Height => t * (g / self.column_width).sqrt(),
        }
    }

    /// The normalised value of a dimensional length (m): Z = z/a for the front (z from the back
    /// wall), H = η/(2a) for the residual height (η above the floor).
    #[must_use]
    pub fn normalised_value(&self, length: f64) -> f64 {
        match self.measure {
            Measure::Front => length / self.column_width,
            Measure::Height => length / (2.0 * self.column_width),
        }
    }
}

/// A malformed validation CSV: names the file, the line and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct DataError {
    /// The file (as embedded).
    pub file: String,
    /// 1-based line number, 0 for whole-file problems.
    pub line: usize,
    /// What is wrong and how to fix it.
    pub message: String,
}

impl fmt::Display for DataError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "assets/validation/{} line {}: {}",
            self.file, self.line, self.message
        )
    }
}

impl std::error::Error for DataError {}

/// A parsed CSV: the header's column names and the data rows, `#` comment lines skipped.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column names of the header row.
    pub columns: Vec<String>,
    /// (1-based line number, fields) per data row.
    pub rows: Vec<(usize, Vec<String>)>,
}

impl Table {
    /// Parses comma-separated text whose first non-comment, non-blank line is the header.
    ///
    /// # Errors
    /// A row whose field count differs from the header's, or a file without a header.
    pub fn parse(text: &str, file: &str) -> Result<Table, DataError> {
        let mut columns = None;
        let mut rows = Vec::new();
        for (index, line) in text.lines().enumerate() {
            let line_no = index + 1;
            let trimmed = line.trim();
            if trimmed.is_empty() || trimmed.starts_with('#') {
                continue;
            }
            let fields: Vec<String> = trimmed.split(',').map(|f| f.trim().to_string()).collect();
            match &columns {
                None => columns = Some(fields),
                Some(header) => {
                    if fields.len() != header.len() {
                        return Err(DataError {
                            file: file.to_string(),
                            line: line_no,
                            message: format!(
                                "{} fields, but the header {:?} has {}",
                                fields.len(),
                                header,
                                header.len()
                            ),
                        });
                    }
                    rows.push((line_no, fields));
                }
            }
        }
        let columns = columns.ok_or_else(|| DataError {
            file: file.to_string(),
            line: 0,
            message: "no header row (every line is blank or a # comment)".to_string(),
        })?;
        Ok(Table { columns, rows })
    }

    /// The (x, y) pairs of two numeric columns, sorted by x, keeping the rows whose `filter`
    /// column (if given) equals the value.
    ///
    /// # Errors
    /// A missing column or a field that is not a finite number.
    pub fn pairs(
        &self,
        file: &str,
        x: &str,
        y: &str,
        filter: Option<(&str, &str)>,
    ) -> Result<Vec<[f64; 2]>, DataError> {
        let column = |name: &str| {
            self.columns
                .iter()
                .position(|c| c == name)
                .ok_or_else(|| DataError {
                    file: file.to_string(),
                    line: 0,
                    message: format!("no column {name:?} (columns: {:?})", self.columns),
                })
        };
        let (ix, iy) = (column(x)?, column(y)?);
        let filter = match filter {
            Some((name, value)) => Some((column(name)?, value)),
            None => None,
        };
        let number = |line: usize, text: &str, name: &str| {
            text.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| DataError {
                    file: file.to_string(),
                    line,
                    message: format!("column {name:?}: {text:?} is not a finite number"),
                })
        };
        let mut out = Vec::new();
        for (line, fields) in &self.rows {
            if let Some((col, value)) = filter
                && fields[col] != value
            {
                continue;
            }
            out.push([
                number(*line, &fields[ix], x)?,
                number(*line, &fields[iy], y)?,
            ]);
        }
        out.sort_by(|a, b| a[0].total_cmp(&b[0]));
        Ok(out)
    }
}

/// The embedded CSVs: (file name, text).
pub const FILES: [(&str, &str); 5] = [
    (
        "martin_moyce_1952_n2-2_a2.25in_front_Z_vs_T.csv",
        include_str!("../../assets/validation/martin_moyce_1952_n2-2_a2.25in_front_Z_vs_T.csv"),
    ),
    (
        "martin_moyce_1952_n2-2_a2.25in_front_extended.csv",
        include_str!("../../assets/validation/martin_moyce_1952_n2-2_a2.25in_front_extended.csv"),
    ),
    (
        "martin_moyce_1952_n2-2_a1.125in_front.csv",
        include_str!("../../assets/validation/martin_moyce_1952_n2-2_a1.125in_front.csv"),
    ),
    (
        "martin_moyce_1952_n2-2_a2.25in_height_H_vs_tau.csv",
        include_str!("../../assets/validation/martin_moyce_1952_n2-2_a2.25in_height_H_vs_tau.csv"),
    ),
    (
        "koshizuka_oka_1996_experiment_front_Z_vs_T.csv",
        include_str!("../../assets/validation/koshizuka_oka_1996_experiment_front_Z_vs_T.csv"),
    ),
];

fn embedded(file: &str) -> &'static str {
    FILES
        .iter()
        .find(|(name, _)| *name == file)
        .map(|(_, text)| *text)
        .unwrap_or("")
}

/// Every experimental series of `assets/validation/`, parsed.
///
/// # Errors
/// A malformed embedded CSV (a [`DataError`] naming file and line).
pub fn experiments() -> Result<Vec<Experiment>, DataError> {
    let a_large = 2.25 * INCH;
    let a_small = 1.125 * INCH;
    let load = |key, label, file: &'static str, width, measure, x, y, filter| {
        let table = Table::parse(embedded(file), file)?;
        let points = table.pairs(file, x, y, filter)?;
        if points.is_empty() {
            return Err(DataError {
                file: file.to_string(),
                line: 0,
                message: "no data rows".to_string(),
            });
        }
        Ok(Experiment {
            key,
            label,
            file,
            column_width: width,
            measure,
            points,
        })
    };
    Ok(vec![
        load(
            "mm-2.25in-front",
            "Martin & Moyce 1952, a = 2.25 in",
            FILES[0].0,
            a_large,
            Measure::Front,
            "T",
            "Z",
            None,
        )?,
        load(
            "mm-2.25in-front-extended",
            "Martin & Moyce 1952, a = 2.25 in (to Z = 14)",
            FILES[1].0,
            a_large,
            Measure::Front,
            "T",
            "Z",
            None,
        )?,
        load(
            "mm-1.125in-front",
            "Martin & Moyce 1952, a = 1.125 in",
            FILES[2].0,
            a_small,
            Measure::Front,
            "T",
            "Z",
            None,
        )?,
        load(
            "mm-2.25in-height",
            "Martin & Moyce 1952, a = 2.25 in, residual height",
            FILES[3].0,
            a_large,
            Measure::Height,
            "tau",
            "H",
            None,
        )?,
        load(
            "ko-front",
            "Koshizuka & Oka 1996, L = 0.146 m (two digitisations)",
            FILES[4].0,
            0.146,
            Measure::Front,
            "T",
            "Z",
            None,
        )?,
    ])
}

/// Linear interpolation of the curve `curve` (sorted by its first coordinate) at `x`; `None`
/// outside the curve's range or for an empty curve.
#[must_use]
pub fn interpolate(curve: &[[f64; 2]], x: f64) -> Option<f64> {
    let first = curve.first()?;
    let last = curve.last()?;
    if x < first[0] || x > last[0] {
        return None;
    }
    let upper = curve.partition_point(|p| p[0] < x);
    if upper == 0 {
        return Some(first[1]);
    }
    let (p0, p1) = (curve[upper - 1], curve[upper.min(curve.len() - 1)]);
    if p1[0] == p0[0] {
        return Some(p1[1]);
    }
    let s = (x - p0[0]) / (p1[0] - p0[0]);
    Some(p0[1] + s * (p1[1] - p0[1]))
}

/// Errors of a simulated curve against experimental points, in the normalised units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Comparison {
    /// Root-mean-square of (simulated − experiment) over the compared points.
    pub rms: f64,
    /// Largest |simulated − experiment|.
    pub max: f64,
    /// Mean of (simulated − experiment): > 0 when the simulation runs ahead.
    pub bias: f64,
    /// Experimental points inside the simulated time range (the others are skipped).
    pub points: usize,
}

/// Compares `simulated` (sorted by time) with `experiment` at the experiment's times that the
/// simulation covers. `None` when no experimental point is covered.
#[must_use]
pub fn compare(simulated: &[[f64; 2]], experiment: &[[f64; 2]]) -> Option<Comparison> {
    let diffs: Vec<f64> = experiment
        .iter()
        .filter_map(|p| interpolate(simulated, p[0]).map(|s| s - p[1]))
        .collect();
    if diffs.is_empty() {
        return None;
    }
    let n = diffs.len() as f64;
    Some(Comparison {
        rms: (diffs.iter().map(|d| d * d).sum::<f64>() / n).sqrt(),
        max: diffs.iter().fold(0.0, |m, d| m.max(d.abs())),
        bias: diffs.iter().sum::<f64>() / n,
        points: diffs.len(),
    })
}

/// Membership of each particle in the *bulk*: the largest set of particles connected through
/// links no longer than `link_radius` (m). Splashes and droplets detached by more than the link
/// radius are not in the bulk. Cost O(N · neighbours) with a hashed cell grid.
#[must_use]
pub fn bulk_membership(positions: &[[f32; 3]], link_radius: f32) -> Vec<bool> {
    let n = positions.len();
    if n == 0 || !(link_radius.is_finite() && link_radius > 0.0) {
        return vec![false; n];
    }
    let inv = 1.0 / link_radius;
    let cell_of = |p: &[f32; 3]| {
        [
            (p[0] * inv).floor() as i32,
            (p[1] * inv).floor() as i32,
            (p[2] * inv).floor() as i32,
        ]
    };
    let mut cells: HashMap<[i32; 3], Vec<u32>> = HashMap::new();
    for (i, p) in positions.iter().enumerate() {
        cells.entry(cell_of(p)).or_default().push(i as u32);
    }
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(parent: &mut [u32], mut i: u32) -> u32 {
        while parent[i as usize] != i {
            let up = parent[parent[i as usize] as usize];
            parent[i as usize] = up;
            i = up;
        }
        i
    }
    let r2 = link_radius * link_radius;
    for (i, p) in positions.iter().enumerate() {
        let c = cell_of(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    // Checked: a blown-up run's positions saturate the cell coordinates.
                    let (Some(x), Some(y), Some(z)) = (
                        c[0].checked_add(dx),
                        c[1].checked_add(dy),
                        c[2].checked_add(dz),
                    ) else {
                        continue;
                    };
                    let Some(list) = cells.get(&[x, y, z]) else {
                        continue;
                    };
                    for &j in list {
                        if j as usize <= i {
                            continue;
                        }
                        let q = positions[j as usize];
                        let d2 =
                            (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
                        if d2 <= r2 {
                            let (a, b) = (find(&mut parent, i as u32), find(&mut parent, j));
                            if a != b {
                                parent[a.max(b) as usize] = a.min(b);
                            }
                        }
                    }
                }
            }
        }
    }
    let roots: Vec<u32> = (0..n as u32).map(|i| find(&mut parent, i)).collect();
    let mut sizes: HashMap<u32, usize> = HashMap::new();
    for r in &roots {
        *sizes.entry(*r).or_default() += 1;
    }
    // Largest cluster; ties go to the smallest root so the result is deterministic.
    let biggest = sizes
        .iter()
        .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
        .map(|(root, _)| *root)
        .unwrap_or(0);
    roots.iter().map(|r| *r == biggest).collect()
}

/// Surge front and residual column height of a dam break flowing along +x from a back wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DamBreakMeasures {
    /// Distance from the back wall to the bulk's furthest particle along x, plus half a
    /// spacing (a particle stands for a cube of side Δx, so the initial column gives exactly a), m.
    pub front: f64,
    /// Height of the bulk's highest particle within one support radius of the back wall, plus
    /// half a spacing, m.
    pub height: f64,
    /// Particles in the bulk.
    pub bulk: usize,
    /// All particles.
    pub total: usize,
}

/// Measures the front and residual height of `positions` (m): the bulk is linked with
/// `link_radius` (the support radius r_e); `back_wall_x` and `floor_y` locate the tank.
#[must_use]
pub fn dam_break_measures(
    positions: &[[f32; 3]],
    spacing: f32,
    link_radius: f32,
    back_wall_x: f32,
    floor_y: f32,
) -> DamBreakMeasures {
    let bulk = bulk_membership(positions, link_radius);
    let mut front = f32::NEG_INFINITY;
    let mut height = f32::NEG_INFINITY;
    let mut count = 0;
    for (p, in_bulk) in positions.iter().zip(&bulk) {
        if !in_bulk {
            continue;
        }
        count += 1;
        front = front.max(p[0]);
        if p[0] - back_wall_x <= link_radius {
            height = height.max(p[1]);
        }
    }
    let half = 0.5 * f64::from(spacing);
    DamBreakMeasures {
        front: if count > 0 {
            f64::from(front - back_wall_x) + half
        } else {
            0.0
        },
        height: if height.is_finite() {
            f64::from(height - floor_y) + half
        } else {
            0.0
        },
        bulk: count,
        total: positions.len(),
    }
}

/// Least-squares line y = slope · x + intercept through `points`; `None` for fewer than two
/// distinct x.
#[must_use]
pub fn linear_fit(points: &[[f64; 2]]) -> Option<(f64, f64)> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let mx = points.iter().map(|p| p[0]).sum::<f64>() / n;
    let my = points.iter().map(|p| p[1]).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p[0] - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = points.iter().map(|p| (p[0] - mx) * (p[1] - my)).sum();
    let slope = sxy / sxx;
    Some((slope, my - slope * mx))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_experiments_parse_with_expected_sizes() {
        let all = experiments().expect("embedded CSVs parse");
        let count = |key: &str| all.iter().find(|e| e.key == key).unwrap().points.len();
        assert_eq!(count("mm-2.25in-front"), 15);
        assert_eq!(count("mm-2.25in-front-extended"), 25);
        assert_eq!(count("mm-1.125in-front"), 14);
        assert_eq!(count("mm-2.25in-height"), 17);
        assert_eq!(count("ko-front"), 18, "two digitisations of 9 points");
        for e in &all {
            assert!(
                e.points.windows(2).all(|w| w[0][0] <= w[1][0]),
                "{} sorted",
                e.key
            );
        }
        // Spot values copied from the CSVs.
        let mm = all.iter().find(|e| e.key == "mm-2.25in-front").unwrap();
        assert_eq!(mm.points[0], [0.41, 1.11]);
        assert_eq!(mm.points[14], [3.33, 4.11]);
    }

    #[test]
    fn csv_errors_name_file_and_line() {
        let err = Table::parse("# c\nT,Z\n1,2\n3\n", "x.csv").unwrap_err();
        assert_eq!(err.line, 4);
        assert!(err.to_string().contains("x.csv line 4"), "{err}");
        let table = Table::parse("T,Z\n1,abc\n", "y.csv").unwrap();
        let err = table.pairs("y.csv", "T", "Z", None).unwrap_err();
        assert!(err.message.contains("abc"), "{err}");
        let err = table.pairs("y.csv", "T", "W", None).unwrap_err();
        assert!(err.message.contains("\"W\""), "{err}");
        assert!(Table::parse("# only\n\n", "z.csv").is_err());
    }

    #[test]
    fn csv_filter_selects_rows() {
        let table = Table::parse("s,T,Z\na,1,2\nb,3,4\na,0,5\n", "f.csv").unwrap();
        let rows = table.pairs("f.csv", "T", "Z", Some(("s", "a"))).unwrap();
        assert_eq!(rows, vec![[0.0, 5.0], [1.0, 2.0]]);
    }

    #[test]
    fn normalisations_follow_the_papers() {
        let all = experiments().unwrap();
        let front = all.iter().find(|e| e.key == "mm-2.25in-front").unwrap();
        let height = all.iter().find(|e| e.key == "mm-2.25in-height").unwrap();
        let (a, g) = (0.05715, 9.81);
        // T = t √(2g/a) = n t √(g/a) with n = √2; τ = t √(g/a).
        let t = 0.1;
        assert!((front.normalised_time(t, g) - t * (2.0 * g / a).sqrt()).abs() < 1e-12);
        assert!(
            (front.normalised_time(t, g) - 2f64.sqrt() * height.normalised_time(t, g)).abs()
                < 1e-12
        );
        assert!((front.normalised_value(2.0 * a) - 2.0).abs() < 1e-12);
        // H = η/(2a): the initial column (η = 2a) has H = 1.
        assert!((height.normalised_value(2.0 * a) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn interpolation_is_linear_and_bounded() {
        let curve = [[0.0, 0.0], [1.0, 2.0], [3.0, 3.0]];
        assert_eq!(interpolate(&curve, 0.5), Some(1.0));
        assert_eq!(interpolate(&curve, 2.0), Some(2.5));
        assert_eq!(interpolate(&curve, 3.0), Some(3.0));
        assert_eq!(interpolate(&curve, 0.0), Some(0.0));
        assert_eq!(interpolate(&curve, -0.1), None);
        assert_eq!(interpolate(&curve, 3.1), None);
        assert_eq!(interpolate(&[], 1.0), None);
    }

    #[test]
    fn comparison_of_a_shifted_curve_reports_the_shift() {
        // A synthetic simulation running 0.1 ahead of a synthetic experiment everywhere.
        let exp: Vec<[f64; 2]> = (0..10)
            .map(|i| [f64::from(i) * 0.3, 1.0 + 0.4 * f64::from(i)])
            .collect();
        let sim: Vec<[f64; 2]> = (0..100)
            .map(|i| {
                let t = f64::from(i) * 0.03;
                [t, 1.0 + 0.4 / 0.3 * t + 0.1]
            })
            .collect();
        let c = compare(&sim, &exp).unwrap();
        assert_eq!(c.points, 10, "every experimental point is covered");
        assert!((c.rms - 0.1).abs() < 1e-9, "{c:?}");
        assert!((c.max - 0.1).abs() < 1e-9);
        assert!((c.bias - 0.1).abs() < 1e-9);
        // A shorter simulation only compares the points it covers.
        let c = compare(&sim[..50], &exp).unwrap();
        assert_eq!(c.points, 5);
        assert!(compare(&[], &exp).is_none());
    }

    /// A column of lattice particles plus detached droplets.
    fn column_with_droplets(spacing: f32) -> Vec<[f32; 3]> {
        let mut p = Vec::new();
        for i in 0..10 {
            for j in 0..20 {
                for k in 0..3 {
                    p.push([
                        (i as f32 + 0.5) * spacing,
                        (j as f32 + 0.5) * spacing,
                        (k as f32 + 0.5) * spacing,
                    ]);
                }
            }
        }
        // A droplet far ahead and one high above: not part of the bulk.
        p.push([30.0 * spacing, 0.5 * spacing, 0.5 * spacing]);
        p.push([0.5 * spacing, 40.0 * spacing, 0.5 * spacing]);
        // A particle 1.9 Δx ahead of the column's last layer (at 9.5 Δx), within a link radius
        // of 2 Δx: part of the bulk.
        p.push([11.4 * spacing, 0.5 * spacing, 0.5 * spacing]);
        p
    }

    #[test]
    fn bulk_excludes_detached_droplets() {
        let dx = 0.01;
        let p = column_with_droplets(dx);
        let bulk = bulk_membership(&p, 2.0 * dx);
        let n = p.len();
        assert_eq!(bulk.iter().filter(|b| **b).count(), 600 + 1);
        assert!(!bulk[n - 3] && !bulk[n - 2] && bulk[n - 1]);
    }

    /// A blown-up run's positions (beyond ±2³¹ link radii, infinite, NaN) are measured without
    /// overflow: they saturate into far cells and link to nothing.
    #[test]
    fn bulk_survives_blown_up_positions() {
        let mut positions = vec![[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [1.0, 0.0, 0.0]];
        positions.extend([
            [3.0e38, 0.0, 0.0],
            [-3.0e38, 1.0e30, 0.0],
            [f32::INFINITY, 0.0, f32::NEG_INFINITY],
            [f32::NAN, 0.0, 0.0],
        ]);
        let bulk = bulk_membership(&positions, 0.6);
        assert_eq!(bulk, [true, true, true, false, false, false, false]);
    }

    #[test]
    fn bulk_matches_brute_force_components() {
        // Pseudo-random points (xorshift) against an O(N²) flood fill.
        let mut s = 0x2545_f491_u32;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            (s as f32) / (u32::MAX as f32)
        };
        let p: Vec<[f32; 3]> = (0..400)
            .map(|_| [next(), next() * 0.5, next() * 0.2])
            .collect();
        let r = 0.06;
        let bulk = bulk_membership(&p, r);
        // Brute force: components by flood fill.
        let n = p.len();
        let mut label = vec![usize::MAX; n];
        let mut sizes = Vec::new();
        for start in 0..n {
            if label[start] != usize::MAX {
                continue;
            }
            let id = sizes.len();
            let mut stack = vec![start];
            label[start] = id;
            let mut size = 0;
            while let Some(i) = stack.pop() {
                size += 1;
                for j in 0..n {
                    let d2: f32 = (0..3).map(|a| (p[i][a] - p[j][a]).powi(2)).sum();
                    if label[j] == usize::MAX && d2 <= r * r {
                        label[j] = id;
                        stack.push(j);
                    }
                }
            }
            sizes.push(size);
        }
        let biggest = sizes.iter().max().unwrap();
        let in_bulk = bulk.iter().filter(|b| **b).count();
        assert_eq!(in_bulk, *biggest);
        // Every bulk member shares one brute-force label.
        let labels: std::collections::BTreeSet<usize> =
            (0..n).filter(|i| bulk[*i]).map(|i| label[i]).collect();
        assert_eq!(labels.len(), 1);
    }

    #[test]
    fn initial_column_measures_a_and_2a() {
        let dx = 0.01;
        let p = column_with_droplets(dx);
        let m = dam_break_measures(&p, dx, 2.0 * dx, 0.0, 0.0);
        // The attached particle at 11.4 Δx is the front (+ Δx/2); the column itself is 10 Δx wide,
        // 20 Δx high.
        assert!((m.front - 11.9 * f64::from(dx)).abs() < 1e-6, "{m:?}");
        assert!((m.height - 20.0 * f64::from(dx)).abs() < 1e-6, "{m:?}");
        assert_eq!(m.total, 603);
        let m = dam_break_measures(&p[..600], dx, 2.0 * dx, 0.0, 0.0);
        assert!((m.front - 10.0 * f64::from(dx)).abs() < 1e-6, "{m:?}");
    }

    #[test]
    fn linear_fit_recovers_a_line() {
        let pts: Vec<[f64; 2]> = (0..5)
            .map(|i| [f64::from(i), 3.0 * f64::from(i) - 1.0])
            .collect();
        let (m, c) = linear_fit(&pts).unwrap();
        assert!((m - 3.0).abs() < 1e-12 && (c + 1.0).abs() < 1e-12);
        assert!(linear_fit(&pts[..1]).is_none());
        assert!(linear_fit(&[[1.0, 0.0], [1.0, 2.0]]).is_none());
    }
}
