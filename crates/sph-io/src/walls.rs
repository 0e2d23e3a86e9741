//! Wall geometry as recorded on `/walls`: a `foxglove.SceneUpdate` that Foxglove's 3D panel draws
//! beside the fluid, with the exact shape parameters kept in each entity's metadata so that the
//! reader gets back precisely what was written.

use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, KeyValuePair, Point3, Pose, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, Timestamp, TriangleListPrimitive, Vector3,
};
use prost::Message as _;
use serde::{Deserialize, Serialize};

use crate::frame::{FRAME_ID, identity_pose};

/// Entity metadata key holding the JSON of the [`WallShape`] (meshes: without vertices, which
/// are the triangle primitive's points).
const SHAPE_KEY: &str = "wallsph.shape";

/// One wall of a scene, as drawn by Foxglove and by `cargo xtask render`. All lengths in m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// A name unique within the scene (the Foxglove entity id).
    pub name: String,
    /// The geometry.
    pub shape: WallShape,
}

/// Wall geometry. This mirrors the scene's wall description without depending on it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum WallShape {
    /// A plane through `point` with unit `normal` (pointing into the fluid), drawn as a square of
    /// half side `half_size` centred on `point`.
    Plane {
        /// A point on the plane.
        point: [f32; 3],
        /// Unit normal, pointing into the fluid.
        normal: [f32; 3],
        /// Half the side of the drawn square.
        half_size: f32,
    },
    /// An axis-aligned box from `min` to `max`; `fluid_inside` for a container, else a solid.
    Box {
        /// The lower corner.
        min: [f32; 3],
        /// The upper corner.
        max: [f32; 3],
        /// True for a container holding the fluid, false for a solid obstacle.
        fluid_inside: bool,
    },
    /// A sphere; `fluid_inside` for a spherical container, else a solid ball.
    Sphere {
        /// The centre.
        center: [f32; 3],
        /// The radius.
        radius: f32,
        /// True for a container holding the fluid, false for a solid ball.
        fluid_inside: bool,
    },
    /// A solid capsule: the points within `radius` of the segment `start`–`end`.
    Capsule {
        /// One end of the axis.
        start: [f32; 3],
        /// The other end of the axis.
        end: [f32; 3],
        /// The radius.
        radius: f32,
    },
    /// A solid finite cylinder with flat caps at `start` and `end`.
    Cylinder {
        /// Centre of one cap.
        start: [f32; 3],
        /// Centre of the other cap.
        end: [f32; 3],
        /// The radius.
        radius: f32,
    },
    /// A triangle mesh (the wall's surface), with the file it came from.
    Mesh {
        /// The mesh file as named in the scene.
        source: String,
        /// Vertex positions.
        #[serde(skip)]
        vertices: Vec<[f32; 3]>,
        /// Vertex indices, three per triangle.
        #[serde(skip)]
        triangles: Vec<[u32; 3]>,
    },
}

fn v3(p: [f32; 3]) -> Vector3 {
    Vector3 {
        x: f64::from(p[0]),
        y: f64::from(p[1]),
        z: f64::from(p[2]),
    }
}

fn pose_at(position: [f32; 3], orientation: Quaternion) -> Pose {
    Pose {
        position: Some(v3(position)),
        orientation: Some(orientation),
    }
}

fn identity() -> Quaternion {
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    }
}

