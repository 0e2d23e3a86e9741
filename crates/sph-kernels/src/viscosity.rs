//! The viscosity kernel (Müller et al. 2003; Harada et al. 2007 eq. 20).

use crate::real::{Real, impl_kernel_via_coefficients};
use std::f64::consts::PI;

/// The viscosity kernel of Müller et al. 2003 (eq. 22), whose Laplacian is Harada et al. 2007
/// eq. 20:
///
/// `W(r) = 15/(2π r_e³) (−r³/(2r_e³) + r²/r_e² + r_e/(2r) − 1)`,
/// `∇²W(r) = 45/(π r_e⁶) (r_e − r)` for `r < r_e`, 0 beyond.
///
/// The Laplacian is positive everywhere inside the support, so the viscosity force (eq. 17)
/// always damps relative velocity. `W` itself is singular at `r = 0` (`value(0) = +∞`,
/// integrable: `r² W` is a polynomial), and `dW/dr = 15/(2π r_e³)(−3r²/(2r_e³) + 2r/r_e² −
/// r_e/(2r²))` is −∞ there; only the Laplacian is meant for use. The stated Laplacian is the
/// classical `W'' + 2W'/r` for `r > 0`; the singular `r_e/(2r)` term adds a point source at the
/// origin that the formula leaves out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Viscosity {
    f32: Coefficients<f32>,
    f64: Coefficients<f64>,
}

/// Precomputed coefficients, written with `s = r/r_e` and `σ = 15/(2π r_e³)`:
/// `W = σ(−s³/2 + s² + 1/(2s) − 1)`, `W' = σ/r_e (−3s²/2 + 2s − 1/(2s²))`,
/// `∇²W = 6σ/r_e² (1 − s)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Coefficients<T> {
    support_radius: T,
    support_radius2: T,
    inv_support_radius: T,
    sigma: T,
    sigma_over_re: T,
    laplacian: T,
}

impl<T: Real> Coefficients<T> {
    fn new(support_radius: f64) -> Self {
        let sigma = 15.0 / (2.0 * PI * support_radius.powi(3));
        Self {
            support_radius: T::from_f64(support_radius),
            support_radius2: T::from_f64(support_radius * support_radius),
            inv_support_radius: T::from_f64(1.0 / support_radius),
            sigma: T::from_f64(sigma),
            sigma_over_re: T::from_f64(sigma / support_radius),
            laplacian: T::from_f64(6.0 * sigma / (support_radius * support_radius)),
        }
    }

    #[inline(always)]
    fn value(&self, r: T) -> T {
        if r >= self.support_radius {
            return T::ZERO;
        }
        let s = r * self.inv_support_radius;
        let half = T::from_f64(0.5);
        self.sigma * (-half * s * s * s + s * s + half / s - T::ONE)
    }

    #[inline(always)]
    fn derivative(&self, r: T) -> T {
        if r >= self.support_radius {
            return T::ZERO;
        }
        let s = r * self.inv_support_radius;
        let half = T::from_f64(0.5);
        self.sigma_over_re * (T::from_f64(-1.5) * s * s + T::from_f64(2.0) * s - half / (s * s))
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
        self.laplacian * (T::ONE - r * self.inv_support_radius)
    }
}

impl_kernel_via_coefficients!(Viscosity);
