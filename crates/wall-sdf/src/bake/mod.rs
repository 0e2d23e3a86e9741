//! The mesh baker (feature `bake`): exact distance to triangle meshes with parry3d's `TriMesh`,
//! a choice of sign, and sampling onto the narrow-band grid.

mod mesh;
mod winding;

use glam::{DVec3, Vec3};
use parry3d::query::PointQueryWithLocation;
use parry3d::shape::{TriMesh, TriMeshFlags};
use rayon::prelude::*;

pub use mesh::{MeshSource, MeshTransform, TriangleMesh};
use winding::WindingNumber;

use crate::format::{BLOCK_NODES, NODES_PER_BLOCK};
use crate::sampler::sample_field_with;
use crate::{BakedField, FieldParams, Provenance, Sdf, SdfError};

/// How the baker decides inside (solid) from outside (fluid).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SignMode {
    /// Angle-weighted pseudo-normals at the closest feature (Bærentzen & Aanæs 2005; parry's
    /// `TriMeshFlags::ORIENTED`). Exact and free for clean closed, consistently oriented,
    /// non-self-intersecting meshes; wrong near self-intersections.
    PseudoNormal,
    /// The generalised winding number (Barill et al. 2018, hierarchical dipole approximation)
    /// thresholded at ½: robust to small holes and self-intersections (the shared dragon and
    /// Buddha). The default.
    WindingNumber,
    /// No inside: the wall is the set within `thickness / 2` of the surface
    /// (φ = unsigned distance − thickness/2). For open meshes: a terrain, a one-sheet bowl.
    Unsigned {
        /// Wall thickness, m (> 0).
        thickness: f32,
    },
}

impl SignMode {
    fn label(&self) -> String {
        match self {
            SignMode::PseudoNormal => "pseudo-normal".into(),
            SignMode::WindingNumber => "winding-number".into(),
            SignMode::Unsigned { thickness } => format!("unsigned, thickness {thickness} m"),
        }
    }
}

/// The exact signed distance to one or more placed meshes (slow: a BVH query per point).
///
/// Used as the baker's source and as the reference its output is measured against.
pub struct MeshSdf {
    trimesh: TriMesh,
    /// World position of the local frame's origin (the meshes' bounding-box centre); queries
    /// are made relative to it so that f32 keeps its precision far from the world origin.
    offset: DVec3,
    lo: DVec3,
    hi: DVec3,
    sign: SignMode,
    winding: Option<WindingNumber>,
    /// Cumulative triangle areas, for area-uniform surface samples.
    area_prefix: Vec<f64>,
    provenance: Provenance,
}

impl std::fmt::Debug for MeshSdf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeshSdf")
            .field("triangles", &self.trimesh.num_triangles())
            .field("bounds", &(self.lo, self.hi))
            .field("sign", &self.sign)
            .finish()
    }
}

