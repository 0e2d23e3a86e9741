//! [`EdgeCorrections`]: the edge and corner corrections of the covered-share density weight of
//! orthogonal flat walls, built in f64 by [`WallWeightFunctions`] and tabulated in f32.

use crate::error::WallWeightError;
use crate::functions::{WallWeightFunctions, WeightMethod};
use sph_kernels::Kernel;

/// [`WallWeightFunctions::edge_density_correction`] on an `EDGE_SIDE × EDGE_SIDE` grid over
/// `[0, r_e]²`, evaluated by bilinear interpolation (the function is smooth and symmetric, and 0
/// on the grid's far rows, so the interpolant is continuous where it meets 0 beyond `r_e`).
#[derive(Debug, Clone, PartialEq)]
struct EdgeTable {
    /// Row-major, `values[i * EDGE_SIDE + j]` at `(i, j) · step`.
    values: Vec<f32>,
}

/// Samples per side of the [`EdgeTable`] (step `r_e / 64`; the measured interpolation error is
/// in [`CorrectionAccuracy::edge_max_relative`]).
const EDGE_SIDE: usize = 65;

/// Samples of the line integral the edge table is built from (linear interpolation between
/// them: a relative error near 1e-8 for a kernel varying on the scale of r_e).
const LINE_SAMPLES: usize = 2049;

/// Linear interpolation at `x ≥ 0` of `values` sampled every `step` from 0 (the last interval
/// extended beyond the samples).
fn linear_at(values: &[f64], step: f64, x: f64) -> f64 {
    let t = x / step;
    let i = (t as usize).min(values.len() - 2);
    let u = t - i as f64;
    values[i] + (values[i + 1] - values[i]) * u
}

impl EdgeTable {
    /// Every grid point of a function without symmetry.
    fn general(value: impl Fn(f64, f64) -> f64, step: f64) -> Self {
        let mut values = vec![0.0f32; EDGE_SIDE * EDGE_SIDE];
        for i in 0..EDGE_SIDE {
            for j in 0..EDGE_SIDE {
                values[i * EDGE_SIDE + j] = value(i as f64 * step, j as f64 * step) as f32;
            }
        }
        Self { values }
    }

    fn new(value: impl Fn(f64, f64) -> f64, step: f64) -> Self {
        let mut values = vec![0.0f32; EDGE_SIDE * EDGE_SIDE];
        for i in 0..EDGE_SIDE {
            for j in 0..=i {
                let v = value(i as f64 * step, j as f64 * step) as f32;
                values[i * EDGE_SIDE + j] = v;
                values[j * EDGE_SIDE + i] = v;
            }
        }
        Self { values }
    }

    /// At `(t1, t2)` = distances / step, both finite and in `[0, EDGE_SIDE − 1)`.
    #[inline]
    fn eval(&self, t1: f32, t2: f32) -> f32 {
        let (i, j) = (
            (t1 as usize).min(EDGE_SIDE - 2),
            (t2 as usize).min(EDGE_SIDE - 2),
        );
        let (u, v) = (t1 - i as f32, t2 - j as f32);
        let at = |a: usize, b: usize| self.values[a * EDGE_SIDE + b];
        let lower = at(i, j) + (at(i + 1, j) - at(i, j)) * u;
        let upper = at(i, j + 1) + (at(i + 1, j + 1) - at(i, j + 1)) * u;
        lower + (upper - lower) * v
    }
}

/// [`WallWeightFunctions::corner_density_correction`] on a `CORNER_SIDE³` grid over
/// `[0, r_e]³`, evaluated by trilinear interpolation (0 on the far faces, like [`EdgeTable`]).
#[derive(Debug, Clone, PartialEq)]
struct CornerTable {
    /// `values[(i * CORNER_SIDE + j) * CORNER_SIDE + k]` at `(i, j, k) · step`.
    values: Vec<f32>,
}

/// Samples per side of the [`CornerTable`] (step `r_e / 16`).
const CORNER_SIDE: usize = 17;

impl CornerTable {
    /// A function symmetric in its last two arguments only.
    fn symmetric_in_last_two(value: impl Fn(f64, f64, f64) -> f64, step: f64) -> Self {
        let n = CORNER_SIDE;
        let mut values = vec![0.0f32; n * n * n];
        for i in 0..n {
            for j in 0..n {
                for k in 0..=j {
                    let v = value(i as f64 * step, j as f64 * step, k as f64 * step) as f32;
                    values[(i * n + j) * n + k] = v;
                    values[(i * n + k) * n + j] = v;
                }
            }
        }
        Self { values }
    }

