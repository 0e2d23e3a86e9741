//! [`ArtificialViscosityTable`]: Monaghan's artificial viscosity against a wall at rest,
//! tabulated over the distance to the wall and the direction of motion.

use crate::error::WallWeightError;
use crate::functions::{WallWeightFunctions, WeightMethod, check_gradient_radius};
use sph_kernels::Kernel;

/// Distance samples on `[0, r_e]`.
const DISTANCE_SAMPLES: usize = 97;
/// Direction samples on `cos θ ∈ [−1, 1]`.
const DIRECTION_SAMPLES: usize = 49;

/// [`WallWeightFunctions::artificial_viscosity`] — the artificial viscosity `Π` (Monaghan 1992)
/// that virtual wall particles at rest exert on a fluid particle, with Monaghan's approach
/// switch — tabulated on a `97 × 49` grid of the distance `d ∈ [0, r_e]` and the direction
/// `cos θ = v̂ · n ∈ [−1, 1]`, interpolated bilinearly in f32. The term depends on the
/// direction because the switch keeps only the virtual particles the fluid particle moves
/// toward: straight at the wall it brakes the approach, along the wall it drags and lifts,
/// away from it nothing acts. The tangential part is stored per unit of wall-parallel speed,
/// `A_t / sin θ`, which is smooth in `cos θ` (its limit at `±1`) where `A_t` has `sin θ`'s
/// infinite slope: so the wall's term for velocity `v = v_n n + v_t` is
/// `|v| A_n n + (A_t / sin θ) v_t`, times `m α c h / ρ_i`. [`Self::accuracy`] reports the
/// interpolation error measured at build time (1.0e-3 of the peak at `r_e = 2Δx`, 2.0e-3 at
/// `3Δx`).
#[derive(Debug, Clone, PartialEq)]
pub struct ArtificialViscosityTable {
    /// `(A_n, A_t / sin θ)` at `(d_i, c_j)`, row-major in `d`.
    values: Vec<[f32; 2]>,
    distance_scale: f32,
    support_radius: f32,
    accuracy: f64,
}

impl ArtificialViscosityTable {
    /// Builds the table for a fluid of initial spacing `spacing` (m) with the pressure kernel
    /// `gradient_kernel` (spiky in the solver) and Monaghan's softening `ε` = `softening` (m²,
    /// `0.01 h²`), always on the lattice construction ([`WeightMethod::Lattice`]: the virtual
    /// layers at `(n + ½)Δx` behind the surface), whichever construction the density weights
    /// use. The continuum's nested quadrature ([`WeightMethod::Continuous`] of
    /// [`WallWeightFunctions::artificial_viscosity`]) costs about a second per table, and this
    /// term is a numerical dissipation, not a weight that has to complete the interior sum
    /// (the two constructions differ by up to 7 % of the peak at `r_e = 4Δx`, see the tests).
    /// `density_kernel` only fixes the support radius.
    ///
    /// # Errors
    /// As [`WallWeightFunctions::new`] (spacing, support radii), and
    /// [`WallWeightError::GradientSupportRadiusMismatch`] when the kernels' radii differ.
    pub fn build<KD: Kernel, KG: Kernel>(
        density_kernel: &KD,
        gradient_kernel: &KG,
        spacing: f64,
        softening: f64,
    ) -> Result<Self, WallWeightError> {
        check_gradient_radius(density_kernel, gradient_kernel)?;
        let support_radius = density_kernel.support_radius_f64();
        let functions = WallWeightFunctions::new(
            density_kernel,
            density_kernel,
            spacing,
            WeightMethod::Lattice,
        )?;
        let softening = softening.max(0.0);
        // (A_n, A_t / sin θ): the tangential part per unit of wall-parallel speed is smooth
        // in cos θ where A_t itself has sin θ's infinite slope (at ±1, where it is the limit).
        let exact = |d: f64, c: f64| {
            let c = c.clamp(-1.0 + 1e-9, 1.0 - 1e-9);
            let (normal, tangential) =
                functions.artificial_viscosity(gradient_kernel, softening, d, c);
            (normal, tangential / (1.0 - c * c).sqrt())
        };
        let step = support_radius / (DISTANCE_SAMPLES - 1) as f64;
        let direction_step = 2.0 / (DIRECTION_SAMPLES - 1) as f64;
        let mut values = Vec::with_capacity(DISTANCE_SAMPLES * DIRECTION_SAMPLES);
        for i in 0..DISTANCE_SAMPLES {
            for j in 0..DIRECTION_SAMPLES {
                let (n, t) = exact(i as f64 * step, -1.0 + j as f64 * direction_step);
                values.push([n as f32, t as f32]);
            }
        }
        let mut table = Self {
            values,
            distance_scale: (1.0 / step) as f32,
            support_radius: support_radius as f32,
            accuracy: 0.0,
        };
        // Probes at the cell centres, where bilinear interpolation errs most.
        let peak = table
            .values
            .iter()
            .fold(0.0f32, |m, v| m.max(v[0].abs()).max(v[1].abs()));
        let mut worst = 0.0f64;
        for i in 0..DISTANCE_SAMPLES - 1 {
            for j in 0..DIRECTION_SAMPLES - 1 {
                let d = (i as f64 + 0.5) * step;
                let c = -1.0 + (j as f64 + 0.5) * direction_step;
                let (n, t) = exact(d, c);
                let (tn, tt) = table.lookup(d as f32, c as f32);
                worst = worst
                    .max((f64::from(tn) - n).abs())
                    .max((f64::from(tt) - t).abs());
            }
        }
        table.accuracy = worst / f64::from(peak).max(f64::MIN_POSITIVE);
        Ok(table)
    }

    /// `(A_n, A_t / sin θ)` (1/m⁵ each) of [`WallWeightFunctions::artificial_viscosity`] at
    /// `distance` (m) and `cos_approach = cos θ = v̂ · n`: zero at and beyond `r_e`;
    /// `distance < 0` clamps to 0 and `cos_approach` to `[−1, 1]`.
    #[inline]
    #[must_use]
    pub fn lookup(&self, distance: f32, cos_approach: f32) -> (f32, f32) {
        // NaN fails this test too.
        if distance.is_nan() || distance >= self.support_radius {
            return (0.0, 0.0);
        }
        let x = distance.max(0.0) * self.distance_scale;
        let y = (cos_approach.clamp(-1.0, 1.0) + 1.0) * (0.5 * (DIRECTION_SAMPLES - 1) as f32);
        let i = (x as usize).min(DISTANCE_SAMPLES - 2);
        let j = (y as usize).min(DIRECTION_SAMPLES - 2);
        let (u, w) = (x - i as f32, y - j as f32);
        let at = |a: usize, b: usize| self.values[a * DIRECTION_SAMPLES + b];
        let (v00, v01, v10, v11) = (at(i, j), at(i, j + 1), at(i + 1, j), at(i + 1, j + 1));
        let mix = |k: usize| {
            (1.0 - u) * ((1.0 - w) * v00[k] + w * v01[k]) + u * ((1.0 - w) * v10[k] + w * v11[k])
        };
        (mix(0), mix(1))
    }

    /// The largest `|table − direct|` at the cells' centres over the largest `|value|`.
    #[must_use]
    pub fn accuracy(&self) -> f64 {
        self.accuracy
    }

    /// Heap bytes held.
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        self.values.capacity() * size_of::<[f32; 2]>()
    }
}
