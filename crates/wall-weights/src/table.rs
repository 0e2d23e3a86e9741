//! [`WallWeightTable`]: the wall weight functions built in f64, stored as samples on
//! `[0, r_e]`, evaluated in f32 by monotone cubic Hermite interpolation.

use crate::error::WallWeightError;
use crate::functions::{
    WallWeightFunctions, WeightMethod, check_gradient_radius, interior_gradient_moment_of,
};
use sph_kernels::Kernel;

/// The largest accepted number of table samples.
pub const MAX_SAMPLES: usize = 1 << 22;

/// One tabulated function: values and slopes × sample step at equally spaced distances.
#[derive(Debug, Clone, PartialEq)]
struct HermiteTable {
    values: Vec<f32>,
    /// `dV/dd · step`, limited (Fritsch & Carlson 1980) so monotone data stay monotone.
    scaled_slopes: Vec<f32>,
}

impl HermiteTable {
    fn new(values: &[f64], slopes: &[f64], step: f64) -> Self {
        let mut m: Vec<f64> = slopes.iter().map(|s| s * step).collect();
        // Fritsch–Carlson limiter: with exact slopes the cubic is monotone wherever
        // α² + β² ≤ 9 (α, β: end slopes over the secant); near the support radius, where the
        // functions vanish like (r_e − d)⁴ or (r_e − d)⁵, exact slopes exceed that and the
        // cubic would dip below zero. Shrinking slopes never breaks the previous interval.
        for k in 0..values.len() - 1 {
            let secant = values[k + 1] - values[k];
            if secant == 0.0 {
                m[k] = 0.0;
                m[k + 1] = 0.0;
                continue;
            }
            let mut alpha = m[k] / secant;
            let mut beta = m[k + 1] / secant;
            if alpha < 0.0 {
                alpha = 0.0;
            }
            if beta < 0.0 {
                beta = 0.0;
            }
            let norm2 = alpha * alpha + beta * beta;
            if norm2 > 9.0 {
                let tau = 3.0 / norm2.sqrt();
                alpha *= tau;
                beta *= tau;
            }
            m[k] = alpha * secant;
            m[k + 1] = beta * secant;
        }
        Self {
            values: values.iter().map(|&v| v as f32).collect(),
            scaled_slopes: m.iter().map(|&s| s as f32).collect(),
        }
    }

    /// The cubic at a point located once for several tables of the same sampling.
    #[inline]
    fn eval_at(&self, at: &HermitePoint) -> f32 {
        let i = at.index;
        let (v0, v1) = (self.values[i], self.values[i + 1]);
        let (m0, m1) = (self.scaled_slopes[i], self.scaled_slopes[i + 1]);
        at.h00 * v0 + at.h10 * m0 + at.h01 * v1 - at.h11 * m1
    }
}

/// Where `t = distance / step` falls in a table of `len` samples: the interval and the four
/// cubic Hermite basis weights (shared by every table of the same sampling).
struct HermitePoint {
    index: usize,
    h00: f32,
    h10: f32,
    h01: f32,
    h11: f32,
}

impl HermitePoint {
    #[inline]
    fn new(t: f32, len: usize) -> Self {
        // t = distance / step ≥ 0, finite, < samples − 1 (checked by the caller).
        let index = (t as usize).min(len - 2);
        let u = t - index as f32;
        let v = 1.0 - u;
        Self {
            index,
            h00: v * v * (1.0 + 2.0 * u),
            h10: v * v * u,
            h01: u * u * (3.0 - 2.0 * u),
            h11: u * u * v,
        }
    }
}