/// The rotation taking +z onto the direction `d` (any length > 0).
fn rotation_from_z(d: [f64; 3]) -> Quaternion {
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if len == 0.0 {
        return identity();
    }
    let d = [d[0] / len, d[1] / len, d[2] / len];
    // q = (1 + z·d, z × d), normalised; z × d = (−d_y, d_x, 0).
    let w = 1.0 + d[2];
    if w < 1e-9 {
        // d = −z: half a turn about x.
        return Quaternion {
            x: 1.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
    }
    let (x, y) = (-d[1], d[0]);
    let norm = (w * w + x * x + y * y).sqrt();
    Quaternion {
        x: x / norm,
        y: y / norm,
        z: 0.0,
        w: w / norm,
    }
}

fn color(shape: &WallShape) -> Color {
    let container = matches!(
        shape,
        WallShape::Box {
            fluid_inside: true,
            ..
        } | WallShape::Sphere {
            fluid_inside: true,
            ..
        } | WallShape::Plane { .. }
    );
    // Containers and floors faint so the fluid inside stays visible; obstacles solid.
    let alpha = if container { 0.15 } else { 0.8 };
    Color {
        r: 0.6,
        g: 0.6,
        b: 0.65,
        a: alpha,
    }
}

fn midpoint_and_axis(start: [f32; 3], end: [f32; 3]) -> ([f32; 3], [f64; 3], f64) {
    let mid = [
        0.5 * (start[0] + end[0]),
        0.5 * (start[1] + end[1]),
        0.5 * (start[2] + end[2]),
    ];
    let axis = [
        f64::from(end[0] - start[0]),
        f64::from(end[1] - start[1]),
        f64::from(end[2] - start[2]),
    ];
    let length = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    (mid, axis, length)
}

fn entity(wall: &Wall, timestamp: Timestamp) -> SceneEntity {
    let color = color(&wall.shape);
    let shape_json = serde_json::to_string(&wall.shape).expect("wall shapes serialize to JSON");
    let mut entity = SceneEntity {
        timestamp: Some(timestamp),
        frame_id: FRAME_ID.to_string(),
        id: wall.name.clone(),
        lifetime: None,
        frame_locked: true,
        metadata: vec![KeyValuePair {
            key: SHAPE_KEY.to_string(),
            value: shape_json,
        }],
        ..Default::default()
    };
    match &wall.shape {
        WallShape::Plane {
            point,
            normal,
            half_size,
        } => {
            let side = 2.0 * f64::from(*half_size);
            let normal = normal.map(f64::from);
            entity.cubes.push(CubePrimitive {
                pose: Some(pose_at(*point, rotation_from_z(normal))),
                size: Some(Vector3 {
                    x: side,
                    y: side,
                    z: 1e-3 * side,
                }),
                color: Some(color),
            });
        }
        WallShape::Box { min, max, .. } => {
            let center = [
                0.5 * (min[0] + max[0]),
                0.5 * (min[1] + max[1]),
                0.5 * (min[2] + max[2]),
            ];
            entity.cubes.push(CubePrimitive {
                pose: Some(pose_at(center, identity())),
                size: Some(v3([max[0] - min[0], max[1] - min[1], max[2] - min[2]])),
                color: Some(color),
            });
        }
        WallShape::Sphere { center, radius, .. } => {
            let diameter = 2.0 * f64::from(*radius);
            entity.spheres.push(SpherePrimitive {
                pose: Some(pose_at(*center, identity())),
                size: Some(Vector3 {
                    x: diameter,
                    y: diameter,
                    z: diameter,
                }),
                color: Some(color),
            });
        }
        WallShape::Capsule { start, end, radius } | WallShape::Cylinder { start, end, radius } => {
            let (mid, axis, length) = midpoint_and_axis(*start, *end);
            let diameter = 2.0 * f64::from(*radius);
            entity.cylinders.push(CylinderPrimitive {
                pose: Some(pose_at(mid, rotation_from_z(axis))),
                size: Some(Vector3 {
                    x: diameter,
                    y: diameter,
                    z: length,
                }),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: Some(color),
            });
            if matches!(wall.shape, WallShape::Capsule { .. }) {
                for cap in [*start, *end] {
                    entity.spheres.push(SpherePrimitive {
                        pose: Some(pose_at(cap, identity())),
                        size: Some(Vector3 {
                            x: diameter,
                            y: diameter,
                            z: diameter,
                        }),
                        color: Some(color),
                    });
                }
            }
        }
        WallShape::Mesh {
            vertices,
            triangles,
            ..
        } => {
            entity.triangles.push(TriangleListPrimitive {
                pose: Some(identity_pose()),
                points: vertices
                    .iter()
                    .map(|p| Point3 {
                        x: f64::from(p[0]),
                        y: f64::from(p[1]),
                        z: f64::from(p[2]),
                    })
                    .collect(),
                color: Some(color),
                colors: Vec::new(),
                indices: triangles.iter().flatten().copied().collect(),
            });
        }
    }
    entity
}

/// Serializes walls into one `foxglove.SceneUpdate`.
pub(crate) fn encode_scene_update(walls: &[Wall], log_time_ns: u64) -> Vec<u8> {
    let sec = u32::try_from(log_time_ns / 1_000_000_000).unwrap_or(u32::MAX);
    let timestamp = Timestamp::new(sec, (log_time_ns % 1_000_000_000) as u32);
    let update = SceneUpdate {
        deletions: Vec::new(),
        entities: walls.iter().map(|w| entity(w, timestamp)).collect(),
    };
    update.encode_to_vec()
}

/// Decodes a `/walls` message written by [`encode_scene_update`].
pub(crate) fn decode_scene_update(bytes: &[u8]) -> Result<Vec<Wall>, String> {
    let update =
        SceneUpdate::decode(bytes).map_err(|e| format!("not a foxglove.SceneUpdate: {e}"))?;
    update
        .entities
        .into_iter()
        .map(|entity| {
            let json = entity
                .metadata
                .iter()
                .find(|kv| kv.key == SHAPE_KEY)
                .ok_or_else(|| format!("entity `{}` has no `{SHAPE_KEY}` metadata", entity.id))?;
            let mut shape: WallShape = serde_json::from_str(&json.value)
                .map_err(|e| format!("entity `{}`: bad `{SHAPE_KEY}`: {e}", entity.id))?;
            if let WallShape::Mesh {
                vertices,
                triangles,
                ..
            } = &mut shape
            {
                let list = entity
                    .triangles
                    .first()
                    .ok_or_else(|| format!("mesh entity `{}` has no triangle list", entity.id))?;
                *vertices = list
                    .points
                    .iter()
                    .map(|p| [p.x as f32, p.y as f32, p.z as f32])
                    .collect();
                if list.indices.len() % 3 != 0 {
                    return Err(format!(
                        "mesh entity `{}`: {} indices are not whole triangles",
                        entity.id,
                        list.indices.len()
                    ));
                }
                *triangles = list
                    .indices
                    .chunks_exact(3)
                    .map(|t| [t[0], t[1], t[2]])
                    .collect();
            }
            Ok(Wall {
                name: entity.id,
                shape,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotate(q: &Quaternion, v: [f64; 3]) -> [f64; 3] {
        // v' = v + 2w (u × v) + 2 u × (u × v), u = (x, y, z)
        let u = [q.x, q.y, q.z];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let t = cross(u, v);
        let t2 = cross(u, t);
        [
            v[0] + 2.0 * q.w * t[0] + 2.0 * t2[0],
            v[1] + 2.0 * q.w * t[1] + 2.0 * t2[1],
            v[2] + 2.0 * q.w * t[2] + 2.0 * t2[2],
        ]
    }

    #[test]
    fn rotation_from_z_maps_z_onto_the_direction() {
        for d in [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [1.0, 0.0, 0.0],
            [0.0, -2.0, 0.0],
            [1.0, 2.0, -3.0],
        ] {
            let q = rotation_from_z(d);
            let norm = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
            assert!((norm - 1.0).abs() < 1e-12, "unit quaternion for {d:?}");
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let r = rotate(&q, [0.0, 0.0, 1.0]);
            for k in 0..3 {
                assert!((r[k] - d[k] / len).abs() < 1e-12, "{d:?} → {r:?}");
            }
        }
    }
}