impl MeshSdf {
    /// Places `sources` in one field with the given sign rule.
    ///
    /// # Errors
    /// [`SdfError::NoTriangles`] for an empty list, [`SdfError::InvalidParameter`] for a
    /// thickness ≤ 0 or a bad transform.
    pub fn new(sources: &[MeshSource], sign: SignMode) -> Result<Self, SdfError> {
        if let SignMode::Unsigned { thickness } = sign
            && !(thickness.is_finite() && thickness > 0.0)
        {
            return Err(SdfError::InvalidParameter {
                name: "thickness",
                value: thickness.to_string(),
                reason: "an unsigned field needs a finite wall thickness > 0 m".into(),
            });
        }
        if sources.is_empty() {
            return Err(SdfError::NoTriangles {
                path: "<no meshes given>".into(),
            });
        }
        let mut world = Vec::new();
        let mut indices = Vec::new();
        for source in sources {
            source.transform.validate()?;
            let base = world.len() as u32;
            world.extend(
                source
                    .mesh
                    .vertices()
                    .iter()
                    .map(|v| source.transform.apply(*v)),
            );
            let mirror = source.transform.mirrors();
            indices.extend(source.mesh.triangles().iter().map(|t| {
                let t = [base + t[0], base + t[1], base + t[2]];
                if mirror { [t[0], t[2], t[1]] } else { t }
            }));
        }
        let (lo, hi) = world.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), v| (lo.min(*v), hi.max(*v)),
        );
        let offset = (lo + hi) * 0.5;
        let local: Vec<DVec3> = world.iter().map(|v| *v - offset).collect();
        let triangles64: Vec<[DVec3; 3]> = indices
            .iter()
            .map(|t: &[u32; 3]| t.map(|i| local[i as usize]))
            .collect();
        let mut area_prefix = Vec::with_capacity(triangles64.len());
        let mut running = 0.0;
        for [a, b, c] in &triangles64 {
            running += 0.5 * (*b - *a).cross(*c - *a).length();
            area_prefix.push(running);
        }
        let winding = matches!(sign, SignMode::WindingNumber)
            .then(|| WindingNumber::new(triangles64.clone()));
        let vertices: Vec<Vec3> = local.iter().map(|v| v.as_vec3()).collect();
        let flags = TriMeshFlags::ORIENTED | TriMeshFlags::MERGE_DUPLICATE_VERTICES;
        let trimesh =
            TriMesh::with_flags(vertices, indices, flags).map_err(|e| SdfError::NoTriangles {
                path: format!("{} ({e})", sources[0].path),
            })?;
        Ok(Self {
            trimesh,
            offset,
            lo,
            hi,
            sign,
            winding,
            area_prefix,
            provenance: Provenance {
                baker_version: crate::VERSION.into(),
                sign_mode: sign.label(),
                sources: sources.iter().map(MeshSource::provenance).collect(),
            },
        })
    }

    /// World bounds of the placed meshes, m.
    #[must_use]
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (self.lo.as_vec3(), self.hi.as_vec3())
    }

    /// Triangles in the field.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.trimesh.num_triangles()
    }

    /// Total surface area, m².
    #[must_use]
    pub fn surface_area(&self) -> f64 {
        self.area_prefix.last().copied().unwrap_or(0.0)
    }

    /// The generalised winding number at `p` (1 inside, 0 outside a closed surface), if this
    /// field uses [`SignMode::WindingNumber`].
    #[must_use]
    pub fn winding_number(&self, p: Vec3) -> Option<f64> {
        self.winding
            .as_ref()
            .map(|w| w.at(p.as_dvec3() - self.offset))
    }

    /// Bakes this field onto the narrow-band grid (parallel over blocks).
    ///
    /// # Errors
    /// Those of [`sample_field`](crate::sample_field).
    pub fn bake(
        &self,
        params: &FieldParams,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<BakedField, SdfError> {
        let (lo, hi) = self.bounds();
        let block = |origin: Vec3, spacing: f32, clamp: f32, out: &mut [f32; NODES_PER_BLOCK]| {
            self.evaluate_block(origin, spacing, clamp, out);
        };
        sample_field_with(
            self,
            &block,
            lo,
            hi,
            params,
            self.provenance.clone(),
            progress,
        )
    }

    /// The nodes of one block, `origin + spacing · (x, y, z)` for x, y, z in 0..9.
    ///
    /// Unsigned distances come from BVH projections cut off at `clamp` (beyond it the node
    /// reads ±clamp). The sign is decided once per connected region instead of per node:
    /// adjacent nodes i, j (a distance `spacing` apart) are on the same side when
    /// max(dᵢ, dⱼ) > spacing, because the ball of radius dᵢ around node i holds no surface and
    /// contains node j. Each region takes the sign of its node farthest from the surface
    /// (winding number or pseudo-normal there). This is exact for closed meshes, including
    /// self-intersecting ones, and costs a few sign queries per block instead of 729.
    fn evaluate_block(
        &self,
        origin: Vec3,
        spacing: f32,
        clamp: f32,
        out: &mut [f32; NODES_PER_BLOCK],
    ) {
        let local_origin = origin.as_dvec3() - self.offset;
        let node_local = |i: usize| {
            let (x, y, z) = (
                i % BLOCK_NODES,
                (i / BLOCK_NODES) % BLOCK_NODES,
                i / (BLOCK_NODES * BLOCK_NODES),
            );
            local_origin + DVec3::new(x as f64, y as f64, z as f64) * spacing as f64
        };
        for (i, value) in out.iter_mut().enumerate() {
            let p = node_local(i).as_vec3();
            *value = self
                .trimesh
                .project_local_point_and_get_location_with_max_dist(p, false, clamp)
                .map_or(clamp, |(projection, _)| {
                    (p - projection.point).length().min(clamp)
                });
        }
        if let SignMode::Unsigned { thickness } = self.sign {
            for value in out.iter_mut() {
                *value -= 0.5 * thickness;
            }
            return;
        }
        // Flood fill the regions of nodes linked by max(dᵢ, dⱼ) > spacing.
        const UNSEEN: u16 = u16::MAX;
        let link = spacing * 1.0001;
        let mut region = [UNSEEN; NODES_PER_BLOCK];
        let mut stack = Vec::with_capacity(NODES_PER_BLOCK);
        let mut inside_of_region: Vec<bool> = Vec::new();
        for seed in 0..NODES_PER_BLOCK {
            if region[seed] != UNSEEN {
                continue;
            }
            let id = inside_of_region.len() as u16;
            region[seed] = id;
            stack.push(seed);
            let mut farthest = seed;
            while let Some(i) = stack.pop() {
                if out[i] > out[farthest] {
                    farthest = i;
                }
                let (x, y, z) = (
                    i % BLOCK_NODES,
                    (i / BLOCK_NODES) % BLOCK_NODES,
                    i / (BLOCK_NODES * BLOCK_NODES),
                );
                let stride = [1, BLOCK_NODES, BLOCK_NODES * BLOCK_NODES];
                for (axis, coordinate) in [x, y, z].into_iter().enumerate() {
                    for (valid, j) in [
                        (coordinate > 0, i.wrapping_sub(stride[axis])),
                        (coordinate + 1 < BLOCK_NODES, i + stride[axis]),
                    ] {
                        if valid && region[j] == UNSEEN && out[i].max(out[j]) > link {
                            region[j] = id;
                            stack.push(j);
                        }
                    }
                }
            }
            let p = node_local(farthest);
            let inside = match self.sign {
                SignMode::WindingNumber => self.winding.as_ref().is_some_and(|w| w.at(p) > 0.5),
                _ => {
                    self.trimesh
                        .project_local_point_and_get_location(p.as_vec3(), false)
                        .0
                        .is_inside
                }
            };
            inside_of_region.push(inside);
        }
        for (value, r) in out.iter_mut().zip(region) {
            if inside_of_region[r as usize] {
                *value = -*value;
            }
        }
    }

    /// `count` points spread uniformly by area over the surface and offset along the face
    /// normal by a uniform amount in `[-band, band]`: test points in the band. Deterministic
    /// for a given `seed`.
    #[must_use]
    pub fn band_samples(&self, count: usize, band: f32, seed: u64) -> Vec<Vec3> {
        let mut rng = SplitMix64(seed);
        let total = self.surface_area();
        (0..count)
            .map(|_| {
                let target = rng.unit() * total;
                let t = self.area_prefix.partition_point(|&a| a < target);
                let tri = self
                    .trimesh
                    .triangle(t.min(self.area_prefix.len() - 1) as u32);
                let (mut u, mut v) = (rng.unit(), rng.unit());
                if u + v > 1.0 {
                    (u, v) = (1.0 - u, 1.0 - v);
                }
                let (a, b, c) = (tri.a.as_dvec3(), tri.b.as_dvec3(), tri.c.as_dvec3());
                let on = a + (b - a) * u + (c - a) * v;
                let n = (b - a).cross(c - a).normalize_or_zero();
                let offset = (2.0 * rng.unit() - 1.0) * band as f64;
                (on + n * offset + self.offset).as_vec3()
            })
            .collect()
    }
}

