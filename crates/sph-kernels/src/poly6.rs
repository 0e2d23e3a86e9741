//! The poly6 density kernel (Müller et al. 2003; Harada et al. 2007 eq. 18).

use crate::real::{Real, impl_kernel_via_coefficients};
use std::f64::consts::PI;

/// The poly6 kernel, Harada et al. 2007 eq. 18 (Müller et al. 2003 eq. 20):
///
/// `W(r) = 315/(64π r_e⁹) (r_e² − r²)³` for `r < r_e`, 0 beyond.
///
/// A polynomial in `r²`, so the density loop needs no square root
/// ([`Poly6::value_from_squared`]). Its gradient vanishes at `r = 0`, which is why the
/// paper uses [`crate::Spiky`] for the pressure force (eq. 19).
///
/// - `dW/dr = −6 · 315/(64π r_e⁹) · r (r_e² − r²)²`
/// - `∇²W = −945/(32π r_e⁹) (r_e² − r²)(3r_e² − 7r²)`
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Poly6 {
    f32: Coefficients<f32>,
    f64: Coefficients<f64>,
}

/// Precomputed coefficients, written with `x = r²/r_e²` and `σ = 315/(64π r_e³)`:
/// `W = σ(1 − x)³`, `W'/r = −6σ/r_e² (1 − x)²`, `∇²W = 6σ/r_e² (1 − x)(7x − 3)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Coefficients<T> {
    support_radius: T,
    support_radius2: T,
    inv_support_radius2: T,
    sigma: T,
    sigma_over_re2: T,
}

impl<T: Real> Coefficients<T> {
    fn new(support_radius: f64) -> Self {
        let sigma = 315.0 / (64.0 * PI * support_radius.powi(3));
        Self {
            support_radius: T::from_f64(support_radius),
            support_radius2: T::from_f64(support_radius * support_radius),
            inv_support_radius2: T::from_f64(1.0 / (support_radius * support_radius)),
            sigma: T::from_f64(sigma),
            sigma_over_re2: T::from_f64(sigma / (support_radius * support_radius)),
        }
    }

    #[inline(always)]
    fn value_from_squared(&self, r2: T) -> T {
        if r2 >= self.support_radius2 {
            return T::ZERO;
        }
        let t = T::ONE - r2 * self.inv_support_radius2;
        self.sigma * t * t * t
    }

    #[inline(always)]
    fn value(&self, r: T) -> T {
        if r >= self.support_radius {
            return T::ZERO;
        }
        self.value_from_squared(r * r)
    }

    #[inline(always)]
    fn gradient_over_r(&self, r2: T) -> T {
        let t = T::ONE - r2 * self.inv_support_radius2;
        T::from_f64(-6.0) * self.sigma_over_re2 * t * t
    }

    #[inline(always)]
    fn derivative(&self, r: T) -> T {
        if r >= self.support_radius {
            return T::ZERO;
        }
        r * self.gradient_over_r(r * r)
    }

    #[inline(always)]
    fn laplacian(&self, r: T) -> T {
        if r >= self.support_radius {
            return T::ZERO;
        }
        let x = r * r * self.inv_support_radius2;
        T::from_f64(6.0)
            * self.sigma_over_re2
            * (T::ONE - x)
            * (T::from_f64(7.0) * x - T::from_f64(3.0))
    }
}

impl Poly6 {
    /// `W` from the squared distance `r²` (m²), 1/m³: the density loop (eq. 5) already has `r²`
    /// from the neighbour search and needs no square root. 0 for `r² ≥ r_e²`.
    #[inline]
    #[must_use]
    pub fn value_from_squared(&self, r2: f32) -> f32 {
        self.f32.value_from_squared(r2)
    }

    /// [`Poly6::value_from_squared`] in f64.
    #[inline]
    #[must_use]
    pub fn value_from_squared_f64(&self, r2: f64) -> f64 {
        self.f64.value_from_squared(r2)
    }
}

impl_kernel_via_coefficients!(Poly6);
