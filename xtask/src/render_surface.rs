//! `cargo xtask render --surface`: the fluid's reconstructed surface and the walls as shaded
//! triangles. A small z-buffer rasteriser (Gouraud shading: per-vertex normals, one directional
//! light from the camera's upper right, Blinn–Phong highlights on the fluid), supersampled and
//! box-filtered down to the image. Pure CPU; the strips of the image are filled in parallel.

use std::collections::HashMap;

use glam::Vec3;
use rayon::prelude::*;
use sph_io::{Frame, Wall, WallShape};

use crate::render::{Camera, ColorBy, colormap, plane_box_section, value};

/// Which faces of a mesh are drawn.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Faces {
    /// Only the faces whose front (counter-clockwise side) faces the camera: closed solids, and
    /// containers (their triangles face inward, so the near walls drop out and show the inside).
    Front,
    /// Both sides, lit from the side that faces the camera (open or unoriented meshes, planes).
    Both,
}

/// A triangle mesh ready to draw: per-vertex positions, normals and base colours.
pub struct ShadedMesh {
    /// Vertex positions, m.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals (on the counter-clockwise side).
    pub normals: Vec<Vec3>,
    /// Base (unlit) colour per vertex, linear 0–1.
    pub colors: Vec<[f32; 3]>,
    /// Vertex indices, three per triangle.
    pub triangles: Vec<[u32; 3]>,
    /// Which faces are drawn.
    pub faces: Faces,
    /// Strength of the specular highlight (0: matte).
    pub shininess: f32,
}

impl ShadedMesh {
    fn new(faces: Faces, shininess: f32) -> Self {
        ShadedMesh {
            positions: Vec::new(),
            normals: Vec::new(),
            colors: Vec::new(),
            triangles: Vec::new(),
            faces,
            shininess,
        }
    }

    /// A flat polygon (a fan from its first corner), normal `n`, one colour.
    fn polygon(&mut self, corners: &[Vec3], n: Vec3, color: [f32; 3]) {
        let base = self.positions.len() as u32;
        for &c in corners {
            self.positions.push(c);
            self.normals.push(n);
            self.colors.push(color);
        }
        for k in 1..corners.len().saturating_sub(1) as u32 {
            self.triangles.push([base, base + k, base + k + 1]);
        }
    }

    /// Adds the triangles `triangles` over `vertices` with area-weighted vertex normals; indices
    /// out of range are dropped.
    fn indexed(&mut self, vertices: &[Vec3], triangles: &[[u32; 3]], color: [f32; 3]) {
        let base = self.positions.len() as u32;
        let n = vertices.len() as u32;
        let mut normals = vec![Vec3::ZERO; vertices.len()];
        for t in triangles.iter().filter(|t| t.iter().all(|&i| i < n)) {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            let face = (b - a).cross(c - a);
            for &i in t {
                normals[i as usize] += face;
            }
            self.triangles.push(t.map(|i| base + i));
        }
        self.positions.extend_from_slice(vertices);
        self.normals
            .extend(normals.into_iter().map(|v| v.normalize_or(Vec3::Y)));
        self.colors
            .extend(std::iter::repeat_n(color, vertices.len()));
    }

    /// A surface of revolution around `axis` through `c`: rings of (axial offset, radius, normal
    /// in (axial, radial) terms), `segments` around; `inward` flips it for a container.
    fn revolve(
        &mut self,
        c: Vec3,
        axis: Vec3,
        rings: &[(f32, f32, f32, f32)],
        segments: u32,
        inward: bool,
        color: [f32; 3],
    ) {
        let axis = axis.normalize_or(Vec3::Y);
        let a = axis.any_orthonormal_vector();
        let b = axis.cross(a);
        let base = self.positions.len() as u32;
        for &(h, r, na, nr) in rings {
            for k in 0..segments {
                let angle = k as f32 / segments as f32 * std::f32::consts::TAU;
                let radial = angle.cos() * a + angle.sin() * b;
                self.positions.push(c + h * axis + r * radial);
                let n = (na * axis + nr * radial).normalize_or(axis);
                self.normals.push(if inward { -n } else { n });
                self.colors.push(color);
            }
        }
        for ring in 0..rings.len().saturating_sub(1) as u32 {
            for k in 0..segments {
                let (k1, r0, r1) = ((k + 1) % segments, ring * segments, (ring + 1) * segments);
                let quad = [
                    [base + r0 + k, base + r0 + k1, base + r1 + k1],
                    [base + r0 + k, base + r1 + k1, base + r1 + k],
                ];
                for t in quad {
                    self.triangles
                        .push(if inward { [t[0], t[2], t[1]] } else { t });
                }
            }
        }
    }

