//! WCSPH's continuity density (`solver.density = "continuity"`, the default): the density is
//! part of the state and advanced with its rate of change instead of being summed from the
//! positions each step (the paper's eqs. 5, 21–22, `"summation"`).
//!
//! Dρ_i/Dt = (1/λ) Σ_j m (v_i − v_j)·∇W_ij + D_i,  ρ_i = ρ_fluid,i + Z_ρ(d_i)
//!
//! - the fluid's share with the spiky gradient of the pressure force (eq. 19), scaled by the
//!   same gradient correction 1/λ as the pressure force, so that the rate of a linear velocity
//!   field is exactly −ρ∇·v on the rest lattice and sound travels at c;
//! - the walls' share Z_ρ(d_i) (eqs. 21–22, or the boundary particles' sum) is a function of
//!   the position: each step adds its change since the last, so a particle moved by eq. 26
//!   (a displacement without a velocity) loses what it gained on approach;
//! - D_i, the δ-SPH density diffusion (Molteni & Colagrossi 2009; Antuono et al. 2010, eq. 7
//!   there) with Fourtakas et al. 2019's hydrostatic correction:
//!   D_i = 2 δ h c Σ_j (ρ_j − ρ_i − ρ^H_ji) (x_ji·∇W_ij)/|x_ij|² V_j, h = r_e/2,
//!   ρ^H_ji = (ρ0/c²) g·x_ji the hydrostatic density difference of the linear equation of state
//!   (eq. 12). Only the departure from hydrostatics diffuses, so a still tank's pressure
//!   profile is not smoothed away. The walls add no diffusion (a zero-gradient condition on
//!   ρ − ρ^H, as DualSPHysics' fluid-only δ-SPH);
//! - every `solver.density_reinitialisation` steps, Shepard's normalised sum
//!   ρ_i = Σ_j m W_ij / Σ_j (m/ρ_j) W_ij (Colagrossi & Landrini 2003) ties the density back to
//!   the particles' volumes, from which the integrated density drifts after impacts.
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

use super::{LIGHT_RUN, Simulation, for_each_particle};
use crate::pair_sums::{CheckedRow, ContinuityConstants, ContinuitySums};

impl Simulation {
    /// ρ_i ← ρ_i + Δt Dρ_i/Dt over the step `dt` just taken (see the module), with the current
    /// positions, velocities and densities; the lists and the boundary's wall data must be
    /// those of the current positions. On the steps of `solver.density_reinitialisation` the
    /// density the rate is added to is first re-initialised (see
    /// [`Simulation::shepard_density`]), from the same pass's sums. Fills the records'
    /// positions, velocities and densities on the way (the pressure pass completes them).
    pub(super) fn advance_densities(&mut self, dt: f32) {
        self.records_from_state();
        if dt <= 0.0 {
            self.track_wall_densities();
            return;
        }
        let p = &self.params;
        let derivative = self.pressure_kernel.derivative(0.0);
        let divergence_scale = p.mass * derivative * p.gradient_correction;
        // 2 δ h c (−m W'(0)) with h = r_e/2.
        let diffusion_scale = -self.scene.fluid.density_diffusion
            * p.support_radius
            * p.speed_of_sound
            * p.mass
            * derivative;
        let constants = ContinuityConstants {
            inv_support: 1.0 / p.support_radius,
            inv_support2: 1.0 / (p.support_radius * p.support_radius),
            hydrostatic: p.gravity * (p.rest_density / p.stiffness),
        };
        let every = self.scene.solver.density_reinitialisation;
        let reinitialise = every > 0 && self.step_count.is_multiple_of(u64::from(every));
        let (lists, records, sums) = (&self.lists, &self.neighbor_records[..], self.pair_sums);
        for_each_particle(
            &mut self.densities,
            || (),
            |(), i, rho| {
                let s = sums.continuity(records, i, CheckedRow::of(lists, i), &constants);
                let rate = s.divergence * divergence_scale + s.diffusion * diffusion_scale;
                if reinitialise {
                    *rho = Self::shepard_density(&s, *rho);
                }
                *rho += rate * dt;
            },
        );
        self.track_wall_densities();
    }

    /// Shepard's re-initialisation of the continuity density (Colagrossi & Landrini 2003):
    /// ρ_i ← Σ_j V_j W_ij (ρ_j − ρ^H_j + ρ^H_i) / Σ_j V_j W_ij over the fluid neighbours
    /// (poly6, V_j = m/ρ_j), normalising the departure from hydrostatics as the diffusion does
    /// (Fourtakas et al. 2019), so that a hydrostatic profile is kept. It ties the density
    /// back to the particles' volumes, from which the continuity equation drifts in violent
    /// flows, and keeps ρ0 at a free surface (the sum is normalised). It filters the
    /// densities the step starts from, before the step's rate is added: one pass over the
    /// neighbours serves both. `rho` is kept where the sum is empty.
    fn shepard_density(sums: &ContinuitySums, rho: f32) -> f32 {
        if sums.shepard_volume > 0.0 {
            sums.shepard_mass / sums.shepard_volume
        } else {
            rho
        }
    }

    /// The walls' share of the density at the current positions, Z_ρ(d_i) (eqs. 21–22, or the
    /// boundary particles' sum), and its change since the last call added to each density:
    /// the walls' part of the continuity density is a function of the position, not of the
    /// path, so a particle moved out by eq. 26 (a displacement without a velocity) loses the
    /// wall density it gained on approach, as the summed density would. Measured on the
    /// Lobovský dam break (H/Δx = 15, mean pressure over T = 3–5 at P1): the walls' share as a
    /// rate v_i·Σ_k m ∇W_ik instead reads 53 % above the experiment (106 % with the mirror's
    /// doubled rate): the compression of a particle stopped by eq. 26 is never released.
    fn track_wall_densities(&mut self) {
        let n = self.positions.len();
        let mut now = std::mem::take(&mut self.wall_densities_now);
        now.clear();
        now.resize(n, 0.0);
        self.boundary.add_density(&self.positions, &mut now);
        self.wall_densities.resize(n, f32::NAN);
        self.densities
            .par_chunks_mut(LIGHT_RUN)
            .zip(self.wall_densities.par_chunks_mut(LIGHT_RUN))
            .zip(now.par_chunks(LIGHT_RUN))
            .for_each(|((rhos, before), now)| {
                for ((rho, before), now) in rhos.iter_mut().zip(before).zip(now) {
                    // NaN: a particle new since the last call (emitted, restored, the first
                    // step), whose density already is its total.
                    if !before.is_nan() {
                        *rho += *now - *before;
                    }
                    *before = *now;
                }
            });
        self.wall_densities_now = now;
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