    fn new(value: impl Fn(f64, f64, f64) -> f64, step: f64) -> Self {
        let n = CORNER_SIDE;
        let mut values = vec![0.0f32; n * n * n];
        for i in 0..n {
            for j in 0..=i {
                for k in 0..=j {
                    let v = value(i as f64 * step, j as f64 * step, k as f64 * step) as f32;
                    for (a, b, c) in [
                        (i, j, k),
                        (i, k, j),
                        (j, i, k),
                        (j, k, i),
                        (k, i, j),
                        (k, j, i),
                    ] {
                        values[(a * n + b) * n + c] = v;
                    }
                }
            }
        }
        Self { values }
    }

    /// At `t` = distances / step, each finite and in `[0, CORNER_SIDE − 1)`.
    #[inline]
    fn eval(&self, t: [f32; 3]) -> f32 {
        let n = CORNER_SIDE;
        let i = t.map(|t| (t as usize).min(n - 2));
        let u = [t[0] - i[0] as f32, t[1] - i[1] as f32, t[2] - i[2] as f32];
        let at = |a: usize, b: usize, c: usize| self.values[(a * n + b) * n + c];
        let line =
            |a: usize, b: usize| at(a, b, i[2]) + (at(a, b, i[2] + 1) - at(a, b, i[2])) * u[2];
        let face = |a: usize| line(a, i[1]) + (line(a, i[1] + 1) - line(a, i[1])) * u[1];
        face(i[0]) + (face(i[0] + 1) - face(i[0])) * u[0]
    }
}

/// How far the f32 tables of [`EdgeCorrections`] are from the f64 functions, measured when
/// they are built: the edge table at the centre of every grid cell, the corner table at the
/// centres of every other cell layer of the sorted octant (`d1 ≥ d2 ≥ d3`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrectionAccuracy {
    /// Largest `|table − direct|` of [`EdgeCorrections::edge`], 1/m³.
    pub edge_max_abs: f64,
    /// `edge_max_abs` over the interior sum `S` (the density it corrects).
    pub edge_max_relative: f64,
    /// Largest `|table − direct|` of [`EdgeCorrections::corner`], 1/m³.
    pub corner_max_abs: f64,
    /// `corner_max_abs` over `S`.
    pub corner_max_relative: f64,
    /// Largest `|table − direct|` of [`EdgeCorrections::edge_gradient`], 1/m⁴ (0 without a
    /// gradient kernel).
    pub edge_gradient_max_abs: f64,
    /// `edge_gradient_max_abs` over the largest `|edge_gradient|`.
    pub edge_gradient_max_relative: f64,
    /// Largest `|table − direct|` of [`EdgeCorrections::corner_gradient`], 1/m⁴.
    pub corner_gradient_max_abs: f64,
    /// `corner_gradient_max_abs` over the largest `|corner_gradient|`.
    pub corner_gradient_max_relative: f64,
}

/// The corrections that make the covered-share density weight `S (1 − Π_k (1 − w_k/S))` of
/// orthogonal flat walls (a box's faces) the weight of their union: at an edge
/// ([`edge`](Self::edge), [`WallWeightFunctions::edge_density_correction`]) and at a corner of
/// three, besides its three edges ([`corner`](Self::corner),
/// [`WallWeightFunctions::corner_density_correction`]). The covered share is exact only for a
/// separable kernel; with the radial kernels of SPH, at the rest lattice's edge and corner sites
/// next to a box's faces it falls 0.7 % and 1.6 % short of what its walls give alone (poly6,
/// r_e = 2Δx), as much as the hydrostatic compression that c = 10 v_max allows. Built only for
/// scenes that have such walls (a solver asks for it).
///
/// ```
/// use sph_kernels::{Poly6, Viscosity};
/// use wall_weights::{EdgeCorrections, WallWeightTable, WeightMethod};
///
/// let (spacing, support_radius) = (0.02, 0.04);
/// let poly6 = Poly6::new(support_radius);
/// let table = WallWeightTable::build(&poly6, &Viscosity::new(support_radius), spacing,
///     WeightMethod::Lattice, 1000)?;
/// let corrections = EdgeCorrections::build(&poly6, spacing, WeightMethod::Lattice)?;
/// // A particle Δx/2 from two orthogonal walls: the covered share, corrected.
/// let (w, s) = (table.density(0.01), table.interior_density_sum() as f32);
/// let union = s * (1.0 - (1.0 - w / s).powi(2)) + corrections.edge(0.01, 0.01);
/// assert!(union > 2.0 * w - w * w / s); // the covered share counts the solid behind both too often
/// assert_eq!(corrections.edge(0.04, 0.01), 0.0); // out of reach of one wall: nothing
/// assert!(corrections.accuracy().edge_max_relative < 3e-5);
/// # Ok::<(), wall_weights::WallWeightError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeCorrections {
    /// [`Self::edge_gradient`] and [`Self::corner_gradient`] (built by
    /// [`Self::build_with_gradient`]).
    gradient: Option<(EdgeTable, CornerTable)>,
    edge: EdgeTable,
    /// `(EDGE_SIDE − 1) / r_e`.
    edge_inv_step: f32,
    corner: CornerTable,
    /// `(CORNER_SIDE − 1) / r_e`.
    corner_inv_step: f32,
    support_radius: f32,
    accuracy: CorrectionAccuracy,
}