    /// A sphere (or hemisphere from polar angle `from` to `to`, radians from +axis).
    fn sphere_part(
        &mut self,
        c: Vec3,
        axis: Vec3,
        r: f32,
        (from, to): (f32, f32),
        inward: bool,
        color: [f32; 3],
    ) {
        let n = 24;
        let rings: Vec<(f32, f32, f32, f32)> = (0..=n)
            .map(|k| {
                let theta = from + (to - from) * k as f32 / n as f32;
                (r * theta.cos(), r * theta.sin(), theta.cos(), theta.sin())
            })
            .collect();
        // Rings run from +axis downwards: counter-clockwise from outside needs the reverse order.
        let rings: Vec<_> = rings.into_iter().rev().collect();
        self.revolve(c, axis, &rings, 48, inward, color);
    }
}

/// The walls' colour: a light, slightly blue grey.
pub const WALL_COLOR: [f32; 3] = [0.68, 0.70, 0.75];

/// The walls as shaded meshes; planes are cut to `clip` (the scene's box) when given.
pub fn wall_meshes(walls: &[Wall], clip: Option<(Vec3, Vec3)>) -> Vec<ShadedMesh> {
    let mut culled = ShadedMesh::new(Faces::Front, 0.1);
    let mut two_sided = ShadedMesh::new(Faces::Both, 0.1);
    let color = WALL_COLOR;
    for wall in walls {
        match &wall.shape {
            WallShape::Box {
                min,
                max,
                fluid_inside,
            } => {
                let (lo, hi) = (Vec3::from(*min), Vec3::from(*max));
                for axis in 0..3 {
                    for (side, sign) in [(lo, -1.0f32), (hi, 1.0)] {
                        // The face at `side[axis]`, outward normal `sign` along `axis`.
                        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                        let corner = |a: f32, b: f32| {
                            let mut p = side;
                            p[u] = a;
                            p[v] = b;
                            p
                        };
                        let mut quad = [
                            corner(lo[u], lo[v]),
                            corner(hi[u], lo[v]),
                            corner(hi[u], hi[v]),
                            corner(lo[u], hi[v]),
                        ];
                        let mut n = Vec3::ZERO;
                        n[axis] = sign;
                        // (u, v, axis) is right-handed: the quad above turns about +axis.
                        let outward = sign > 0.0;
                        if outward == *fluid_inside {
                            quad.reverse();
                        }
                        let n = if *fluid_inside { -n } else { n };
                        culled.polygon(&quad, n, color);
                    }
                }
            }
            WallShape::Sphere {
                center,
                radius,
                fluid_inside,
            } => culled.sphere_part(
                Vec3::from(*center),
                Vec3::Y,
                *radius,
                (0.0, std::f32::consts::PI),
                *fluid_inside,
                color,
            ),
            WallShape::Capsule { start, end, radius } => {
                let (s, e) = (Vec3::from(*start), Vec3::from(*end));
                let axis = (e - s).normalize_or(Vec3::Y);
                let length = (e - s).length();
                let half = std::f32::consts::FRAC_PI_2;
                culled.revolve(
                    s,
                    axis,
                    &[(0.0, *radius, 0.0, 1.0), (length, *radius, 0.0, 1.0)],
                    48,
                    false,
                    color,
                );
                culled.sphere_part(e, axis, *radius, (0.0, half), false, color);
                culled.sphere_part(s, -axis, *radius, (0.0, half), false, color);
            }
            WallShape::Cylinder { start, end, radius } => {
                let (s, e) = (Vec3::from(*start), Vec3::from(*end));
                let axis = (e - s).normalize_or(Vec3::Y);
                let length = (e - s).length();
                culled.revolve(
                    s,
                    axis,
                    &[(0.0, *radius, 0.0, 1.0), (length, *radius, 0.0, 1.0)],
                    48,
                    false,
                    color,
                );
                // Caps: a ring of radius 0 closes each end.
                culled.revolve(
                    e,
                    axis,
                    &[(0.0, *radius, 1.0, 0.0), (0.0, 0.0, 1.0, 0.0)],
                    48,
                    false,
                    color,
                );
                culled.revolve(
                    s,
                    -axis,
                    &[(0.0, *radius, 1.0, 0.0), (0.0, 0.0, 1.0, 0.0)],
                    48,
                    false,
                    color,
                );
            }
            WallShape::Plane {
                point,
                normal,
                half_size,
            } => {
                let n = Vec3::from(*normal).normalize_or(Vec3::Y);
                let p = Vec3::from(*point);
                let mut outline = clip
                    .and_then(|(lo, hi)| plane_box_section(p, n, lo, hi))
                    .unwrap_or_else(|| {
                        let a = n.any_orthonormal_vector() * *half_size;
                        let b = n.cross(a);
                        vec![p - a - b, p + a - b, p + a + b, p - a + b]
                    });
                // Counter-clockwise about n.
                if outline.len() >= 3 {
                    let turn = (outline[1] - outline[0]).cross(outline[2] - outline[1]);
                    if turn.dot(n) < 0.0 {
                        outline.reverse();
                    }
                }
                two_sided.polygon(&outline, n, color);
            }
            WallShape::Mesh {
                vertices,
                triangles,
                ..
            } => {
                let vertices: Vec<Vec3> = vertices.iter().map(|v| Vec3::from(*v)).collect();
                two_sided.indexed(&vertices, triangles, color);
            }
        }
    }
    [culled, two_sided]
        .into_iter()
        .filter(|m| !m.triangles.is_empty())
        .collect()
}

