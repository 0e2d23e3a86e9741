//! Emitters: the discs of particles they add each step, and the spots already taken.

use super::*;

impl Simulation {
    /// Pours every emitter's inflow since the last call (the steps actually taken).
    pub(super) fn emit(&mut self) {
        if self.emitters.is_empty() {
            return;
        }
        let since = self.emitted_until;
        let elapsed = self.time - since;
        self.emitted_until = self.time;
        let before = self.positions.len();
        for e in &mut self.emitters {
            e.emit(
                since,
                elapsed,
                self.params.spacing,
                &mut self.positions,
                &mut self.velocities,
            );
        }
        let added = self.positions.len() - before;
        if added == 0 {
            return;
        }
        // Drop emitted particles that land inside a wall or on fluid already there.
        let blocked = blocked_emissions(
            &self.positions[..before],
            &self.positions[before..],
            EMITTER_CLEARANCE * self.params.spacing,
        );
        let mut kept = before;
        for i in before..self.positions.len() {
            if !blocked[i - before] && self.walls.distance(self.positions[i]) >= 0.0 {
                self.positions[kept] = self.positions[i];
                self.velocities[kept] = self.velocities[i];
                kept += 1;
            }
        }
        self.emissions_blocked += blocked.iter().filter(|b| **b).count();
        self.positions.truncate(kept);
        self.velocities.truncate(kept);
        let n = self.positions.len();
        self.accelerations.resize(n, Vec3::ZERO);
        self.densities.resize(n, self.params.rest_density);
        self.pressures.resize(n, 0.0);
        self.neighbor_records.resize(n, NeighborRecord::default());
        for _ in before..n {
            self.ids.push(self.next_id);
            self.next_id += 1;
        }
    }
}

/// An emitted particle closer than this many spacings to a fluid particle is not placed: its
/// spot is taken. The inflow's own previous layer sits one spacing downstream, so an open inlet
/// is never blocked. Without the check an inlet under the surface kept adding particles onto the
/// fluid (measured: a 10 m/s jet filling a closed 0.4 m box, worst compression 38 % under
/// WCSPH, 42 % under DFSPH by 0.5 s).
pub const EMITTER_CLEARANCE: f32 = 0.75;

/// For each of `new` (m), whether some particle of `existing` lies closer than `clearance`
/// (m): one parallel pass over the existing particles, testing only those in the box around
/// the new ones.
pub(super) fn blocked_emissions(existing: &[Vec3], new: &[Vec3], clearance: f32) -> Vec<bool> {
    let mut blocked = vec![false; new.len()];
    let Some(first) = new.first() else {
        return blocked;
    };
    let (lo, hi) = new
        .iter()
        .fold((*first, *first), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let (lo, hi) = (lo - Vec3::splat(clearance), hi + Vec3::splat(clearance));
    let clearance2 = clearance * clearance;
    let hits: Vec<u32> = existing
        .par_iter()
        .filter(|p| p.cmpge(lo).all() && p.cmple(hi).all())
        .flat_map_iter(|p| {
            new.iter()
                .enumerate()
                .filter(move |(_, q)| p.distance_squared(**q) < clearance2)
                .map(|(k, _)| k as u32)
        })
        .collect();
    for k in hits {
        blocked[k as usize] = true;
    }
    blocked
}
