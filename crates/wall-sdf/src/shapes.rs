//! Analytic walls: [`Plane`], [`SolidBox`], [`ContainerBox`], [`Sphere`], [`Capsule`],
//! [`Cylinder`].
//!
//! All lengths are in metres. Each shape's distance is exact (a true Euclidean signed distance)
//! everywhere, and its normal is the exact normalised gradient wherever that exists.

use glam::{Vec2, Vec3};

use crate::{Sdf, SdfError};

fn check_finite_vec(shape: &'static str, what: &str, v: Vec3) -> Result<(), SdfError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(SdfError::InvalidShape {
            shape,
            reason: format!("{what} must be finite, got {v}"),
        })
    }
}

fn check_positive(shape: &'static str, what: &str, x: f32) -> Result<(), SdfError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(SdfError::InvalidShape {
            shape,
            reason: format!("{what} must be a finite length > 0 m, got {x}"),
        })
    }
}

/// Signed distance and outward gradient of an origin-centred box with half extents `half`
/// (positive outside the box).
#[inline]
fn box_distance_gradient(p: Vec3, half: Vec3) -> (f32, Vec3) {
    let q = p.abs() - half;
    if q.max_element() > 0.0 {
        let outside = q.max(Vec3::ZERO);
        let d = outside.length();
        (d, outside / d * p.signum())
    } else {
        let d = q.max_element();
        let axis = if q.x >= q.y && q.x >= q.z {
            Vec3::X * p.x.signum()
        } else if q.y >= q.z {
            Vec3::Y * p.y.signum()
        } else {
            Vec3::Z * p.z.signum()
        };
        (d, axis)
    }
}

/// The same for a 2-D rectangle, used by [`Cylinder`] in (radial, axial) coordinates.
#[inline]
fn rect_distance_gradient(p: Vec2, half: Vec2) -> (f32, Vec2) {
    let q = p.abs() - half;
    if q.max_element() > 0.0 {
        let outside = q.max(Vec2::ZERO);
        let d = outside.length();
        (d, outside / d * p.signum())
    } else if q.x >= q.y {
        (q.x, Vec2::X * p.x.signum())
    } else {
        (q.y, Vec2::Y * p.y.signum())
    }
}

/// An infinite plane wall; the fluid is on the side its normal points to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    normal: Vec3,
    offset: f32,
}

impl Plane {
    /// A plane through `point` (m) with `normal` pointing into the fluid (any non-zero length).
    ///
    /// # Errors
    /// [`SdfError::InvalidShape`] for a zero or non-finite normal or a non-finite point.
    pub fn new(normal: Vec3, point: Vec3) -> Result<Self, SdfError> {
        check_finite_vec("plane", "point", point)?;
        check_finite_vec("plane", "normal", normal)?;
        let normal = normal
            .try_normalize()
            .ok_or_else(|| SdfError::InvalidShape {
                shape: "plane",
                reason: format!("normal must be non-zero, got {normal}"),
            })?;
        Ok(Self {
            normal,
            offset: normal.dot(point),
        })
    }

    /// The unit normal, pointing into the fluid.
    #[must_use]
    pub fn unit_normal(&self) -> Vec3 {
        self.normal
    }
}

impl Sdf for Plane {
    fn distance(&self, p: Vec3) -> f32 {
        self.normal.dot(p) - self.offset
    }
    fn normal(&self, _p: Vec3) -> Vec3 {
        self.normal
    }
    fn as_plane(&self) -> Option<(Vec3, f32)> {
        Some((self.normal, self.offset))
    }
}

/// An axis-aligned solid box; the fluid is outside it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolidBox {
    center: Vec3,
    half_extents: Vec3,
}

fn checked_box(shape: &'static str, min: Vec3, max: Vec3) -> Result<(Vec3, Vec3), SdfError> {
    check_finite_vec(shape, "min corner", min)?;
    check_finite_vec(shape, "max corner", max)?;
    if !(max.cmpgt(min).all()) {
        return Err(SdfError::InvalidShape {
            shape,
            reason: format!("max corner {max} must exceed min corner {min} on every axis"),
        });
    }
    Ok(((min + max) * 0.5, (max - min) * 0.5))
}

impl SolidBox {
    /// The box spanning `min..max` (m).
    ///
    /// # Errors
    /// [`SdfError::InvalidShape`] unless `max > min` on every axis and both are finite.
    pub fn from_min_max(min: Vec3, max: Vec3) -> Result<Self, SdfError> {
        let (center, half_extents) = checked_box("solid box", min, max)?;
        Ok(Self {
            center,
            half_extents,
        })
    }
}

impl Sdf for SolidBox {
    fn distance(&self, p: Vec3) -> f32 {
        box_distance_gradient(p - self.center, self.half_extents).0
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        box_distance_gradient(p - self.center, self.half_extents).1
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        box_distance_gradient(p - self.center, self.half_extents)
    }
}