impl Sdf for MeshSdf {
    fn distance(&self, p: Vec3) -> f32 {
        self.distance_and_normal(p).0
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        self.distance_and_normal(p).1
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        let local64 = p.as_dvec3() - self.offset;
        let local = local64.as_vec3();
        let (projection, (triangle, _)) = self
            .trimesh
            .project_local_point_and_get_location(local, false);
        let away = local - projection.point;
        let d = away.length();
        let direction = if d > 0.0 {
            away / d
        } else {
            self.trimesh.triangle(triangle).normal().unwrap_or(Vec3::Y)
        };
        let inside = match self.sign {
            SignMode::PseudoNormal => projection.is_inside,
            SignMode::WindingNumber => self.winding.as_ref().is_some_and(|w| w.at(local64) > 0.5),
            SignMode::Unsigned { thickness } => return (d - 0.5 * thickness, direction),
        };
        if inside {
            // `direction` from an inside point points inwards; the fluid is the other way.
            (-d, if d > 0.0 { -direction } else { direction })
        } else {
            (d, direction)
        }
    }
}

/// Bakes `sources` into one field: [`MeshSdf::new`] then [`MeshSdf::bake`].
///
/// # Errors
/// Those of [`MeshSdf::new`] and [`sample_field`](crate::sample_field).
pub fn bake_meshes(
    sources: &[MeshSource],
    sign: SignMode,
    params: &FieldParams,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<BakedField, SdfError> {
    MeshSdf::new(sources, sign)?.bake(params, progress)
}

/// Distance and normal errors of a field against a reference, over sample points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorStats {
    /// Points compared.
    pub samples: usize,
    /// Largest |φ_field − φ_exact|, m.
    pub max_distance_error: f32,
    /// Root mean square of φ_field − φ_exact, m.
    pub rms_distance_error: f32,
    /// Largest angle between the normals, rad, over points with |φ_exact| ≥ the threshold.
    pub max_normal_angle: f32,
    /// RMS angle between the normals, rad, over the same points.
    pub rms_normal_angle: f32,
    /// 95th percentile of that angle, rad (the largest angles sit on medial axes, where the
    /// exact normal itself jumps).
    pub p95_normal_angle: f32,
    /// Points with |φ_exact| ≥ the threshold where the signs differ.
    pub sign_errors: usize,
}