impl EdgeCorrections {
    /// The corrections for the density kernel `density_kernel` (eq. 22's `W`) at fluid spacing
    /// `spacing` (m) and wall construction `method`, as [`crate::WallWeightTable`] builds the
    /// density weight (same checks: the support radius within `[spacing, 64 · spacing]`).
    pub fn build<KD: Kernel>(
        density_kernel: &KD,
        spacing: f64,
        method: WeightMethod,
    ) -> Result<Self, WallWeightError> {
        Self::build_tables(density_kernel, None::<&KD>, spacing, method)
    }

    /// [`Self::build`] and the pressure-gradient corrections of the same walls for
    /// `gradient_kernel` (the pressure force's kernel, sharing the density kernel's support
    /// radius): [`Self::edge_gradient`] and [`Self::corner_gradient`]. The corner table of the
    /// continuous method takes longest (≈ 0.5 s in release: a triple quadrature per point).
    pub fn build_with_gradient<KD: Kernel, KG: Kernel>(
        density_kernel: &KD,
        gradient_kernel: &KG,
        spacing: f64,
        method: WeightMethod,
    ) -> Result<Self, WallWeightError> {
        crate::functions::check_gradient_radius(density_kernel, gradient_kernel)?;
        Self::build_tables(density_kernel, Some(gradient_kernel), spacing, method)
    }

