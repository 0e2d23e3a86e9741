//! The Wendland C2 kernel (Wendland 1995; Dehnen & Aly 2012 normalisation in 3-D).

use crate::real::{Real, impl_kernel_via_coefficients};
use std::f64::consts::PI;

/// The Wendland C2 kernel in 3-D, with `q = r/r_e` and `σ = 21/(2π r_e³)`:
///
/// `W = σ (1 − q)⁴ (1 + 4q)` for `q < 1`, 0 beyond.
///
/// - `dW/dr = −20σ/r_e q (1 − q)³` (so `∇W = −20σ/r_e² (1 − q)³ · offset`, smooth at 0)
/// - `∇²W = −60σ/r_e² (1 − q)² (1 − 2q)`
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WendlandC2 {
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
        let sigma = 21.0 / (2.0 * PI * support_radius.powi(3));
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
        let t = T::ONE - q;
        let t2 = t * t;
        self.sigma * t2 * t2 * (T::ONE + T::from_f64(4.0) * q)
    }

    #[inline(always)]
    fn derivative(&self, r: T) -> T {
        if r >= self.support_radius {
            return T::ZERO;
        }
        let q = r * self.inv_support_radius;
        let t = T::ONE - q;
        T::from_f64(-20.0) * self.sigma_over_re * q * t * t * t
    }

    #[inline(always)]
    fn gradient_over_r(&self, r2: T) -> T {
        let t = T::ONE - r2.sqrt() * self.inv_support_radius;
        T::from_f64(-20.0) * self.sigma_over_re2 * t * t * t
    }

    #[inline(always)]
    fn laplacian(&self, r: T) -> T {
        if r >= self.support_radius {
            return T::ZERO;
        }
        let q = r * self.inv_support_radius;
        let t = T::ONE - q;
        T::from_f64(-60.0) * self.sigma_over_re2 * t * t * (T::ONE - T::from_f64(2.0) * q)
    }
}

impl_kernel_via_coefficients!(WendlandC2);