/// All five tabulated wall weights at one distance, from [`WallWeightTable::weights`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WallWeights {
    /// [`WallWeightTable::density`], 1/m³.
    pub density: f32,
    /// [`WallWeightTable::viscosity`], 1/m⁵.
    pub viscosity: f32,
    /// [`WallWeightTable::pressure_gradient`], 1/m⁴.
    pub pressure_gradient: f32,
    /// `α` of [`WallWeightTable::gradient_moments`], 1/m³.
    pub gradient_moment_normal: f32,
    /// `β` of [`WallWeightTable::gradient_moments`], 1/m³.
    pub gradient_moment_tangential: f32,
}

/// How far the f32 table is from the f64 functions it tabulates, measured when the table is
/// built at three probes inside every interval (¼, ½, ¾ of the step; the cubic's error peaks at ½).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InterpolationAccuracy {
    /// Largest `|table − direct|` of the density weight, 1/m³.
    pub density_max_abs: f64,
    /// `density_max_abs` over the largest density weight (the value at `d = 0`).
    pub density_max_relative: f64,
    /// Largest `|table − direct|` of the viscosity weight, 1/m⁵.
    pub viscosity_max_abs: f64,
    /// `viscosity_max_abs` over the largest `|viscosity weight|`.
    pub viscosity_max_relative: f64,
    /// Largest `|table − direct|` of the pressure-gradient weight, 1/m⁴.
    pub pressure_gradient_max_abs: f64,
    /// `pressure_gradient_max_abs` over the largest pressure-gradient weight.
    pub pressure_gradient_max_relative: f64,
    /// Largest `|table − direct|` of the normal gradient moment `α`, 1/m³.
    pub gradient_moment_normal_max_abs: f64,
    /// `gradient_moment_normal_max_abs` over the largest `α`.
    pub gradient_moment_normal_max_relative: f64,
    /// Largest `|table − direct|` of the tangential gradient moment `β`, 1/m³.
    pub gradient_moment_tangential_max_abs: f64,
    /// `gradient_moment_tangential_max_abs` over the largest `β`.
    pub gradient_moment_tangential_max_relative: f64,
    /// Number of probe distances.
    pub probes: usize,
}

/// One stored sample of a [`WallWeightTable`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableSample {
    /// Distance to the wall, m.
    pub distance: f32,
    /// `Σ_k W(r_ik)`, 1/m³.
    pub density: f32,
    /// `Σ_k ∇²W_visc(r_ik)`, 1/m⁵.
    pub viscosity: f32,
    /// `G` with `Σ_k ∇W(x_i − x_k) = −G n`, 1/m⁴.
    pub pressure_gradient: f32,
    /// `α`, the normal part of `Σ_k (x_k − x_i) ⊗ ∇W(x_i − x_k)`, 1/m³.
    pub gradient_moment_normal: f32,
    /// `β`, its tangential part, 1/m³.
    pub gradient_moment_tangential: f32,
}

/// The wall weight functions `Z_ρ/m` and `Z_ν ρ0/m` of Harada et al. 2007 (eqs. 22, 25, §4.4),
/// the wall's pressure-gradient weight `G` (mirrored pressure, eq. 11; see
/// [`WallWeightFunctions::pressure_gradient`]) and its second gradient moments `α`, `β`
/// (hydrostatic wall pressure; see [`WallWeightFunctions::gradient_moments`]), tabulated on
/// `[0, r_e]`: built in f64 by [`WallWeightFunctions`], stored as `samples` equally spaced values
/// with slopes, evaluated in f32 by monotone cubic Hermite interpolation.
///
/// Conventions: fluid at rest sits in layers `Δx/2, 3Δx/2, …` from the wall,
/// [`rest_distance`](Self::rest_distance) = Δx/2 (eq. 26); see [`WallWeightFunctions`].
#[derive(Debug, Clone, PartialEq)]
pub struct WallWeightTable {
    density: HermiteTable,
    viscosity: HermiteTable,
    pressure_gradient: HermiteTable,
    gradient_moment_normal: HermiteTable,
    gradient_moment_tangential: HermiteTable,
    inv_step: f32,
    step: f64,
    support_radius: f32,
    spacing: f32,
    rest_distance: f32,
    method: WeightMethod,
    interior_density_sum: f64,
    interior_gradient_moment: f64,
    continuous_wall_offset: f64,
    accuracy: InterpolationAccuracy,
}