    fn build_tables<KD: Kernel, KG: Kernel>(
        density_kernel: &KD,
        gradient_kernel: Option<&KG>,
        spacing: f64,
        method: WeightMethod,
    ) -> Result<Self, WallWeightError> {
        let functions = WallWeightFunctions::new(density_kernel, density_kernel, spacing, method)?;
        let support_radius = functions.support_radius();
        // The edge correction from a fine table of the density kernel's line integral.
        let line_step = support_radius / (LINE_SAMPLES - 1) as f64;
        let line_values: Vec<f64> = (0..LINE_SAMPLES)
            .map(|i| functions.density_line_integral(i as f64 * line_step))
            .collect();
        let line = |rho: f64| linear_at(&line_values, line_step, rho);
        let edge_step = support_radius / (EDGE_SIDE - 1) as f64;
        let edge_direct = |d1: f64, d2: f64| functions.edge_density_correction_with(&line, d1, d2);
        let corner_step = support_radius / (CORNER_SIDE - 1) as f64;
        let corner_direct =
            |d1: f64, d2: f64, d3: f64| functions.corner_density_correction(d1, d2, d3);
        // The gradient kernel's line integral, tabulated like the density kernel's.
        let gradient_line: Option<Vec<f64>> = gradient_kernel.map(|kernel| {
            (0..LINE_SAMPLES)
                .map(|i| {
                    crate::functions::line_integral_of(
                        &|u| kernel.value_f64(u),
                        support_radius,
                        i as f64 * line_step,
                    )
                })
                .collect()
        });
        let gradient_line_at = |rho: f64| {
            linear_at(
                gradient_line.as_deref().unwrap_or(&[0.0, 0.0]),
                line_step,
                rho,
            )
        };
        let edge_gradient_direct = |d1: f64, d2: f64| {
            gradient_kernel.map_or(0.0, |k| {
                functions.edge_gradient_correction_with(k, &gradient_line_at, d1, d2)
            })
        };
        let corner_gradient_direct = |d1: f64, d2: f64, d3: f64| {
            gradient_kernel.map_or(0.0, |k| functions.corner_gradient_correction(k, d1, d2, d3))
        };
        let gradient = gradient_kernel.map(|_| {
            (
                EdgeTable::general(edge_gradient_direct, edge_step),
                CornerTable::symmetric_in_last_two(corner_gradient_direct, corner_step),
            )
        });
        let mut corrections = Self {
            gradient,
            edge: EdgeTable::new(edge_direct, edge_step),
            edge_inv_step: (1.0 / edge_step) as f32,
            corner: CornerTable::new(corner_direct, corner_step),
            corner_inv_step: (1.0 / corner_step) as f32,
            support_radius: support_radius as f32,
            accuracy: CorrectionAccuracy {
                edge_max_abs: 0.0,
                edge_max_relative: 0.0,
                corner_max_abs: 0.0,
                corner_max_relative: 0.0,
                edge_gradient_max_abs: 0.0,
                edge_gradient_max_relative: 0.0,
                corner_gradient_max_abs: 0.0,
                corner_gradient_max_relative: 0.0,
            },
        };
        let mut edge_err = 0.0f64;
        for i in 0..EDGE_SIDE - 1 {
            for j in 0..=i {
                let (d1, d2) = (
                    ((i as f64 + 0.5) * edge_step) as f32,
                    ((j as f64 + 0.5) * edge_step) as f32,
                );
                let direct = edge_direct(f64::from(d1), f64::from(d2));
                edge_err = edge_err.max((f64::from(corrections.edge(d1, d2)) - direct).abs());
            }
        }
        let mut corner_err = 0.0f64;
        for i in 0..CORNER_SIDE - 1 {
            for j in 0..=i {
                for k in (0..=j).step_by(2) {
                    let d = [i, j, k].map(|c| ((c as f64 + 0.5) * corner_step) as f32);
                    let direct = corner_direct(f64::from(d[0]), f64::from(d[1]), f64::from(d[2]));
                    corner_err = corner_err
                        .max((f64::from(corrections.corner(d[0], d[1], d[2])) - direct).abs());
                }
            }
        }
        // The gradient tables at the cell centres (all of the edge grid; every other layer of
        // the corner grid's first argument), against their largest value.
        let (mut edge_gradient_err, mut edge_gradient_peak) = (0.0f64, 0.0f64);
        let (mut corner_gradient_err, mut corner_gradient_peak) = (0.0f64, 0.0f64);
        if let Some((edge_table, corner_table)) = &corrections.gradient {
            let peak =
                |values: &[f32]| values.iter().fold(0.0f64, |m, v| m.max(f64::from(v.abs())));
            edge_gradient_peak = peak(&edge_table.values);
            corner_gradient_peak = peak(&corner_table.values);
            for i in 0..EDGE_SIDE - 1 {
                for j in 0..EDGE_SIDE - 1 {
                    let (d1, d2) = (
                        ((i as f64 + 0.5) * edge_step) as f32,
                        ((j as f64 + 0.5) * edge_step) as f32,
                    );
                    let direct = edge_gradient_direct(f64::from(d1), f64::from(d2));
                    edge_gradient_err = edge_gradient_err
                        .max((f64::from(corrections.edge_gradient(d1, d2)) - direct).abs());
                }
            }
            for i in (0..CORNER_SIDE - 1).step_by(2) {
                for j in 0..CORNER_SIDE - 1 {
                    for k in 0..=j {
                        let d = [i, j, k].map(|c| ((c as f64 + 0.5) * corner_step) as f32);
                        let direct = corner_gradient_direct(
                            f64::from(d[0]),
                            f64::from(d[1]),
                            f64::from(d[2]),
                        );
                        corner_gradient_err = corner_gradient_err.max(
                            (f64::from(corrections.corner_gradient(d[0], d[1], d[2])) - direct)
                                .abs(),
                        );
                    }
                }
            }
        }
        let relative = |err: f64, peak: f64| if peak > 0.0 { err / peak } else { 0.0 };
        let s = functions.interior_density_sum();
        corrections.accuracy = CorrectionAccuracy {
            edge_max_abs: edge_err,
            edge_max_relative: edge_err / s,
            corner_max_abs: corner_err,
            corner_max_relative: corner_err / s,
            edge_gradient_max_abs: edge_gradient_err,
            edge_gradient_max_relative: relative(edge_gradient_err, edge_gradient_peak),
            corner_gradient_max_abs: corner_gradient_err,
            corner_gradient_max_relative: relative(corner_gradient_err, corner_gradient_peak),
        };
        Ok(corrections)
    }

