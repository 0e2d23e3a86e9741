//! The [`Kernel`] trait: one interface for every radially symmetric, compactly supported kernel.

use glam::Vec3;

/// A radially symmetric SPH kernel `W(r)` with compact support `r < r_e`, normalised in 3-D
/// (`∫ W dV = 1`).
///
/// The f32 methods are for the hot loops of the solver; the `_f64` methods evaluate the same
/// formula in f64 for building tables (wall weights). Both paths use coefficients precomputed
/// in f64 when the kernel is constructed (the f32 ones rounded once).
///
/// Conventions, for every implementation:
/// - `r = |x_i − x_j| ≥ 0` in m; every method returns exactly 0 for `r ≥ r_e`.
/// - [`gradient`](Kernel::gradient) takes the offset `x_i − x_j` and returns
///   `dW/dr · offset/|offset|` (1/m⁴), and the zero vector at offset 0.
/// - [`laplacian`](Kernel::laplacian) is `∇²W = W'' + 2W'/r` (1/m⁵) for `r > 0`.
pub trait Kernel: Copy + Send + Sync + std::fmt::Debug {
    /// The support (effective) radius `r_e`, m.
    fn support_radius(&self) -> f32;
    /// `W(r)`, 1/m³; 0 for `r ≥ r_e`.
    fn value(&self, r: f32) -> f32;
    /// `dW/dr`, 1/m⁴; 0 for `r ≥ r_e`.
    fn derivative(&self, r: f32) -> f32;
    /// `∇²W(r)`, 1/m⁵; 0 for `r ≥ r_e`.
    fn laplacian(&self, r: f32) -> f32;
    /// `∇W` at `offset = x_i − x_j`, 1/m⁴; zero at offset 0 and for `|offset| ≥ r_e`.
    fn gradient(&self, offset: Vec3) -> Vec3;
    /// The support radius `r_e` in f64, m.
    fn support_radius_f64(&self) -> f64;
    /// `W(r)` in f64, 1/m³.
    fn value_f64(&self, r: f64) -> f64;
    /// `dW/dr` in f64, 1/m⁴.
    fn derivative_f64(&self, r: f64) -> f64;
    /// `∇²W(r)` in f64, 1/m⁵.
    fn laplacian_f64(&self, r: f64) -> f64;
}