/// The fluid surface as a shaded mesh, each vertex coloured by the field `by` interpolated from
/// the particles of `frame` (a kernel average over `support` m, the nearest particle where none
/// is that close), mapped by `range`.
pub fn fluid_mesh(
    vertices: &[[f32; 3]],
    triangles: &[[usize; 3]],
    frame: &Frame,
    by: ColorBy,
    range: (f32, f32),
    support: f32,
) -> ShadedMesh {
    let mut mesh = ShadedMesh::new(Faces::Front, 0.45);
    let positions: Vec<Vec3> = vertices.iter().map(|v| Vec3::from(*v)).collect();
    let triangles: Vec<[u32; 3]> = triangles.iter().map(|t| t.map(|i| i as u32)).collect();
    mesh.indexed(&positions, &triangles, [0.0; 3]);
    let field = interpolate(frame, by, &positions, support);
    mesh.colors = field
        .into_iter()
        .map(|v| {
            let t = (v - range.0) / (range.1 - range.0);
            colormap(if t.is_finite() { t } else { 0.0 })
        })
        .collect();
    mesh
}

/// The field `by` at `points`: the kernel average (weights (1 − r²/h²)³, h = `support`) of the
/// particles of `frame` within h, or the nearest particle among those in the 27 grid cells
/// around when none is within h; NaN when the frame has no particle near.
pub fn interpolate(frame: &Frame, by: ColorBy, points: &[Vec3], support: f32) -> Vec<f32> {
    let h = support.max(1e-6);
    let cell = |p: Vec3| {
        let c = (p / h).floor();
        (c.x as i32, c.y as i32, c.z as i32)
    };
    let mut grid: HashMap<(i32, i32, i32), Vec<u32>> = HashMap::new();
    for (i, p) in frame.positions.iter().enumerate() {
        grid.entry(cell(Vec3::from(*p))).or_default().push(i as u32);
    }
    let values: Vec<f32> = (0..frame.particle_count())
        .map(|i| value(frame, i, by))
        .collect();
    points
        .par_iter()
        .map(|&p| {
            let (cx, cy, cz) = cell(p);
            let (mut sum, mut weight) = (0.0f32, 0.0f32);
            let mut nearest = (f32::INFINITY, f32::NAN);
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let Some(list) = grid.get(&(cx + dx, cy + dy, cz + dz)) else {
                            continue;
                        };
                        for &j in list {
                            let r2 = (Vec3::from(frame.positions[j as usize]) - p).length_squared();
                            let v = values[j as usize];
                            if !v.is_finite() {
                                continue;
                            }
                            if r2 < nearest.0 {
                                nearest = (r2, v);
                            }
                            let q = 1.0 - r2 / (h * h);
                            if q > 0.0 {
                                let w = q * q * q;
                                sum += w * v;
                                weight += w;
                            }
                        }
                    }
                }
            }
            if weight > 0.0 {
                sum / weight
            } else {
                nearest.1
            }
        })
        .collect()
}