    /// The correction (1/m³) to add to the covered-share density weight of two orthogonal flat
    /// walls at distances `d1`, `d2` (m) from a particle, which makes it the wall weight of the
    /// union of the two half-spaces: `S (1 − (1 − w₁/S)(1 − w₂/S)) + C(d₁, d₂)`, `w` the
    /// [`crate::WallWeightTable::density`] weights, `S` the interior sum (see
    /// [`WallWeightFunctions::edge_density_correction`]). 0 when either distance is at least
    /// `r_e`; negative distances clamp to 0; NaN for NaN. Bilinear on a 65 × 65 grid.
    #[inline]
    #[must_use]
    pub fn edge(&self, d1: f32, d2: f32) -> f32 {
        if d1.is_nan() || d2.is_nan() {
            return f32::NAN;
        }
        if d1 >= self.support_radius || d2 >= self.support_radius {
            return 0.0;
        }
        self.edge.eval(
            d1.max(0.0) * self.edge_inv_step,
            d2.max(0.0) * self.edge_inv_step,
        )
    }

    /// The correction (1/m³) to add, besides the three edges' [`edge`](Self::edge)
    /// corrections, to the covered-share density weight of three mutually orthogonal flat walls
    /// at distances `d1`, `d2`, `d3` (m) (a box corner; see
    /// [`WallWeightFunctions::corner_density_correction`]). 0 when any distance is at least
    /// `r_e`; negative distances clamp to 0; NaN for NaN. Trilinear on a 17³ grid.
    #[inline]
    #[must_use]
    pub fn corner(&self, d1: f32, d2: f32, d3: f32) -> f32 {
        let d = [d1, d2, d3];
        if d.iter().any(|d| d.is_nan()) {
            return f32::NAN;
        }
        if d.iter().any(|&d| d >= self.support_radius) {
            return 0.0;
        }
        self.corner
            .eval(d.map(|d| d.max(0.0) * self.corner_inv_step))
    }

    /// Whether the pressure-gradient corrections were built ([`Self::build_with_gradient`]).
    #[must_use]
    pub fn has_gradient(&self) -> bool {
        self.gradient.is_some()
    }

    /// `∂O/∂d₁` (1/m⁴, ≤ 0) of two orthogonal flat walls at distances `d1`, `d2` (m) from a
    /// particle, for the gradient kernel ([`WallWeightFunctions::edge_gradient_correction`]):
    /// the union's `Σ_k ∇W` is the walls' `−(G₁ n₁ + G₂ n₂)` minus
    /// `edge_gradient(d1, d2) n₁ + edge_gradient(d2, d1) n₂` (a mirrored wall pressure pushes
    /// along `−Σ_k ∇W`: the overlap counted twice pushes too hard). 0 when either distance is at
    /// least `r_e` or without gradient tables ([`Self::build`]); negative distances clamp to 0; NaN
    /// for NaN. Bilinear on a 65 × 65 grid.
    #[inline]
    #[must_use]
    pub fn edge_gradient(&self, d1: f32, d2: f32) -> f32 {
        let Some((table, _)) = &self.gradient else {
            return 0.0;
        };
        if d1.is_nan() || d2.is_nan() {
            return f32::NAN;
        }
        if d1 >= self.support_radius || d2 >= self.support_radius {
            return 0.0;
        }
        table.eval(
            d1.max(0.0) * self.edge_inv_step,
            d2.max(0.0) * self.edge_inv_step,
        )
    }

    /// `∂O₁₂₃/∂d₁` (1/m⁴, ≤ 0) of three mutually orthogonal flat walls at distances `d1`, `d2`,
    /// `d3` (m) ([`WallWeightFunctions::corner_gradient_correction`]): the union's `Σ_k ∇W`
    /// takes `+(corner_gradient(d1, d2, d3) n₁ + corner_gradient(d2, d1, d3) n₂ +
    /// corner_gradient(d3, d1, d2) n₃)` besides its three edges' [`Self::edge_gradient`]s. 0 when
    /// any distance is at least `r_e` or without gradient tables; negative distances clamp to 0;
    /// NaN for NaN. Trilinear on a 17³ grid.
    #[inline]
    #[must_use]
    pub fn corner_gradient(&self, d1: f32, d2: f32, d3: f32) -> f32 {
        let Some((_, table)) = &self.gradient else {
            return 0.0;
        };
        let d = [d1, d2, d3];
        if d.iter().any(|d| d.is_nan()) {
            return f32::NAN;
        }
        if d.iter().any(|&d| d >= self.support_radius) {
            return 0.0;
        }
        table.eval(d.map(|d| d.max(0.0) * self.corner_inv_step))
    }

    /// The interpolation error measured when the tables were built.
    #[must_use]
    pub fn accuracy(&self) -> CorrectionAccuracy {
        self.accuracy
    }
}