impl WallWeightTable {
    /// Builds the table for a fluid of initial spacing `spacing` (m): `density_kernel` gives the
    /// density weight (eq. 22), `viscosity_kernel`'s Laplacian the viscosity weight (eq. 25);
    /// both must share one support radius in `[spacing, 64 · spacing]`. `samples ≥ 2` points on
    /// `[0, r_e]`; about 1000 keep the interpolation error near f32 rounding
    /// ([`interpolation_accuracy`](Self::interpolation_accuracy) reports it).
    ///
    /// The pressure-gradient weight ([`pressure_gradient`](Self::pressure_gradient)) and the
    /// gradient moments ([`gradient_moments`](Self::gradient_moments)) use the density kernel's
    /// own gradient; a solver whose pressure force uses another kernel (spiky,
    /// eq. 19) builds with [`build_with_gradient`](Self::build_with_gradient) instead.
    pub fn build<KD: Kernel, KV: Kernel>(
        density_kernel: &KD,
        viscosity_kernel: &KV,
        spacing: f64,
        method: WeightMethod,
        samples: usize,
    ) -> Result<Self, WallWeightError> {
        Self::build_with_gradient(
            density_kernel,
            viscosity_kernel,
            density_kernel,
            spacing,
            method,
            samples,
        )
    }

    /// [`build`](Self::build) with the pressure-gradient weight and the gradient moments taken
    /// from `gradient_kernel`
    /// (the kernel whose gradient the pressure force of eq. 11 uses, spiky in the paper), which
    /// must share the density kernel's support radius. The geometry (spacing, method, interior
    /// sum `S`, continuous offset `δ`) is the density weight's; see
    /// [`WallWeightFunctions::pressure_gradient`].
    pub fn build_with_gradient<KD: Kernel, KV: Kernel, KG: Kernel>(
        density_kernel: &KD,
        viscosity_kernel: &KV,
        gradient_kernel: &KG,
        spacing: f64,
        method: WeightMethod,
        samples: usize,
    ) -> Result<Self, WallWeightError> {
        if !(2..=MAX_SAMPLES).contains(&samples) {
            return Err(WallWeightError::InvalidSampleCount {
                samples,
                max: MAX_SAMPLES,
            });
        }
        let functions =
            WallWeightFunctions::new(density_kernel, viscosity_kernel, spacing, method)?;
        check_gradient_radius(density_kernel, gradient_kernel)?;
        Ok(Self::tabulate(&functions, gradient_kernel, samples))
    }

