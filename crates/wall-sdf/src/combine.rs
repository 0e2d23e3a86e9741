//! Combinations of walls: [`Union`], [`Intersection`], [`Complement`] and the rigid
//! [`Transformed`].
//!
//! The set operations act on the **solid** (wall) regions, so a tank with an obstacle is
//! `Union::new(vec![container, obstacle])`: fluid is where every part has fluid.
//!
//! Exactness: `Union` (the minimum of the parts' distances) is the exact distance in the fluid,
//! where it matters for the wall terms, and a bound (|value| ≤ true depth) inside the solid.
//! `Intersection` (the maximum) is exact inside the solid and a bound in the fluid.
//! `Complement` and `Transformed` preserve exactness.

use glam::{Quat, Vec3};

use crate::{Sdf, SdfError};

/// The union of solid walls: `φ = min_i φ_i`; the normal is that of the closest part.
pub struct Union<S = Box<dyn Sdf>> {
    parts: Vec<S>,
}

impl<S: Sdf> Union<S> {
    /// The union of `parts`.
    ///
    /// # Errors
    /// [`SdfError::EmptyCombination`] when `parts` is empty.
    pub fn new(parts: Vec<S>) -> Result<Self, SdfError> {
        if parts.is_empty() {
            return Err(SdfError::EmptyCombination {
                combination: "union",
            });
        }
        Ok(Self { parts })
    }

    /// The parts, in the order given.
    #[must_use]
    pub fn parts(&self) -> &[S] {
        &self.parts
    }
}

impl<S: Sdf> Sdf for Union<S> {
    fn distance(&self, p: Vec3) -> f32 {
        self.parts
            .iter()
            .map(|s| s.distance(p))
            .fold(f32::INFINITY, f32::min)
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        self.distance_and_normal(p).1
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        let mut best = (f32::INFINITY, Vec3::Y);
        for part in &self.parts {
            let d = part.distance(p);
            if d < best.0 {
                best = (d, part.normal(p));
            }
        }
        best
    }
}

/// The intersection of solid walls: `φ = max_i φ_i`; the normal is that of the farthest part.
pub struct Intersection<S = Box<dyn Sdf>> {
    parts: Vec<S>,
}

impl<S: Sdf> Intersection<S> {
    /// The intersection of `parts`.
    ///
    /// # Errors
    /// [`SdfError::EmptyCombination`] when `parts` is empty.
    pub fn new(parts: Vec<S>) -> Result<Self, SdfError> {
        if parts.is_empty() {
            return Err(SdfError::EmptyCombination {
                combination: "intersection",
            });
        }
        Ok(Self { parts })
    }

    /// The parts, in the order given.
    #[must_use]
    pub fn parts(&self) -> &[S] {
        &self.parts
    }
}

impl<S: Sdf> Sdf for Intersection<S> {
    fn distance(&self, p: Vec3) -> f32 {
        self.parts
            .iter()
            .map(|s| s.distance(p))
            .fold(f32::NEG_INFINITY, f32::max)
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        self.distance_and_normal(p).1
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        let mut best = (f32::NEG_INFINITY, Vec3::Y);
        for part in &self.parts {
            let d = part.distance(p);
            if d > best.0 {
                best = (d, part.normal(p));
            }
        }
        best
    }
}

/// Swaps solid and fluid: `φ = -φ_inner`, `n = -n_inner` (a sphere becomes a spherical tank).
#[derive(Clone, Copy, Debug)]
pub struct Complement<S>(pub S);

impl<S: Sdf> Sdf for Complement<S> {
    fn distance(&self, p: Vec3) -> f32 {
        -self.0.distance(p)
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        -self.0.normal(p)
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        let (d, n) = self.0.distance_and_normal(p);
        (-d, -n)
    }
}

/// A field moved rigidly: `φ(p) = φ_inner(R⁻¹ (p − t))`, `n(p) = R n_inner(…)`.
#[derive(Clone, Copy, Debug)]
pub struct Transformed<S> {
    inner: S,
    rotation: Quat,
    inverse_rotation: Quat,
    translation: Vec3,
}

impl<S: Sdf> Transformed<S> {
    /// `inner` rotated by `rotation` (normalised here) about the origin, then moved by
    /// `translation` (m).
    ///
    /// # Errors
    /// [`SdfError::InvalidShape`] for a non-finite or zero rotation or a non-finite translation.
    pub fn new(inner: S, rotation: Quat, translation: Vec3) -> Result<Self, SdfError> {
        if !rotation.is_finite() || rotation.length_squared() == 0.0 {
            return Err(SdfError::InvalidShape {
                shape: "transform",
                reason: format!("rotation must be a finite non-zero quaternion, got {rotation}"),
            });
        }
        if !translation.is_finite() {
            return Err(SdfError::InvalidShape {
                shape: "transform",
                reason: format!("translation must be finite, got {translation}"),
            });
        }
        let rotation = rotation.normalize();
        Ok(Self {
            inner,
            rotation,
            inverse_rotation: rotation.inverse(),
            translation,
        })
    }

    /// The field being moved.
    #[must_use]
    pub fn inner(&self) -> &S {
        &self.inner
    }
}

impl<S: Sdf> Sdf for Transformed<S> {
    fn distance(&self, p: Vec3) -> f32 {
        self.inner
            .distance(self.inverse_rotation * (p - self.translation))
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        self.rotation
            * self
                .inner
                .normal(self.inverse_rotation * (p - self.translation))
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        let (d, n) = self
            .inner
            .distance_and_normal(self.inverse_rotation * (p - self.translation));
        (d, self.rotation * n)
    }
}
