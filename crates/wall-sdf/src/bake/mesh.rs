//! Triangle meshes for baking: OBJ loading with tobj, validation, and bake-time transforms.

use std::path::Path;

use glam::{DQuat, DVec3, Quat, Vec3};

use crate::{SdfError, SourceMesh, checksum64};

/// A validated triangle mesh in f64: finite vertices, in-range indices, at least one
/// triangle of non-zero area (zero-area triangles are dropped).
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleMesh {
    vertices: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    dropped_degenerate: usize,
}

impl TriangleMesh {
    /// Validates `vertices` and `triangles`; `name` (a path or a label) appears in errors.
    ///
    /// # Errors
    /// [`SdfError::NoTriangles`], [`SdfError::NonFiniteVertex`], [`SdfError::IndexOutOfRange`],
    /// [`SdfError::DegenerateMesh`].
    pub fn new(
        name: &str,
        vertices: Vec<DVec3>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<Self, SdfError> {
        if triangles.is_empty() {
            return Err(SdfError::NoTriangles { path: name.into() });
        }
        if let Some((index, v)) = vertices.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(SdfError::NonFiniteVertex {
                path: name.into(),
                index,
                value: v.to_array(),
            });
        }
        for (triangle, t) in triangles.iter().enumerate() {
            if let Some(&vertex) = t.iter().find(|&&i| i as usize >= vertices.len()) {
                return Err(SdfError::IndexOutOfRange {
                    path: name.into(),
                    triangle,
                    vertex,
                    vertex_count: vertices.len(),
                });
            }
        }
        let (lo, hi) = vertices.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), v| (lo.min(*v), hi.max(*v)),
        );
        // Zero area relative to the mesh's size (f32 rounding of the baked mesh would
        // collapse anything smaller).
        let scale2 = (hi - lo).length_squared();
        let min_double_area = 1e-14 * scale2;
        let count = triangles.len();
        let kept: Vec<[u32; 3]> = triangles
            .into_iter()
            .filter(|t| {
                let [a, b, c] = t.map(|i| vertices[i as usize]);
                (b - a).cross(c - a).length() > min_double_area
            })
            .collect();
        if kept.is_empty() {
            return Err(SdfError::DegenerateMesh {
                path: name.into(),
                count,
            });
        }
        Ok(Self {
            dropped_degenerate: count - kept.len(),
            vertices,
            triangles: kept,
        })
    }

    /// Loads every object of a Wavefront OBJ file (polygons are triangulated; materials,
    /// normals and texture coordinates are ignored).
    ///
    /// Returns the mesh and the file's content hash (`checksum64`, 16 hex digits).
    ///
    /// # Errors
    /// [`SdfError::Io`] for a missing/unreadable file, [`SdfError::NotObj`] when it does not
    /// parse, and the validation errors of [`TriangleMesh::new`].
    #[allow(clippy::field_reassign_with_default)] // see `options` below
    pub fn load_obj(path: &Path) -> Result<(Self, String), SdfError> {
        let bytes = std::fs::read(path).map_err(|source| SdfError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let name = path.display().to_string();
        let hash = format!("{:016x}", checksum64(&bytes));
        if std::str::from_utf8(&bytes).is_err() {
            return Err(SdfError::NotObj {
                path: name,
                reason: "the file is not UTF-8 text (binary STL/PLY/GLB?)".into(),
            });
        }
        // Field by field: some fields of LoadOptions exist only with tobj features, so a
        // struct literal would break when another crate enables them.
        let mut options = tobj::LoadOptions::default();
        options.triangulate = true;
        options.single_index = false;
        options.ignore_points = true;
        options.ignore_lines = true;
        let (models, _materials) = tobj::load_obj_buf(&mut bytes.as_slice(), &options, |_| {
            Err(tobj::LoadError::GenericFailure)
        })
        .map_err(|e| SdfError::NotObj {
            path: name.clone(),
            reason: e.to_string(),
        })?;
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for model in &models {
            let base = vertices.len() as u32;
            vertices.extend(
                model
                    .mesh
                    .positions
                    .chunks_exact(3)
                    .map(|c| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64)),
            );
            triangles.extend(
                model
                    .mesh
                    .indices
                    .chunks_exact(3)
                    .map(|c| [base + c[0], base + c[1], base + c[2]]),
            );
        }
        Ok((Self::new(&name, vertices, triangles)?, hash))
    }

    /// The vertices, in the mesh's own units.
    #[must_use]
    pub fn vertices(&self) -> &[DVec3] {
        &self.vertices
    }

    /// The triangles (indices into [`vertices`](Self::vertices)), zero-area ones removed.
    #[must_use]
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// How many zero-area triangles were dropped.
    #[must_use]
    pub fn dropped_degenerate(&self) -> usize {
        self.dropped_degenerate
    }

    /// Signed enclosed volume (positive for a closed mesh with outward normals), in the mesh's
    /// units cubed — a quick orientation check.
    #[must_use]
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }
}

