//! The [`Sdf`] trait: a signed distance field, positive in fluid space, and its blanket impls.

use glam::Vec3;

/// A signed distance field describing where the walls are.
///
/// # Sign convention
///
/// `distance(p)` is the distance in metres from `p` to the closest wall surface point, **positive
/// in fluid space** (where particles may be) and **negative inside the solid**. `normal(p)` is the
/// unit vector `∇φ/|∇φ|`, which points away from the wall into the fluid; for a particle near the
/// wall, `p - distance(p) * normal(p)` is (approximately) its closest wall point. This is the
/// `d_i` and `n_i` of Harada et al. 2007, §4.4 (eqs. 21–26).
///
/// Where the gradient is undefined (a sphere's centre, the medial axis of a box), `normal` still
/// returns a unit vector: one of the equally-closest directions.
pub trait Sdf: Send + Sync {
    /// Signed distance to the wall at `p`, m: > 0 in fluid space, < 0 inside the solid.
    fn distance(&self, p: Vec3) -> f32;
    /// Unit normal at `p`, pointing into the fluid (`∇φ/|∇φ|`).
    fn normal(&self, p: Vec3) -> Vec3;
    /// Both at once; implementations override it when sharing work is cheaper.
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        (self.distance(p), self.normal(p))
    }
    /// `Some((n, c))` when the field is the half-space φ(p) = n·p − c (unit `n` into the fluid,
    /// `c` in m), so that a caller evaluating many points can inline it instead of calling
    /// through the trait; `None` (the default) for every other shape.
    fn as_plane(&self) -> Option<(Vec3, f32)> {
        None
    }
}

impl<S: Sdf + ?Sized> Sdf for &S {
    fn distance(&self, p: Vec3) -> f32 {
        (**self).distance(p)
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        (**self).normal(p)
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        (**self).distance_and_normal(p)
    }
    fn as_plane(&self) -> Option<(Vec3, f32)> {
        (**self).as_plane()
    }
}

impl<S: Sdf + ?Sized> Sdf for Box<S> {
    fn distance(&self, p: Vec3) -> f32 {
        (**self).distance(p)
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        (**self).normal(p)
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        (**self).distance_and_normal(p)
    }
    fn as_plane(&self) -> Option<(Vec3, f32)> {
        (**self).as_plane()
    }
}

impl<S: Sdf + ?Sized> Sdf for std::sync::Arc<S> {
    fn distance(&self, p: Vec3) -> f32 {
        (**self).distance(p)
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        (**self).normal(p)
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        (**self).distance_and_normal(p)
    }
    fn as_plane(&self) -> Option<(Vec3, f32)> {
        (**self).as_plane()
    }
}

/// Central finite-difference gradient of `sdf` at `p` with step `step` (m), normalised.
///
/// A reference for tests and for fields without an analytic normal; costs six distance queries.
/// Returns `Vec3::Y` where the difference quotient vanishes.
#[must_use]
pub fn finite_difference_normal<S: Sdf + ?Sized>(sdf: &S, p: Vec3, step: f32) -> Vec3 {
    let dx = Vec3::X * step;
    let dy = Vec3::Y * step;
    let dz = Vec3::Z * step;
    let g = Vec3::new(
        sdf.distance(p + dx) - sdf.distance(p - dx),
        sdf.distance(p + dy) - sdf.distance(p - dy),
        sdf.distance(p + dz) - sdf.distance(p - dz),
    );
    g.try_normalize().unwrap_or(Vec3::Y)
}
