//! The fluid's initial density: each connected body of fluid that rests on a wall starts at the
//! density of its hydrostatic pressure, so that a tank of still water starts in equilibrium
//! instead of first collapsing under its own weight.
//!
//! The pressure at depth d below the body's free surface is p = ρ0 |g| d, and the equation of
//! state (eq. 12, p = c² (ρ − ρ0)) gives ρ = ρ0 (1 + |g| d / c²). The free surface is the top
//! of the body's highest particle volume (its centre plus Δx/2 along −g, the block's top face),
//! so the top layer's pressure is that of half a layer. A body that touches no wall (a thrown
//! ball, a falling drop) is in free fall: it starts at ρ0.

use std::collections::HashMap;

use glam::{IVec3, Vec3};

/// Neighbours closer than this many spacings belong to the same body: a lattice's face and
/// in-plane diagonal neighbours (Δx and √2 Δx), not particles two spacings apart.
const BODY_LINK: f32 = 1.5;

/// The initial densities of `positions` (kg/m³): ρ0 (1 + |g| depth / c²) for the particles of
/// every connected body (lattice neighbours within 1.5 Δx) with a particle within
/// `support_radius` of a wall (`wall_distance` < r_e), ρ0 for the others; depth below the body's
/// highest point plus Δx/2 along −g.
pub(crate) fn hydrostatic_densities(
    positions: &[Vec3],
    spacing: f32,
    support_radius: f32,
    gravity: Vec3,
    rest_density: f32,
    speed_of_sound: f32,
    wall_distance: impl Fn(Vec3) -> f32,
) -> Vec<f32> {
    let mut densities = vec![rest_density; positions.len()];
    let g = gravity.length();
    if positions.is_empty()
        || g.is_nan()
        || g <= 0.0
        || speed_of_sound.is_nan()
        || speed_of_sound <= 0.0
    {
        return densities;
    }
    let up = -gravity / g;
    let bodies = connected_bodies(positions, BODY_LINK * spacing);
    let count = bodies.iter().map(|&b| b as usize + 1).max().unwrap_or(0);
    let mut top = vec![f32::NEG_INFINITY; count];
    let mut supported = vec![false; count];
    for (x, &b) in positions.iter().zip(&bodies) {
        let b = b as usize;
        top[b] = top[b].max(up.dot(*x));
        if !supported[b] && wall_distance(*x) < support_radius {
            supported[b] = true;
        }
    }
    let per_depth = rest_density * g / (speed_of_sound * speed_of_sound);
    for ((rho, x), &b) in densities.iter_mut().zip(positions).zip(&bodies) {
        let b = b as usize;
        if supported[b] {
            let depth = (top[b] + 0.5 * spacing - up.dot(*x)).max(0.0);
            *rho = rest_density + per_depth * depth;
        }
    }
    densities
}

/// Labels 0, 1, … of the connected components of `positions` under "closer than `link`"
/// (union–find over a hash grid of cell size `link`).
fn connected_bodies(positions: &[Vec3], link: f32) -> Vec<u32> {
    let cell_of = |x: Vec3| (x / link).floor().as_ivec3();
    let mut cells: HashMap<IVec3, Vec<u32>> = HashMap::new();
    for (i, x) in positions.iter().enumerate() {
        cells.entry(cell_of(*x)).or_default().push(i as u32);
    }
    let mut parent: Vec<u32> = (0..positions.len() as u32).collect();
    fn root(parent: &mut [u32], mut i: u32) -> u32 {
        while parent[i as usize] != i {
            let up = parent[parent[i as usize] as usize];
            parent[i as usize] = up;
            i = up;
        }
        i
    }
    let link2 = link * link;
    for (cell, members) in &cells {
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(others) = cells.get(&(*cell + IVec3::new(dx, dy, dz))) else {
                        continue;
                    };
                    for &i in members {
                        for &j in others {
                            if j <= i
                                || positions[i as usize].distance_squared(positions[j as usize])
                                    >= link2
                            {
                                continue;
                            }
                            let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                            if a != b {
                                parent[a.max(b) as usize] = a.min(b);
                            }
                        }
                    }
                }
            }
        }
    }
    let mut labels = vec![u32::MAX; positions.len()];
    let mut next = 0;
    let mut out = Vec::with_capacity(positions.len());
    for i in 0..positions.len() as u32 {
        let r = root(&mut parent, i) as usize;
        if labels[r] == u32::MAX {
            labels[r] = next;
            next += 1;
        }
        out.push(labels[r]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(min: Vec3, n: [u32; 3], spacing: f32) -> Vec<Vec3> {
        let mut out = Vec::new();
        for i in 0..n[0] {
            for j in 0..n[1] {
                for k in 0..n[2] {
                    out.push(min + (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * spacing);
                }
            }
        }
        out
    }

    #[test]
    fn a_resting_block_gets_its_hydrostatic_density_and_a_falling_ball_none() {
        let dx = 0.01;
        // A block on the floor y = 0 (10 layers) and a separate block in the air.
        let mut x = block(Vec3::ZERO, [4, 10, 4], dx);
        let resting = x.len();
        x.extend(block(Vec3::new(1.0, 1.0, 1.0), [3, 3, 3], dx));
        let (g, c, rho0) = (9.81f32, 20.0f32, 1000.0f32);
        let rho =
            hydrostatic_densities(&x, dx, 2.0 * dx, Vec3::new(0.0, -g, 0.0), rho0, c, |p| p.y);
        for (p, r) in x[..resting].iter().zip(&rho) {
            // Free surface at the block's top face, y = 0.1.
            let expected = rho0 * (1.0 + g * (0.1 - p.y) / (c * c));
            assert!((r - expected).abs() < 1e-3, "{p}: {r} against {expected}");
        }
        assert!(rho[resting..].iter().all(|r| *r == rho0));
    }

    #[test]
    fn bodies_are_the_connected_components() {
        let dx = 0.01;
        let mut x = block(Vec3::ZERO, [2, 2, 2], dx);
        x.extend(block(Vec3::new(0.02, 0.0, 0.0), [2, 2, 2], dx)); // touching: joined
        x.extend(block(Vec3::new(0.1, 0.0, 0.0), [2, 2, 2], dx)); // apart
        let labels = connected_bodies(&x, 1.5 * dx);
        assert!(labels[..16].iter().all(|l| *l == 0));
        assert!(labels[16..].iter().all(|l| *l == 1));
    }
}