/// A bake-time placement of a mesh: scale, then rotate, then translate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshTransform {
    /// Per-axis scale (mesh units → m), applied first. Negative values mirror (and flip the
    /// orientation; the baker re-orients mirrored meshes).
    pub scale: Vec3,
    /// Rotation applied second.
    pub rotation: Quat,
    /// Translation applied last, m.
    pub translation: Vec3,
}

impl Default for MeshTransform {
    fn default() -> Self {
        Self {
            scale: Vec3::ONE,
            rotation: Quat::IDENTITY,
            translation: Vec3::ZERO,
        }
    }
}

impl MeshTransform {
    /// Checks the transform describes a non-degenerate placement.
    ///
    /// # Errors
    /// [`SdfError::InvalidParameter`] for a zero or non-finite scale, a non-finite or zero
    /// rotation, or a non-finite translation.
    pub fn validate(&self) -> Result<(), SdfError> {
        if !self.scale.is_finite() || self.scale.cmpeq(Vec3::ZERO).any() {
            return Err(SdfError::InvalidParameter {
                name: "scale",
                value: self.scale.to_string(),
                reason: "each axis must be finite and non-zero".into(),
            });
        }
        if !self.rotation.is_finite() || self.rotation.length_squared() == 0.0 {
            return Err(SdfError::InvalidParameter {
                name: "rotation",
                value: self.rotation.to_string(),
                reason: "must be a finite non-zero quaternion".into(),
            });
        }
        if !self.translation.is_finite() {
            return Err(SdfError::InvalidParameter {
                name: "translation",
                value: self.translation.to_string(),
                reason: "must be finite".into(),
            });
        }
        Ok(())
    }

    /// Applies the transform to a point, in f64.
    #[must_use]
    pub fn apply(&self, v: DVec3) -> DVec3 {
        let rotation = DQuat::from_array(self.rotation.to_array().map(f64::from)).normalize();
        rotation * (v * self.scale.as_dvec3()) + self.translation.as_dvec3()
    }

    /// Whether the transform mirrors (odd number of negative scale axes).
    #[must_use]
    pub fn mirrors(&self) -> bool {
        self.scale.x * self.scale.y * self.scale.z < 0.0
    }
}

/// One mesh to bake: its geometry, where it came from, and where it goes.
#[derive(Clone, Debug)]
pub struct MeshSource {
    /// The mesh file as given (or a label for a procedural mesh).
    pub path: String,
    /// `checksum64` of the file's bytes (or of the procedural mesh's data), 16 hex digits.
    pub content_hash: String,
    /// The geometry in the mesh's own units.
    pub mesh: TriangleMesh,
    /// Its placement in the field.
    pub transform: MeshTransform,
}

impl MeshSource {
    /// Loads an OBJ file and pairs it with `transform`.
    ///
    /// # Errors
    /// Those of [`TriangleMesh::load_obj`] and [`MeshTransform::validate`].
    pub fn load(path: &Path, transform: MeshTransform) -> Result<Self, SdfError> {
        transform.validate()?;
        let (mesh, content_hash) = TriangleMesh::load_obj(path)?;
        Ok(Self {
            path: path.display().to_string(),
            content_hash,
            mesh,
            transform,
        })
    }

    /// A procedural mesh named `label`; its hash covers the vertex and index data.
    ///
    /// # Errors
    /// Those of [`MeshTransform::validate`].
    pub fn procedural(
        label: &str,
        mesh: TriangleMesh,
        transform: MeshTransform,
    ) -> Result<Self, SdfError> {
        transform.validate()?;
        let mut bytes = Vec::with_capacity(mesh.vertices.len() * 24 + mesh.triangles.len() * 12);
        for v in &mesh.vertices {
            for c in v.to_array() {
                bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
        for t in &mesh.triangles {
            for i in t {
                bytes.extend_from_slice(&i.to_le_bytes());
            }
        }
        Ok(Self {
            path: label.into(),
            content_hash: format!("{:016x}", checksum64(&bytes)),
            mesh,
            transform,
        })
    }

    /// The provenance record of this source.
    #[must_use]
    pub fn provenance(&self) -> SourceMesh {
        SourceMesh {
            path: self.path.clone(),
            content_hash: self.content_hash.clone(),
            scale: self.transform.scale.to_array(),
            rotation: self.transform.rotation.normalize().to_array(),
            translation: self.transform.translation.to_array(),
            triangle_count: self.mesh.triangles.len() as u64,
        }
    }
}