/// A colour and depth buffer, `scale`× the image's size in each direction.
pub struct Raster {
    width: usize,
    height: usize,
    scale: usize,
    rgb: Vec<[f32; 3]>,
    /// 1 / depth of the nearest surface drawn (0: nothing).
    inv_depth: Vec<f32>,
}

/// One vertex on screen: x, y (px), 1/depth (1/m), its colour lit from the front and the back.
type ScreenVertex = (f32, f32, f32, [f32; 3], [f32; 3]);

/// One triangle on screen: corners (px), 1/depth, lit colours.
struct ScreenTriangle {
    x: [f32; 3],
    y: [f32; 3],
    w: [f32; 3],
    rgb: [[f32; 3]; 3],
}

impl Raster {
    /// An empty buffer for a `width` × `height` image, supersampled `scale`×, filled with
    /// `background`.
    #[must_use]
    pub fn new(width: u32, height: u32, scale: usize, background: [f32; 3]) -> Self {
        let (w, h) = (width as usize * scale, height as usize * scale);
        Raster {
            width: w,
            height: h,
            scale,
            rgb: vec![background; w * h],
            inv_depth: vec![0.0; w * h],
        }
    }

    /// Draws `mesh` seen by `camera` (whose image size is the final image's).
    pub fn draw(&mut self, mesh: &ShadedMesh, camera: &Camera) {
        let s = self.scale as f32;
        let light = camera.light_direction();
        // Per vertex: screen position and 1/depth, and the colour lit from either side.
        let shaded: Vec<Option<ScreenVertex>> = (0..mesh.positions.len())
            .into_par_iter()
            .map(|i| {
                let p = mesh.positions[i];
                let (x, y, d) = camera.project(p)?;
                let view = (camera.eye - p).normalize_or(Vec3::Z);
                let n = mesh.normals[i];
                let lit = |n: Vec3| {
                    let diffuse = n.dot(light).max(0.0);
                    let half = (light + view).normalize_or(n);
                    let specular = mesh.shininess * n.dot(half).max(0.0).powi(48);
                    let c = mesh.colors[i];
                    c.map(|c| (c * (0.34 + 0.66 * diffuse) + specular).min(1.0))
                };
                Some((x * s, y * s, 1.0 / d, lit(n), lit(-n)))
            })
            .collect();
        let triangles: Vec<ScreenTriangle> = mesh
            .triangles
            .par_iter()
            .filter_map(|t| {
                let [a, b, c] = t.map(|i| shaded.get(i as usize).copied().flatten());
                let (a, b, c) = (a?, b?, c?);
                let area = (b.0 - a.0) * (c.1 - a.1) - (c.0 - a.0) * (b.1 - a.1);
                // Counter-clockwise in the world turns clockwise on screen (y down): area < 0
                // is the front.
                let front = area < 0.0;
                if (mesh.faces == Faces::Front && !front) || area == 0.0 {
                    return None;
                }
                let pick = |v: ScreenVertex| if front { v.3 } else { v.4 };
                Some(ScreenTriangle {
                    x: [a.0, b.0, c.0],
                    y: [a.1, b.1, c.1],
                    w: [a.2, b.2, c.2],
                    rgb: [pick(a), pick(b), pick(c)],
                })
            })
            .collect();
        // Horizontal strips, one task each; every strip walks the triangles that reach it.
        let strip = 32usize;
        let width = self.width;
        let height = self.height;
        self.rgb
            .par_chunks_mut(width * strip)
            .zip(self.inv_depth.par_chunks_mut(width * strip))
            .enumerate()
            .for_each(|(k, (rgb, depth))| {
                let y0 = k * strip;
                let y1 = (y0 + strip).min(height);
                for t in &triangles {
                    fill(t, rgb, depth, width, y0, y1);
                }
            });
    }