    /// Tabulates already constructed functions (`samples` must be in `2..=MAX_SAMPLES`,
    /// checked by [`build_with_gradient`](Self::build_with_gradient)).
    fn tabulate<KD: Kernel, KV: Kernel, KG: Kernel>(
        functions: &WallWeightFunctions<KD, KV>,
        gradient_kernel: &KG,
        samples: usize,
    ) -> Self {
        let support_radius = functions.support_radius();
        let step = support_radius / (samples - 1) as f64;
        let distance = |i: usize| (i as f64 * step).min(support_radius);
        let mut dv = Vec::with_capacity(samples);
        let mut ds = Vec::with_capacity(samples);
        let mut vv = Vec::with_capacity(samples);
        let mut vs = Vec::with_capacity(samples);
        let mut gv = Vec::with_capacity(samples);
        let mut gs = Vec::with_capacity(samples);
        let (mut av, mut as_, mut bv, mut bs) = (
            Vec::with_capacity(samples),
            Vec::with_capacity(samples),
            Vec::with_capacity(samples),
            Vec::with_capacity(samples),
        );
        for i in 0..samples {
            let d = distance(i);
            dv.push(functions.density(d));
            ds.push(functions.density_slope(d));
            vv.push(functions.viscosity(d));
            vs.push(functions.viscosity_slope(d));
            gv.push(functions.pressure_gradient(gradient_kernel, d));
            gs.push(functions.pressure_gradient_slope(gradient_kernel, d));
            let (alpha, beta) = functions.gradient_moments(gradient_kernel, d);
            let (alpha_slope, beta_slope) = functions.gradient_moments_slope(gradient_kernel, d);
            av.push(alpha);
            as_.push(alpha_slope);
            bv.push(beta);
            bs.push(beta_slope);
        }
        let density_peak = dv.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
        let viscosity_peak = vv.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
        let gradient_peak = gv.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
        let normal_peak = av.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
        let tangential_peak = bv.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
        let mut table = Self {
            density: HermiteTable::new(&dv, &ds, step),
            viscosity: HermiteTable::new(&vv, &vs, step),
            pressure_gradient: HermiteTable::new(&gv, &gs, step),
            gradient_moment_normal: HermiteTable::new(&av, &as_, step),
            gradient_moment_tangential: HermiteTable::new(&bv, &bs, step),
            inv_step: (1.0 / step) as f32,
            step,
            support_radius: support_radius as f32,
            spacing: functions.spacing() as f32,
            rest_distance: functions.rest_distance() as f32,
            method: functions.method(),
            interior_density_sum: functions.interior_density_sum(),
            interior_gradient_moment: interior_gradient_moment_of(
                gradient_kernel,
                functions.spacing(),
            ),
            continuous_wall_offset: functions.continuous_wall_offset(),
            accuracy: InterpolationAccuracy {
                density_max_abs: 0.0,
                density_max_relative: 0.0,
                viscosity_max_abs: 0.0,
                viscosity_max_relative: 0.0,
                pressure_gradient_max_abs: 0.0,
                pressure_gradient_max_relative: 0.0,
                gradient_moment_normal_max_abs: 0.0,
                gradient_moment_normal_max_relative: 0.0,
                gradient_moment_tangential_max_abs: 0.0,
                gradient_moment_tangential_max_relative: 0.0,
                probes: 0,
            },
        };
        let (mut density_err, mut viscosity_err, mut gradient_err, mut probes) =
            (0.0f64, 0.0f64, 0.0f64, 0);
        let (mut normal_err, mut tangential_err) = (0.0f64, 0.0f64);
        for i in 0..samples - 1 {
            for fraction in [0.25, 0.5, 0.75] {
                let d32 = ((i as f64 + fraction) * step) as f32;
                let d = d32 as f64;
                density_err =
                    density_err.max((table.density(d32) as f64 - functions.density(d)).abs());
                viscosity_err =
                    viscosity_err.max((table.viscosity(d32) as f64 - functions.viscosity(d)).abs());
                gradient_err = gradient_err.max(
                    (table.pressure_gradient(d32) as f64
                        - functions.pressure_gradient(gradient_kernel, d))
                    .abs(),
                );
                let (alpha, beta) = functions.gradient_moments(gradient_kernel, d);
                let (alpha32, beta32) = table.gradient_moments(d32);
                normal_err = normal_err.max((alpha32 as f64 - alpha).abs());
                tangential_err = tangential_err.max((beta32 as f64 - beta).abs());
                probes += 1;
            }
        }
        table.accuracy = InterpolationAccuracy {
            density_max_abs: density_err,
            density_max_relative: density_err / density_peak.max(f64::MIN_POSITIVE),
            viscosity_max_abs: viscosity_err,
            viscosity_max_relative: viscosity_err / viscosity_peak.max(f64::MIN_POSITIVE),
            pressure_gradient_max_abs: gradient_err,
            pressure_gradient_max_relative: gradient_err / gradient_peak.max(f64::MIN_POSITIVE),
            gradient_moment_normal_max_abs: normal_err,
            gradient_moment_normal_max_relative: normal_err / normal_peak.max(f64::MIN_POSITIVE),
            gradient_moment_tangential_max_abs: tangential_err,
            gradient_moment_tangential_max_relative: tangential_err
                / tangential_peak.max(f64::MIN_POSITIVE),
            probes,
        };
        table
    }

