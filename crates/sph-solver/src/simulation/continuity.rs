//! WCSPH's continuity density (`solver.density = "continuity"`, the default): the density is
//! part of the state and advanced with its rate of change instead of being summed from the
//! positions each step (the paper's eqs. 5, 21–22, `"summation"`).
//!
//! Dρ_i/Dt = (1/λ) [Σ_j m (v_i − v_j)·∇W_ij + v_i·Σ_k m ∇W_ik] + D_i
//!
//! - the fluid's share with the spiky gradient of the pressure force (eq. 19), and the walls'
//!   share from the boundary's wall gradient (walls at rest: the virtual particles' velocity
//!   is 0), both scaled by the same gradient correction 1/λ as the pressure force, so that the
//!   rate of a linear velocity field is exactly −ρ∇·v on the rest lattice and sound travels
//!   at c;
//! - D_i, the δ-SPH density diffusion (Molteni & Colagrossi 2009; Antuono et al. 2010, eq. 7
//!   there) with Fourtakas et al. 2019's hydrostatic correction:
//!   D_i = 2 δ h c Σ_j (ρ_j − ρ_i − ρ^H_ji) (x_ji·∇W_ij)/|x_ij|² V_j, h = r_e/2,
//!   ρ^H_ji = (ρ0/c²) g·x_ji the hydrostatic density difference of the linear equation of state
//!   (eq. 12). Only the departure from hydrostatics diffuses, so a still tank's pressure
//!   profile is not smoothed away. The walls add no diffusion: their virtual particles carry
//!   the particle's own dynamic density (the mirrored wall density), a zero-gradient
//!   (Neumann) condition on ρ − ρ^H, as DualSPHysics' fluid-only δ-SPH.
//!
//! Why: the summed density is short wherever the support is not full, so at every free surface
//! the pressure is clamped and the particles sink until the layers below are compressed enough
//! to hold them; a still tank starts moving by itself. The continuity density keeps ρ0 at a
//! free surface, and fluid started at its hydrostatic density
//! ([`crate::initial_state::hydrostatic_densities`]) starts in equilibrium.
//!
//! The step: the density is advanced at the start of the next step, ρ_i ← ρ_i + Δt Dρ_i/Dt with
//! the positions and velocities the last step ended with (after its kick and drift), so that the
//! density and velocity updates alternate as a symplectic pair.

use rayon::prelude::*;
use sph_kernels::Kernel;

use super::{LIGHT_RUN, Simulation, dfsph::WallCursor, for_each_particle};
use crate::pair_sums::{CheckedRow, ContinuityConstants};

impl Simulation {
    /// ρ_i ← ρ_i + Δt Dρ_i/Dt over the step `dt` just taken (see the module), with the current
    /// positions, velocities and densities; the lists and the boundary's wall gradients must be
    /// those of the current positions. Fills the records' positions, velocities and densities
    /// on the way (the pressure pass completes them).
    pub(super) fn advance_densities(&mut self, dt: f32) {
        self.records_from_state();
        if dt <= 0.0 {
            return;
        }
        let p = &self.params;
        let derivative = self.pressure_kernel.derivative(0.0) as f32;
        let divergence_scale = p.mass * derivative * p.gradient_correction;
        let wall_scale = p.gradient_correction * self.boundary.density_rate_share();
        // 2 δ h c (−m W'(0)) with h = r_e/2.
        let diffusion_scale = -self.scene.fluid.density_diffusion
            * p.support_radius
            * p.speed_of_sound
            * p.mass
            * derivative;
        let constants = ContinuityConstants {
            inv_support: 1.0 / p.support_radius,
            hydrostatic: p.gravity * (p.rest_density / p.stiffness),
        };
        let walls = self.boundary.density_gradients();
        let (lists, records, sums) = (&self.lists, &self.neighbor_records[..], self.pair_sums);
        let diffuse = diffusion_scale != 0.0;
        for_each_particle(
            &mut self.densities,
            || WallCursor::new(walls),
            |cursor, i, rho| {
                let s = sums.continuity(records, i, CheckedRow::of(lists, i), &constants);
                let v = records[i].velocity_density.truncate();
                let mut rate = s.divergence * divergence_scale + v.dot(cursor.at(i)) * wall_scale;
                if diffuse {
                    rate += s.diffusion * diffusion_scale;
                }
                *rho += rate * dt;
            },
        );
    }

    /// The records' positions, velocities and densities from the state (p/ρ² left 0).
    fn records_from_state(&mut self) {
        self.neighbor_records
            .par_chunks_mut(LIGHT_RUN)
            .zip(self.positions.par_chunks(LIGHT_RUN))
            .zip(self.velocities.par_chunks(LIGHT_RUN))
            .zip(self.densities.par_chunks(LIGHT_RUN))
            .for_each(|(((records, xs), vs), rhos)| {
                for (((record, x), v), rho) in records.iter_mut().zip(xs).zip(vs).zip(rhos) {
                    record.position_term = x.extend(0.0);
                    record.velocity_density = v.extend(*rho);
                }
            });
    }
}
