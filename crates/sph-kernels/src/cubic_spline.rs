//! The cubic B-spline (M4) kernel of Monaghan 1992, in its support-radius form.

use crate::real::{Real, impl_kernel_via_coefficients};
use std::f64::consts::PI;

/// The cubic B-spline kernel (Monaghan & Lattanzio 1985, Monaghan 1992), written with the
/// support radius `r_e = 2h` and `q = r/r_e`, `σ = 8/(π r_e³)`:
///
/// `W = σ (6q³ − 6q² + 1)` for `q ≤ 1/2`, `W = 2σ (1 − q)³` for `1/2 < q < 1`, 0 beyond.
///
/// - `dW/dr = σ/r_e (18q² − 12q)` resp. `−6σ/r_e (1 − q)²`
/// - `∇²W = σ/r_e² (72q − 36)` resp. `12σ/r_e² (1 − q)(2q − 1)/q`
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CubicSpline {
    f32: Coefficients<f32>,
    f64: Coefficients<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Coefficients<T> {
    support_radius: T,
    support_radius2: T,
    inv_support_radius: T,
    sigma: T,
    sigma_over_re: T,
    sigma_over_re2: T,
}

impl<T: Real> Coefficients<T> {
    fn new(support_radius: f64) -> Self {
        let sigma = 8.0 / (PI * support_radius.powi(3));
        Self {
            support_radius: T::from_f64(support_radius),
            support_radius2: T::from_f64(support_radius * support_radius),
            inv_support_radius: T::from_f64(1.0 / support_radius),
            sigma: T::from_f64(sigma),
            sigma_over_re: T::from_f64(sigma / support_radius),
            sigma_over_re2: T::from_f64(sigma / (support_radius * support_radius)),
        }
    }

    #[inline(always)]
    fn value(&self, r: T) -> T {
        if r >= self.support_radius {
            return T::ZERO;
        }
        let q = r * self.inv_support_radius;
        if q <= T::from_f64(0.5) {
            self.sigma * (T::from_f64(6.0) * q * q * (q - T::ONE) + T::ONE)
        } else {
            let t = T::ONE - q;
            T::from_f64(2.0) * self.sigma * t * t * t
        }
    }

    #[inline(always)]
    fn derivative(&self, r: T) -> T {
        if r >= self.support_radius {
            return T::ZERO;
        }
        let q = r * self.inv_support_radius;
        if q <= T::from_f64(0.5) {
            self.sigma_over_re * q * (T::from_f64(18.0) * q - T::from_f64(12.0))
        } else {
            let t = T::ONE - q;
            T::from_f64(-6.0) * self.sigma_over_re * t * t
        }
    }

    #[inline(always)]
    fn gradient_over_r(&self, r2: T) -> T {
        let r = r2.sqrt();
        let q = r * self.inv_support_radius;
        if q <= T::from_f64(0.5) {
            // W'/r = σ/r_e² (18q − 12): no division, finite at r → 0.
            self.sigma_over_re2 * (T::from_f64(18.0) * q - T::from_f64(12.0))
        } else {
            self.derivative(r) / r
        }
    }

    #[inline(always)]
    fn laplacian(&self, r: T) -> T {
        if r >= self.support_radius {
            return T::ZERO;
        }
        let q = r * self.inv_support_radius;
        if q <= T::from_f64(0.5) {
            self.sigma_over_re2 * (T::from_f64(72.0) * q - T::from_f64(36.0))
        } else {
            T::from_f64(12.0) * self.sigma_over_re2 * (T::ONE - q) * (T::from_f64(2.0) * q - T::ONE)
                / q
        }
    }
}

impl_kernel_via_coefficients!(CubicSpline);