    /// Where `distance` falls in the tables, or the value every weight takes there instead: 0 at
    /// and beyond `r_e`, NaN for NaN (`distance < 0` clamps to 0).
    #[inline]
    fn locate(&self, distance: f32) -> Result<HermitePoint, f32> {
        if distance >= self.support_radius {
            return Err(0.0);
        }
        if distance.is_nan() {
            return Err(f32::NAN);
        }
        Ok(HermitePoint::new(
            distance.max(0.0) * self.inv_step,
            self.density.values.len(),
        ))
    }

    #[inline]
    fn eval(&self, table: &HermiteTable, distance: f32) -> f32 {
        self.locate(distance)
            .map_or_else(|v| v, |at| table.eval_at(&at))
    }

    /// All five weights at `distance` (m) at once: the same values as [`density`](Self::density),
    /// [`viscosity`](Self::viscosity), [`pressure_gradient`](Self::pressure_gradient) and
    /// [`gradient_moments`](Self::gradient_moments), the interval located once (the wall pass
    /// of a solver reads all five per particle). Same clamping: zeros at and beyond `r_e`, NaN
    /// for NaN.
    #[inline]
    #[must_use]
    pub fn weights(&self, distance: f32) -> WallWeights {
        let at = match self.locate(distance) {
            Ok(at) => at,
            Err(v) => {
                return WallWeights {
                    density: v,
                    viscosity: v,
                    pressure_gradient: v,
                    gradient_moment_normal: v,
                    gradient_moment_tangential: v,
                };
            }
        };
        WallWeights {
            density: self.density.eval_at(&at),
            viscosity: self.viscosity.eval_at(&at),
            pressure_gradient: self.pressure_gradient.eval_at(&at),
            gradient_moment_normal: self.gradient_moment_normal.eval_at(&at),
            gradient_moment_tangential: self.gradient_moment_tangential.eval_at(&at),
        }
    }

    /// `Σ_k W(r_ik)` over the virtual wall particles (1/m³) for a particle at `distance` (m)
    /// from the wall; × m gives `Z_ρ` of eq. 22. 0 for `distance ≥ r_e`; `distance < 0` clamps
    /// to 0; NaN stays NaN.
    #[inline]
    #[must_use]
    pub fn density(&self, distance: f32) -> f32 {
        self.eval(&self.density, distance)
    }

    /// `Σ_k ∇²W_visc(r_ik)` over the virtual wall particles (1/m⁵); × m/ρ0 gives `Z_ν` of
    /// eq. 25. Same clamping as [`density`](Self::density).
    #[inline]
    #[must_use]
    pub fn viscosity(&self, distance: f32) -> f32 {
        self.eval(&self.viscosity, distance)
    }

    /// `G(d)` (1/m⁴) with `Σ_k ∇W(x_i − x_k) = −G n` over the virtual wall particles, `n` the
    /// wall normal into the fluid, `W` the gradient kernel the table was built with (see
    /// [`build_with_gradient`](Self::build_with_gradient)). With mirrored pressure
    /// (`p_k = p_i`, `ρ_k = ρ_i`) the wall's share of eq. 11 is
    /// `f_i = m (p_i/ρ_i) G(d_i) n_i` (per unit volume; acceleration `f_i/ρ_i`). Same clamping as
    /// [`density`](Self::density).
    #[inline]
    #[must_use]
    pub fn pressure_gradient(&self, distance: f32) -> f32 {
        self.eval(&self.pressure_gradient, distance)
    }