    /// The picture, box-filtered down to the image size, as opaque 8-bit RGB.
    #[must_use]
    pub fn resolve(&self) -> Vec<[u8; 3]> {
        let (w, h, s) = (
            self.width / self.scale,
            self.height / self.scale,
            self.scale,
        );
        let norm = 1.0 / (s * s) as f32;
        (0..w * h)
            .into_par_iter()
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let mut sum = [0.0f32; 3];
                for dy in 0..s {
                    for dx in 0..s {
                        let c = self.rgb[(y * s + dy) * self.width + x * s + dx];
                        for k in 0..3 {
                            sum[k] += c[k];
                        }
                    }
                }
                sum.map(|v| (v * norm * 255.0).round().clamp(0.0, 255.0) as u8)
            })
            .collect()
    }
}

/// Fills the rows `y0..y1` of triangle `t` into a strip of the buffers (row `y0` first).
fn fill(
    t: &ScreenTriangle,
    rgb: &mut [[f32; 3]],
    depth: &mut [f32],
    width: usize,
    y0: usize,
    y1: usize,
) {
    let min_y = t.y[0].min(t.y[1]).min(t.y[2]);
    let max_y = t.y[0].max(t.y[1]).max(t.y[2]);
    let row0 = (min_y - 0.5).ceil().max(y0 as f32) as usize;
    let row1 = ((max_y - 0.5).floor() + 1.0).min(y1 as f32);
    if row1 <= row0 as f32 {
        return;
    }
    let row1 = row1 as usize;
    let min_x = t.x[0].min(t.x[1]).min(t.x[2]);
    let max_x = t.x[0].max(t.x[1]).max(t.x[2]);
    let col0 = (min_x - 0.5).ceil().max(0.0) as usize;
    let col1 = ((max_x - 0.5).floor() + 1.0).min(width as f32);
    if col1 <= col0 as f32 {
        return;
    }
    let col1 = col1 as usize;
    let area = (t.x[1] - t.x[0]) * (t.y[2] - t.y[0]) - (t.x[2] - t.x[0]) * (t.y[1] - t.y[0]);
    let inv_area = 1.0 / area;
    let edge = |i: usize, j: usize, px: f32, py: f32| {
        (t.x[j] - t.x[i]) * (py - t.y[i]) - (t.y[j] - t.y[i]) * (px - t.x[i])
    };
    for row in row0..row1 {
        let py = row as f32 + 0.5;
        let offset = (row - y0) * width;
        for col in col0..col1 {
            let px = col as f32 + 0.5;
            // Barycentric weights (the sub-triangle opposite each corner over the whole).
            let b0 = edge(1, 2, px, py) * inv_area;
            let b1 = edge(2, 0, px, py) * inv_area;
            let b2 = 1.0 - b0 - b1;
            if b0 < 0.0 || b1 < 0.0 || b2 < 0.0 {
                continue;
            }
            let w = b0 * t.w[0] + b1 * t.w[1] + b2 * t.w[2];
            let k = offset + col;
            if w > depth[k] {
                depth[k] = w;
                rgb[k] = [0, 1, 2].map(|c| b0 * t.rgb[0][c] + b1 * t.rgb[1][c] + b2 * t.rgb[2][c]);
            }
        }
    }
}