/// Compares `field` with `exact` at `points` (parallel). Normal angles and signs are counted
/// only where |φ_exact| ≥ `min_distance` (the normal is ill-defined on the surface itself).
#[must_use]
pub fn measure_error<A: Sdf + ?Sized, B: Sdf + ?Sized>(
    field: &A,
    exact: &B,
    points: &[Vec3],
    min_distance: f32,
) -> ErrorStats {
    let per_point: Vec<(f64, f64, f64, bool, bool)> = points
        .par_iter()
        .map(|&p| {
            let (d, n) = field.distance_and_normal(p);
            let (e, m) = exact.distance_and_normal(p);
            let error = (d - e).abs() as f64;
            let counted = e.abs() >= min_distance;
            let angle = if counted {
                n.angle_between(m) as f64
            } else {
                0.0
            };
            (
                error,
                error * error,
                angle,
                counted,
                counted && (d > 0.0) != (e > 0.0),
            )
        })
        .collect();
    let n = per_point.len().max(1) as f64;
    let mut angles: Vec<f64> = per_point.iter().filter(|x| x.3).map(|x| x.2).collect();
    angles.sort_by(f64::total_cmp);
    let p95 = angles
        .get((angles.len() as f64 * 0.95) as usize)
        .or(angles.last())
        .copied()
        .unwrap_or(0.0);
    let counted = per_point.iter().filter(|x| x.3).count().max(1) as f64;
    ErrorStats {
        samples: per_point.len(),
        max_distance_error: per_point.iter().map(|x| x.0).fold(0.0, f64::max) as f32,
        rms_distance_error: (per_point.iter().map(|x| x.1).sum::<f64>() / n).sqrt() as f32,
        max_normal_angle: per_point.iter().map(|x| x.2).fold(0.0, f64::max) as f32,
        rms_normal_angle: (per_point.iter().map(|x| x.2 * x.2).sum::<f64>() / counted).sqrt()
            as f32,
        p95_normal_angle: p95 as f32,
        sign_errors: per_point.iter().filter(|x| x.4).count(),
    }
}

/// A small deterministic generator (SplitMix64) for sample points.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}