    /// The wall's second gradient moments `(α, β)` (1/m³ each) for a particle at `distance`
    /// (m): `Σ_k (x_k − x_i) ⊗ ∇W(x_i − x_k) = α n⊗n + β (I − n⊗n)` over the virtual wall
    /// particles, `W` the table's gradient kernel, `n` the wall normal into the fluid (see
    /// [`WallWeightFunctions::gradient_moments`]). With a hydrostatic wall pressure
    /// `p_k = p_i + ρ_i g·(x_k − x_i)` (Adami, Hu & Adams 2012) the extra wall sum is
    /// `Σ_k ρ_i (g·(x_k − x_i)) ∇W = ρ_i (α (g·n) n + β (g − (g·n) n))`. The full rest lattice
    /// has `α = β =` [`interior_gradient_moment`](Self::interior_gradient_moment). Same clamping
    /// as [`density`](Self::density).
    #[inline]
    #[must_use]
    pub fn gradient_moments(&self, distance: f32) -> (f32, f32) {
        (
            self.eval(&self.gradient_moment_normal, distance),
            self.eval(&self.gradient_moment_tangential, distance),
        )
    }

    /// `F` (1/m³) with `Σ_{j≠i} (x_j − x_i) ⊗ ∇W(x_i − x_j) = F I` over the full rest lattice,
    /// for the table's gradient kernel; see [`crate::interior_gradient_moment`].
    #[must_use]
    pub fn interior_gradient_moment(&self) -> f64 {
        self.interior_gradient_moment
    }

    /// `d_rest` of eq. 26 (m): Δx/2, the distance of the first layer of the rest lattice.
    #[must_use]
    pub fn rest_distance(&self) -> f32 {
        self.rest_distance
    }

    /// The support radius `r_e`, m; all the weights are 0 at and beyond it.
    #[must_use]
    pub fn support_radius(&self) -> f32 {
        self.support_radius
    }

    /// The fluid particle spacing Δx the table was built for, m.
    #[must_use]
    pub fn spacing(&self) -> f32 {
        self.spacing
    }

    /// How the wall was summed.
    #[must_use]
    pub fn method(&self) -> WeightMethod {
        self.method
    }

    /// `S = Σ_j W` over the full rest lattice (1/m³): the particle mass for rest density `ρ0`
    /// is `ρ0 / S`. See [`crate::interior_density_sum`].
    #[must_use]
    pub fn interior_density_sum(&self) -> f64 {
        self.interior_density_sum
    }

    /// The particle mass (kg) that gives the rest lattice the density `rest_density` (kg/m³):
    /// `ρ0 / S` with `S` = [`interior_density_sum`](Self::interior_density_sum).
    #[must_use]
    pub fn particle_mass(&self, rest_density: f64) -> f64 {
        rest_density / self.interior_density_sum
    }

    /// δ of [`WallWeightFunctions::continuous_wall_offset`], m (0 for the lattice method).
    #[must_use]
    pub fn continuous_wall_offset(&self) -> f64 {
        self.continuous_wall_offset
    }

    /// The interpolation error measured against the f64 functions when the table was built.
    #[must_use]
    pub fn interpolation_accuracy(&self) -> InterpolationAccuracy {
        self.accuracy
    }

    /// The stored samples, from distance 0 to `r_e`.
    pub fn samples(&self) -> impl ExactSizeIterator<Item = TableSample> + '_ {
        let count = self.density.values.len();
        let last = count - 1;
        (0..count).map(move |i| TableSample {
            distance: if i == last {
                self.support_radius
            } else {
                (i as f64 * self.step) as f32
            },
            density: self.density.values[i],
            viscosity: self.viscosity.values[i],
            pressure_gradient: self.pressure_gradient.values[i],
            gradient_moment_normal: self.gradient_moment_normal.values[i],
            gradient_moment_tangential: self.gradient_moment_tangential.values[i],
        })
    }
}
