//! The spiky pressure kernel (Müller et al. 2003; Harada et al. 2007 eq. 19).

use crate::real::{Real, impl_kernel_via_coefficients};
use std::f64::consts::PI;

/// The spiky kernel of Müller et al. 2003 (eq. 21), whose gradient is Harada et al. 2007 eq. 19:
///
/// `W(r) = 15/(π r_e⁶) (r_e − r)³`, `∇W = −45/(π r_e⁶) (r_e − r)² r̂` for `r < r_e`, 0 beyond.
///
/// The gradient does not vanish as `r → 0`, so the pressure force keeps pushing close pairs
/// apart. The gradient at offset exactly 0 is returned as the zero vector (no direction).
///
/// `∇²W = 90/(π r_e⁶) (r_e − r)(2r − r_e)/r`, singular (−∞) at `r = 0`, where the kernel has a cusp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spiky {
    f32: Coefficients<f32>,
    f64: Coefficients<f64>,
}

/// Precomputed coefficients, written with `s = r/r_e` and `σ = 15/(π r_e³)`:
/// `W = σ(1 − s)³`, `W' = −3σ/r_e (1 − s)²`, `∇²W = 6σ/r_e² (1 − s)(2s − 1)/s`.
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
        let sigma = 15.0 / (PI * support_radius.powi(3));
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
        let t = T::ONE - r * self.inv_support_radius;
        self.sigma * t * t * t
    }

    #[inline(always)]
    fn derivative(&self, r: T) -> T {
        if r >= self.support_radius {
            return T::ZERO;
        }
        let t = T::ONE - r * self.inv_support_radius;
        T::from_f64(-3.0) * self.sigma_over_re * t * t
    }

    #[inline(always)]
    fn gradient_over_r(&self, r2: T) -> T {
        let r = r2.sqrt();
        self.derivative(r) / r
    }

    #[inline(always)]
    fn laplacian(&self, r: T) -> T {
        if r >= self.support_radius {
            return T::ZERO;
        }
        let s = r * self.inv_support_radius;
        T::from_f64(6.0) * self.sigma_over_re2 * (T::ONE - s) * (T::from_f64(2.0) * s - T::ONE) / s
    }
}

impl_kernel_via_coefficients!(Spiky);