/// An axis-aligned box container: the fluid is **inside**, the solid is everything outside.
///
/// Equivalent to `Complement(SolidBox)`; the walls are the box's six faces, infinitely thick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContainerBox {
    center: Vec3,
    half_extents: Vec3,
}

impl ContainerBox {
    /// The container whose interior is `min..max` (m).
    ///
    /// # Errors
    /// [`SdfError::InvalidShape`] unless `max > min` on every axis and both are finite.
    pub fn from_min_max(min: Vec3, max: Vec3) -> Result<Self, SdfError> {
        let (center, half_extents) = checked_box("container box", min, max)?;
        Ok(Self {
            center,
            half_extents,
        })
    }
}

impl Sdf for ContainerBox {
    fn distance(&self, p: Vec3) -> f32 {
        -box_distance_gradient(p - self.center, self.half_extents).0
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        -box_distance_gradient(p - self.center, self.half_extents).1
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        let (d, n) = box_distance_gradient(p - self.center, self.half_extents);
        (-d, -n)
    }
}

/// A solid ball; the fluid is outside it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    center: Vec3,
    radius: f32,
}

impl Sphere {
    /// The ball of `radius` (m) around `center` (m).
    ///
    /// # Errors
    /// [`SdfError::InvalidShape`] for a non-finite centre or a radius that is not > 0.
    pub fn new(center: Vec3, radius: f32) -> Result<Self, SdfError> {
        check_finite_vec("sphere", "center", center)?;
        check_positive("sphere", "radius", radius)?;
        Ok(Self { center, radius })
    }
}

impl Sdf for Sphere {
    fn distance(&self, p: Vec3) -> f32 {
        (p - self.center).length() - self.radius
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        (p - self.center).try_normalize().unwrap_or(Vec3::Y)
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        let r = p - self.center;
        let len = r.length();
        let n = if len > 0.0 { r / len } else { Vec3::Y };
        (len - self.radius, n)
    }
}

/// A solid capsule (a segment swept by a ball); the fluid is outside it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    start: Vec3,
    axis: Vec3,
    inv_length_squared: f32,
    radius: f32,
}

impl Capsule {
    /// The capsule around the segment `start..end` (m) with `radius` (m). `start == end` gives
    /// a sphere.
    ///
    /// # Errors
    /// [`SdfError::InvalidShape`] for non-finite end points or a radius that is not > 0.
    pub fn new(start: Vec3, end: Vec3, radius: f32) -> Result<Self, SdfError> {
        check_finite_vec("capsule", "start", start)?;
        check_finite_vec("capsule", "end", end)?;
        check_positive("capsule", "radius", radius)?;
        let axis = end - start;
        let len2 = axis.length_squared();
        Ok(Self {
            start,
            axis,
            inv_length_squared: if len2 > 0.0 { 1.0 / len2 } else { 0.0 },
            radius,
        })
    }
}

impl Sdf for Capsule {
    fn distance(&self, p: Vec3) -> f32 {
        self.distance_and_normal(p).0
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        self.distance_and_normal(p).1
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        let ap = p - self.start;
        let t = (ap.dot(self.axis) * self.inv_length_squared).clamp(0.0, 1.0);
        let r = ap - self.axis * t;
        let len = r.length();
        let n = if len > 0.0 {
            r / len
        } else {
            self.axis.any_orthonormal_vector()
        };
        (len - self.radius, n)
    }
}

/// A solid capped cylinder; the fluid is outside it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    center: Vec3,
    axis: Vec3,
    half_length: f32,
    radius: f32,
}

impl Cylinder {
    /// The cylinder whose flat caps are centred at `start` and `end` (m), with `radius` (m).
    ///
    /// # Errors
    /// [`SdfError::InvalidShape`] for non-finite or coincident end points or a radius not > 0.
    pub fn new(start: Vec3, end: Vec3, radius: f32) -> Result<Self, SdfError> {
        check_finite_vec("cylinder", "start", start)?;
        check_finite_vec("cylinder", "end", end)?;
        check_positive("cylinder", "radius", radius)?;
        let axis = end - start;
        let length = axis.length();
        check_positive("cylinder", "length |end - start|", length)?;
        Ok(Self {
            center: (start + end) * 0.5,
            axis: axis / length,
            half_length: 0.5 * length,
            radius,
        })
    }
}

impl Sdf for Cylinder {
    fn distance(&self, p: Vec3) -> f32 {
        self.distance_and_normal(p).0
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        self.distance_and_normal(p).1
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        let cp = p - self.center;
        let along = cp.dot(self.axis);
        let radial = cp - self.axis * along;
        let rho = radial.length();
        let radial_dir = if rho > 0.0 {
            radial / rho
        } else {
            self.axis.any_orthonormal_vector()
        };
        // (rho, along) is the point in the half-plane through the axis; rho >= 0 always.
        let (d, g) = rect_distance_gradient(
            Vec2::new(rho, along),
            Vec2::new(self.radius, self.half_length),
        );
        (d, radial_dir * g.x + self.axis * g.y)
    }
}
