//! Particle generation: fluid blocks and spheres filled on a cubic lattice at the spacing, and
//! the discs of emitters.

use crate::scene::{Emitter, FluidBlock, FluidSphere};
use glam::Vec3;

/// Lattice points of a block: `min + (i + ½) Δx` for every `i` that fits inside `max`.
pub(crate) fn block_points(block: &FluidBlock, spacing: f32, out: &mut Vec<Vec3>) {
    let min = Vec3::from(block.min);
    let extent = Vec3::from(block.max) - min;
    // A small tolerance so that a block of exactly n spacings holds n particles per axis even
    // when the division rounds down.
    let count = (extent / spacing + Vec3::splat(1e-3)).floor().as_uvec3();
    out.reserve((count.x * count.y * count.z) as usize);
    for i in 0..count.x {
        for j in 0..count.y {
            for k in 0..count.z {
                let offset = Vec3::new(i as f32, j as f32, k as f32) + Vec3::splat(0.5);
                out.push(min + offset * spacing);
            }
        }
    }
}

/// Lattice points of a ball: `center + (i, j, k) Δx` with distance to the centre below the radius.
pub(crate) fn sphere_points(sphere: &FluidSphere, spacing: f32, out: &mut Vec<Vec3>) {
    let center = Vec3::from(sphere.center);
    let n = (sphere.radius / spacing).ceil() as i32;
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                let offset = Vec3::new(i as f32, j as f32, k as f32) * spacing;
                if offset.length() < sphere.radius {
                    out.push(center + offset);
                }
            }
        }
    }
}

/// An emitter resolved for stepping: the disc's lattice offsets and how far the inflow has
/// advanced since the last layer was placed.
#[derive(Clone, Debug)]
pub(crate) struct EmitterState {
    pub center: Vec3,
    pub direction: Vec3,
    pub speed: f32,
    pub start: f64,
    pub stop: f64,
    /// Offsets in the disc plane, m.
    pub disc: Vec<Vec3>,
    /// Inflow length since the last layer, m.
    pub advanced: f64,
}

impl EmitterState {
    pub(crate) fn new(e: &Emitter, spacing: f32) -> Self {
        let direction = Vec3::from(e.direction).normalize();
        let (u, w) = direction.any_orthonormal_pair();
        let n = (e.radius / spacing).ceil() as i32;
        let mut disc = Vec::new();
        for i in -n..=n {
            for j in -n..=n {
                let offset = (u * i as f32 + w * j as f32) * spacing;
                if offset.length() <= e.radius {
                    disc.push(offset);
                }
            }
        }
        EmitterState {
            center: Vec3::from(e.center),
            direction,
            speed: e.speed,
            start: e.start,
            stop: e.stop.unwrap_or(f64::INFINITY),
            disc,
            // The first layer comes out at the start time.
            advanced: f64::from(spacing),
        }
    }

    /// Advances the inflow over `[time, time + dt]` and appends new particles (positions shifted
    /// downstream by the inflow since they entered, velocity `speed · direction`).
    pub(crate) fn emit(
        &mut self,
        time: f64,
        dt: f64,
        spacing: f32,
        positions: &mut Vec<Vec3>,
        velocities: &mut Vec<Vec3>,
    ) -> usize {
        let begin = time.max(self.start);
        let end = (time + dt).min(self.stop);
        if end < begin || (end == begin && begin != self.start) {
            return 0;
        }
        self.advanced += f64::from(self.speed) * (end - begin);
        let mut count = 0;
        let spacing = f64::from(spacing);
        while self.advanced >= spacing - 1e-9 {
            self.advanced -= spacing;
            let shift = self.direction * self.advanced as f32;
            let velocity = self.direction * self.speed;
            for offset in &self.disc {
                positions.push(self.center + *offset + shift);
                velocities.push(velocity);
            }
            count += self.disc.len();
        }
        count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_of_whole_spacings_holds_that_many_particles() {
        let mut pts = Vec::new();
        let block = FluidBlock::new([0.0; 3], [0.2, 0.4, 0.1]);
        block_points(&block, 0.02, &mut pts);
        assert_eq!(pts.len(), 10 * 20 * 5);
        assert!((pts[0] - Vec3::splat(0.01)).length() < 1e-6);
    }

    #[test]
    fn sphere_volume_matches_particle_count() {
        let mut pts = Vec::new();
        let sphere = FluidSphere {
            center: [0.0; 3],
            radius: 0.2,
            velocity: [0.0; 3],
        };
        sphere_points(&sphere, 0.01, &mut pts);
        let volume = 4.0 / 3.0 * std::f32::consts::PI * 0.2f32.powi(3);
        let lattice_volume = pts.len() as f32 * 1e-6;
        // A lattice ball of radius 20 spacings: the count error is a surface effect, < 1 %.
        assert!((lattice_volume / volume - 1.0).abs() < 0.01);
    }

    #[test]
    fn emitter_places_one_layer_per_spacing_of_inflow() {
        let e = Emitter {
            center: [0.0, 1.0, 0.0],
            direction: [0.0, -2.0, 0.0],
            radius: 0.05,
            speed: 1.0,
            start: 0.0,
            stop: Some(1.0),
        };
        let mut state = EmitterState::new(&e, 0.01);
        let per_layer = state.disc.len();
        let (mut p, mut v) = (Vec::new(), Vec::new());
        let mut t = 0.0;
        while t < 2.0 {
            state.emit(t, 0.001, 0.01, &mut p, &mut v);
            t += 0.001;
        }
        // 1 m of inflow at 1 m/s over [0, 1] s → 100 layers, plus the one at t = 0.
        assert_eq!(p.len(), per_layer * 101);
        assert!(
            v.iter()
                .all(|v| (*v - Vec3::new(0.0, -1.0, 0.0)).length() < 1e-6)
        );
    }
}
