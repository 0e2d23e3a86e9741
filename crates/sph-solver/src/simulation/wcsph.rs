//! The WCSPH step's fluid phases (see [`Simulation`]): the summed density, the equation of
//! state, the fluid's pair forces and the walls' accelerations.

use super::*;

impl Simulation {
    /// The density sum's constants: m W_poly6(0) (kg/m³) and 1/r_e² (1/m²).
    pub(super) fn density_constants(&self) -> (f32, f32) {
        let support = f64::from(self.params.support_radius);
        (
            self.params.mass * self.density_kernel.value_from_squared(0.0),
            (1.0 / (support * support)) as f32,
        )
    }

    /// Eq. 5 (the fluid's part; [`Boundary::add_density`] adds eq. 21's wall term after it):
    /// ρ_i = Σ_j m W_poly6(x_i − x_j).
    ///
    /// Without branches: W_poly6 = W(0) t³ with t = max(1 − r²/r_e², 0) (eq. 18), so the pairs
    /// in the lists' skin (r ≥ r_e) add exactly 0.
    pub(super) fn compute_densities(&mut self) {
        let (scale, inv_support2) = self.density_constants();
        self.positions_into_records();
        if std::mem::take(&mut self.density_sums_fresh) {
            self.densities.par_chunks_mut(LIGHT_RUN).for_each(|rhos| {
                for rho in rhos {
                    *rho *= scale;
                }
            });
            return;
        }
        let lists = &self.lists;
        let sums = self.pair_sums;
        let records = &self.neighbor_records[..];
        for_each_particle(
            &mut self.densities,
            || (),
            |(), i, rho| {
                *rho = scale * sums.density(records, i, CheckedRow::of(lists, i), inv_support2);
            },
        );
    }

    /// Eq. 12: p_i = k (ρ_i − ρ0), optionally clamped at 0; also completes each particle's
    /// [`NeighborRecord`] for the force pass (p/ρ², velocity, ρ). Returns the step's density errors
    /// (max and mean of max(ρ_i − ρ0, 0)/ρ0, as [`Simulation::density_errors`]), computed in the
    /// same pass.
    pub(super) fn compute_pressures(&mut self) -> (f32, f32) {
        let k = self.params.stiffness;
        let rho0 = self.params.rest_density;
        let clamp = self.clamp_negative_pressure;
        let n = self.densities.len();
        let runs: Vec<(f32, f64)> = self
            .pressures
            .par_chunks_mut(LIGHT_RUN)
            .zip(self.neighbor_records.par_chunks_mut(LIGHT_RUN))
            .zip(self.densities.par_chunks(LIGHT_RUN))
            .zip(self.velocities.par_chunks(LIGHT_RUN))
            .map(|(((ps, records), rhos), vs)| {
                let (mut max, mut sum) = (0.0f32, 0.0f64);
                for (((p, record), rho), v) in ps.iter_mut().zip(records).zip(rhos).zip(vs) {
                    let value = k * (rho - rho0);
                    *p = if clamp { value.max(0.0) } else { value };
                    // The position half was written by the density pass (positions unchanged
                    // since).
                    record.position_term.w = *p / (rho * rho);
                    record.velocity_density = v.extend(*rho);
                    let e = ((rho - rho0) / rho0).max(0.0);
                    max = max.max(e);
                    sum += f64::from(e);
                }
                (max, sum)
            })
            .collect();
        // The runs' sums in order: the same mean on any number of threads.
        let (max, sum) = runs
            .iter()
            .fold((0.0f32, 0.0f64), |a, b| (a.0.max(b.0), a.1 + b.1));
        if n == 0 {
            (0.0, 0.0)
        } else {
            (max, (sum / n as f64) as f32)
        }
    }

    /// The boundary's step-independent wall accelerations, added to the fluid pass's
    /// ([`Simulation::fluid_pair_forces`]): the second half of the force computation.
    pub(super) fn add_wall_accelerations(&mut self) {
        let fluid = FluidState {
            positions: &self.positions,
            velocities: &self.velocities,
            densities: &self.densities,
            pressures: &self.pressures,
        };
        self.boundary
            .add_acceleration(fluid, &mut self.accelerations);
    }

