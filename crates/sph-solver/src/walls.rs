//! The scene's `[[wall]]` entries turned into one signed distance field (the union of the solids,
//! from `wall-sdf`), plus the box in which boundary particles are sampled.

use std::sync::Arc;

use glam::Vec3;
use wall_sdf::{Complement, ContainerBox, Plane, Sdf, SolidBox, Sphere, Union};

use crate::error::SolverError;
use crate::scene::{Scene, Wall};

/// All walls of a scene as one field φ (> 0 in the fluid) with the fluid's normal.
pub(crate) struct Walls {
    /// The union of the solids; `None` when the scene has no walls.
    pub field: Option<Arc<dyn Sdf>>,
    /// Axis-aligned box of the fluid, emitters and finite walls, m.
    pub extent: (Vec3, Vec3),
    /// Axis-aligned box containing everything that can meet fluid: the fluid, the emitters and
    /// the finite walls, m. Infinite walls (planes) are sampled inside it.
    pub bounds: (Vec3, Vec3),
}

impl Walls {
    pub(crate) fn distance(&self, p: Vec3) -> f32 {
        self.field.as_ref().map_or(f32::INFINITY, |f| f.distance(p))
    }
}

pub(crate) fn build(scene: &Scene) -> Result<Walls, SolverError> {
    let mut parts: Vec<Box<dyn Sdf>> = Vec::with_capacity(scene.walls.len());
    let spacing = scene.fluid.spacing;
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    let mut grow = |a: Vec3, b: Vec3| {
        lo = lo.min(a);
        hi = hi.max(b);
    };
    for b in &scene.fluid_blocks {
        grow(b.min.into(), b.max.into());
    }
    for s in &scene.fluid_spheres {
        let c = Vec3::from(s.center);
        grow(c - s.radius, c + s.radius);
    }
    for e in &scene.emitters {
        let c = Vec3::from(e.center);
        grow(c - e.radius, c + e.radius);
    }
    for (index, wall) in scene.walls.iter().enumerate() {
        let err = |reason: String| SolverError::Wall {
            index,
            what: describe(wall),
            reason,
        };
        if let Some(b) = &wall.cuboid {
            let (min, max) = (Vec3::from(b.min), Vec3::from(b.max));
            grow(min, max);
            if wall.container {
                let c = ContainerBox::from_min_max(min, max).map_err(|e| err(e.to_string()))?;
                parts.push(Box::new(c));
            } else {
                let s = SolidBox::from_min_max(min, max).map_err(|e| err(e.to_string()))?;
                parts.push(Box::new(s));
            }
        } else if let Some(p) = &wall.plane {
            let plane =
                Plane::new(p.normal.into(), p.point.into()).map_err(|e| err(e.to_string()))?;
            parts.push(Box::new(plane));
        } else if let Some(s) = &wall.sphere {
            let c = Vec3::from(s.center);
            grow(c - s.radius, c + s.radius);
            let ball = Sphere::new(c, s.radius).map_err(|e| err(e.to_string()))?;
            if wall.container {
                parts.push(Box::new(Complement(ball)));
            } else {
                parts.push(Box::new(ball));
            }
        } else {
            return Err(err(mesh_unsupported(wall)));
        }
    }
    // Fluid can travel up to the walls and a little past the fluid's own box; pad by the support.
    let pad = Vec3::splat(4.0 * spacing * scene.fluid.support_ratio.max(1.0));
    let extent = (lo, hi);
    let bounds = (lo - pad, hi + pad);
    let field: Option<Arc<dyn Sdf>> = match parts.len() {
        0 => None,
        1 => parts.pop().map(Arc::from),
        _ => Some(Arc::new(Union::new(parts).map_err(|e| {
            SolverError::Wall {
                index: 0,
                what: "union of walls".into(),
                reason: e.to_string(),
            }
        })?)),
    };
    Ok(Walls {
        field,
        extent,
        bounds,
    })
}

fn describe(wall: &Wall) -> String {
    if wall.cuboid.is_some() {
        "box".into()
    } else if wall.plane.is_some() {
        "plane".into()
    } else if wall.sphere.is_some() {
        "sphere".into()
    } else if let Some(m) = &wall.mesh {
        format!("mesh {}", m.display())
    } else if let Some(f) = &wall.field {
        format!("field {}", f.display())
    } else {
        "empty".into()
    }
}

fn mesh_unsupported(wall: &Wall) -> String {
    let _ = wall;
    "baked distance fields are not yet readable by this build of wall-sdf; \
     use analytic walls (box, plane, sphere)"
        .into()
}
