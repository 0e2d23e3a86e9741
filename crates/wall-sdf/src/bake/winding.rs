//! Generalised winding number of a triangle soup, with the fast hierarchical (dipole)
//! approximation of Barill, Dickson, Schmidt, Levin & Jacobson 2018 ("Fast winding numbers for
//! soups and clouds", SIGGRAPH), order 1.
//!
//! `w(p) = Σ_t Ω_t(p) / 4π`, where Ω_t is the signed solid angle of triangle t seen from p
//! (van Oosterom & Strackee 1983: tan(Ω/2) = a·(b×c) / (|a||b||c| + (a·b)|c| + (b·c)|a| +
//! (c·a)|b|), with a, b, c the vertices relative to p). It is 1 inside a closed outward-oriented
//! surface and 0 outside, and stays close to that for surfaces with small holes or
//! self-intersections — which is why it decides the sign for the shared dragon and Buddha.
//! A BVH node whose triangles lie within radius r of their area-weighted centroid c, seen from
//! |p − c| > β r, contributes its dipole `A·(c − p) / (4π |c − p|³)` (A = Σ area × unit normal).

use glam::DVec3;

/// Far-field acceptance ratio β: a node is approximated when |p − c| > β r (Barill et al. use 2).
const BETA: f64 = 2.0;
const LEAF_SIZE: usize = 8;

#[derive(Clone, Copy, Debug)]
struct Node {
    /// Area-weighted centroid of the node's triangles.
    centroid: DVec3,
    /// Σ (area × unit normal) = Σ ½ (b − a) × (c − a).
    area_normal: DVec3,
    /// (β · max distance from `centroid` to a vertex)².
    far_radius2: f64,
    /// Leaf: first triangle and count; inner: left child index (right = left + 1) and count 0.
    first: u32,
    count: u32,
}

/// A BVH over triangles answering winding-number queries.
#[derive(Clone, Debug)]
pub(crate) struct WindingNumber {
    nodes: Vec<Node>,
    triangles: Vec<[DVec3; 3]>,
}

impl WindingNumber {
    /// Builds the hierarchy over `triangles` (any orientation-consistent soup).
    pub(crate) fn new(mut triangles: Vec<[DVec3; 3]>) -> Self {
        let mut nodes = Vec::with_capacity(2 * triangles.len() / LEAF_SIZE + 1);
        nodes.push(Node {
            centroid: DVec3::ZERO,
            area_normal: DVec3::ZERO,
            far_radius2: 0.0,
            first: 0,
            count: 0,
        });
        let n = triangles.len();
        build(&mut nodes, &mut triangles, 0, 0, n);
        Self { nodes, triangles }
    }

    /// The winding number at `p` (≈ 1 inside, ≈ 0 outside).
    pub(crate) fn at(&self, p: DVec3) -> f64 {
        let mut total = 0.0;
        let mut stack = [0u32; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            let r = node.centroid - p;
            let d2 = r.length_squared();
            if d2 > node.far_radius2 {
                total += node.area_normal.dot(r) / (d2 * d2.sqrt());
            } else if node.count > 0 {
                let first = node.first as usize;
                for t in &self.triangles[first..first + node.count as usize] {
                    total += solid_angle(t, p);
                }
            } else {
                stack[top] = node.first;
                stack[top + 1] = node.first + 1;
                top += 2;
            }
        }
        total / (4.0 * std::f64::consts::PI)
    }
}

/// Signed solid angle of triangle `t` seen from `p` (van Oosterom & Strackee 1983).
fn solid_angle(t: &[DVec3; 3], p: DVec3) -> f64 {
    let a = t[0] - p;
    let b = t[1] - p;
    let c = t[2] - p;
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let numerator = a.dot(b.cross(c));
    let denominator = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    2.0 * numerator.atan2(denominator)
}

fn build(nodes: &mut Vec<Node>, tris: &mut [[DVec3; 3]], index: usize, first: usize, count: usize) {
    let slice = &mut tris[first..first + count];
    let mut area_normal = DVec3::ZERO;
    let mut weighted = DVec3::ZERO;
    let mut area_sum = 0.0;
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for t in slice.iter() {
        let an = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]);
        let area = an.length();
        let centre = (t[0] + t[1] + t[2]) / 3.0;
        area_normal += an;
        weighted += centre * area;
        area_sum += area;
        let c = centre;
        lo = lo.min(c);
        hi = hi.max(c);
    }
    let centroid = if area_sum > 0.0 {
        weighted / area_sum
    } else {
        (lo + hi) * 0.5
    };
    let radius2 = slice
        .iter()
        .flat_map(|t| t.iter())
        .map(|v| (*v - centroid).length_squared())
        .fold(0.0, f64::max);
    let mut node = Node {
        centroid,
        area_normal,
        far_radius2: BETA * BETA * radius2,
        first: first as u32,
        count: count as u32,
    };
    if count > LEAF_SIZE {
        let extent = hi - lo;
        let axis = if extent.x >= extent.y && extent.x >= extent.z {
            0
        } else if extent.y >= extent.z {
            1
        } else {
            2
        };
        let mid = count / 2;
        slice.select_nth_unstable_by(mid, |a, b| {
            let ca = (a[0] + a[1] + a[2])[axis];
            let cb = (b[0] + b[1] + b[2])[axis];
            ca.total_cmp(&cb)
        });
        let left = nodes.len();
        let blank = node;
        nodes.push(blank);
        nodes.push(blank);
        node.first = left as u32;
        node.count = 0;
        nodes[index] = node;
        build(nodes, tris, left, first, mid);
        build(nodes, tris, left + 1, first + mid, count - mid);
    } else {
        nodes[index] = node;
    }
}