    /// The fluid pass of the forces: the pressure force (eq. 11's role), eq. 17 (viscosity,
    /// skipped when μ = 0) and gravity, with the viscosity terms the scene uses compiled in
    /// ([`Simulation::fluid_forces`]); the boundary's wall terms follow
    /// ([`Simulation::add_wall_accelerations`]).
    ///
    /// Pressure: a_i = −Σ_j m (p_i/ρ_i² + p_j/ρ_j²) ∇W_spiky(x_i − x_j) (Monaghan 1992), not
    /// eq. 11 as printed. Eq. 11 (Müller 2003) reproduces only half the pressure gradient inside
    /// uniform fluid: there Σ_j (m/ρ_j) ∇W_ij = 0, so −Σ_j m (p_i + p_j)/(2ρ_j) ∇W_ij ≈ −½∇p,
    /// and a tank at rest settles at twice the hydrostatic pressure (measured: 1.8–3.8 × ρ g H
    /// on the floor of the hydrostatic test tank). Both forms are antisymmetric in i, j (momentum
    /// is conserved); Monaghan's gives ∇p/ρ.
    ///
    /// Viscosity (eq. 17 divided by ρ_i): a_i = (μ/ρ_i) Σ_j m (v_j − v_i)/ρ_j ∇²W_visc.
    pub(super) fn fluid_pair_forces(&mut self) {
        match (
            self.params.viscosity > 0.0,
            self.params.artificial_viscosity > 0.0,
        ) {
            (false, false) => self.fluid_forces::<false, false>(),
            (true, false) => self.fluid_forces::<true, false>(),
            (false, true) => self.fluid_forces::<false, true>(),
            (true, true) => self.fluid_forces::<true, true>(),
        }
    }

    /// The fluid–fluid pair terms of [`Simulation::fluid_pair_forces`] plus gravity, with
    /// the viscosity (eq. 17) and Monaghan's artificial viscosity compiled in only when used.
    ///
    /// Artificial viscosity (Monaghan 1992, eq. 4.1 there): for approaching pairs
    /// (v_ij · x_ij < 0) Π_ij = −α c h (v_ij · x_ij) / (ρ̄_ij (|x_ij|² + 0.01 h²)), h = r_e/2,
    /// ρ̄_ij = (ρ_i + ρ_j)/2, added to the pressure factor: a_i −= Σ_j m Π_ij ∇W_spiky.
    pub(super) fn fluid_forces<const VISCOUS: bool, const ARTIFICIAL: bool>(&mut self) {
        let m = self.params.mass;
        // The pressure (and artificial viscosity) sum is scaled by 1/λ, the viscosity sum is not.
        let m_pressure = m * self.params.gradient_correction;
        let mu = self.params.viscosity;
        let g = self.params.gravity;
        let artificial_scale = artificial_viscosity_scale(
            self.params.artificial_viscosity,
            self.params.speed_of_sound,
            self.params.support_radius,
        );
        let softening = artificial_viscosity_softening(self.params.support_radius);
        let lists = &self.lists;
        let records = &self.neighbor_records[..];
        let sums = self.pair_sums;
        // Without branches (eqs. 19, 20): ∇W_spiky = W'(0) t² r̂ and ∇²W_visc = ∇²W(0) t with
        // t = max(1 − r/r_e, 0), so the pairs in the lists' skin (r ≥ r_e) add exactly 0. The
        // constant factors are applied once per particle.
        let constants = ForceConstants {
            inv_support: (1.0 / f64::from(self.params.support_radius)) as f32,
            artificial_scale,
            softening,
        };
        let pressure_scale = -self.pressure_kernel.derivative(0.0) * m_pressure;
        let viscosity_scale = self.viscosity_kernel.laplacian(0.0) * mu * m;
        for_each_particle(
            &mut self.accelerations,
            || (),
            |(), i, a| {
                let f = sums.forces::<VISCOUS, ARTIFICIAL>(
                    records,
                    i,
                    CheckedRow::of(lists, i),
                    &constants,
                );
                *a = if VISCOUS {
                    let rho_i = records[i].velocity_density.w;
                    f.pressure * pressure_scale + f.viscosity * (viscosity_scale / rho_i) + g
                } else {
                    f.pressure * pressure_scale + g
                };
            },
        );
    }
}
