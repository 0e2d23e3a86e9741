//! The crate's error type.

/// Why a kernel could not be constructed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum KernelError {
    /// The support radius is zero, negative, infinite or NaN.
    #[error(
        "kernel support radius must be a finite number > 0 m, got {0}; \
         a typical choice is 2 to 4 times the particle spacing"
    )]
    InvalidSupportRadius(f64),
}

/// Checks a support radius, shared by every kernel's `try_new`.
pub(crate) fn check_support_radius(support_radius: f64) -> Result<f64, KernelError> {
    if support_radius.is_finite() && support_radius > 0.0 {
        Ok(support_radius)
    } else {
        Err(KernelError::InvalidSupportRadius(support_radius))
    }
}
