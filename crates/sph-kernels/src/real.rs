//! A minimal float abstraction so each kernel formula is written once and instantiated for
//! f32 (hot loops) and f64 (table building).

use std::ops::{Add, Div, Mul, Neg, Sub};

/// The float operations the kernel formulas need; implemented for `f32` and `f64`.
pub(crate) trait Real:
    Copy
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    const ZERO: Self;
    const ONE: Self;
    /// Converts a coefficient computed in f64 (rounds for f32).
    fn from_f64(value: f64) -> Self;
    /// The square root.
    fn sqrt(self) -> Self;
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    #[inline(always)]
    fn from_f64(value: f64) -> Self {
        value as f32
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    #[inline(always)]
    fn from_f64(value: f64) -> Self {
        value
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
}

/// Implements [`crate::Kernel`] for a kernel struct holding `f32: Coefficients<f32>` and
/// `f64: Coefficients<f64>` fields whose coefficient type has the generic methods `value`,
/// `derivative`, `laplacian` (all taking `r`) and `gradient_over_r` (taking `r²`, for
/// `0 < r < r_e`), built by `Coefficients::new(support_radius: f64)`; also generates the kernel's
/// `new`/`try_new`.
macro_rules! impl_kernel_via_coefficients {
    ($kernel:ident) => {
        impl $kernel {
            #[doc = concat!("A `", stringify!($kernel), "` kernel with support radius `r_e` (m).")]
            ///
            /// # Panics
            #[doc = concat!("If `support_radius` is not finite and > 0; use [`", stringify!($kernel), "::try_new`] for values from users.")]
            #[must_use]
            pub fn new(support_radius: f64) -> Self {
                Self::try_new(support_radius)
                    .unwrap_or_else(|e| panic!(concat!(stringify!($kernel), "::new: {}"), e))
            }

            #[doc = concat!("A `", stringify!($kernel), "` kernel with support radius `r_e` (m), or an error if it is not finite and > 0.")]
            ///
            /// # Errors
            /// [`crate::KernelError`] for a support radius that is not finite and > 0.
            pub fn try_new(support_radius: f64) -> Result<Self, $crate::KernelError> {
                let support_radius = $crate::error::check_support_radius(support_radius)?;
                Ok(Self {
                    f32: Coefficients::new(support_radius),
                    f64: Coefficients::new(support_radius),
                })
            }
        }

        impl $crate::Kernel for $kernel {
            #[inline]
            fn support_radius(&self) -> f32 {
                self.f32.support_radius
            }
            #[inline]
            fn value(&self, r: f32) -> f32 {
                self.f32.value(r)
            }
            #[inline]
            fn derivative(&self, r: f32) -> f32 {
                self.f32.derivative(r)
            }
            #[inline]
            fn laplacian(&self, r: f32) -> f32 {
                self.f32.laplacian(r)
            }
            #[inline]
            fn gradient(&self, offset: glam::Vec3) -> glam::Vec3 {
                let r2 = offset.length_squared();
                if r2 > 0.0 && r2 < self.f32.support_radius2 {
                    offset * self.f32.gradient_over_r(r2)
                } else {
                    glam::Vec3::ZERO
                }
            }
            #[inline]
            fn support_radius_f64(&self) -> f64 {
                self.f64.support_radius
            }
            #[inline]
            fn value_f64(&self, r: f64) -> f64 {
                self.f64.value(r)
            }
            #[inline]
            fn derivative_f64(&self, r: f64) -> f64 {
                self.f64.derivative(r)
            }
            #[inline]
            fn laplacian_f64(&self, r: f64) -> f64 {
                self.f64.laplacian(r)
            }
        }
    };
}
pub(crate) use impl_kernel_via_coefficients;
