//! The wall weight functions in f64, evaluated directly (no table): the half-space geometry,
//! the lattice and continuous constructions, and the interior lattice sum used to calibrate mass.

use crate::error::WallWeightError;
use crate::quadrature::{integrate, integrate_panels};
use sph_kernels::Kernel;
use std::f64::consts::PI;

/// The largest accepted `support radius / spacing`; SPH uses 2 to 4.
pub const MAX_SUPPORT_OVER_SPACING: f64 = 64.0;

/// How the virtual wall behind a flat wall is summed (paper §4.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum WeightMethod {
    /// The paper's construction: virtual wall particles on a cubic lattice at the fluid spacing
    /// Δx, in layers `Δx/2, 3Δx/2, …` behind the wall surface, averaged over the lattice's
    /// lateral offset (a wall defined by a distance field has no lateral lattice, and fluid
    /// particles do not stay aligned with one). The average is exact: each layer contributes its
    /// plane integral divided by Δx².
    Lattice,
    /// A continuum of wall material of the fluid's number density behind the wall: the kernel
    /// integrated over a half-space. The half-space starts a calibrated offset δ behind the
    /// wall surface (see [`WallWeightFunctions::continuous_wall_offset`]) so that the first
    /// layer of a fluid lattice at rest gets exactly the interior density.
    Continuous,
    /// The paper's construction taken literally (§4.1: "temporary wall particles are placed
    /// perpendicular to the perpendicular line from particle i to the wall boundary […] the
    /// distribution of wall particles […] is determined uniquely when the vector from the wall
    /// is determined"): the virtual lattice of [`WeightMethod::Lattice`] with a column right
    /// behind the particle ([`lattice_wall_sum`] at lateral offset `[0, 0]`), summed point by
    /// point. A fluid lattice at rest, aligned with the walls as a tank's initial block is,
    /// then forms one cubic lattice with the virtual particles in every table — density,
    /// pressure gradient and gradient moments alike — so it starts in equilibrium; the
    /// offset average of [`WeightMethod::Lattice`] is 0.19 % above it in the first layer's
    /// density (poly6, r_e = 2Δx) and below it in the pressure gradient, which pushes the
    /// first layer of a tank off its walls. The artificial viscosity table (a damping term,
    /// zero at rest) keeps the offset average.
    AlignedLattice,
}

impl std::fmt::Display for WeightMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            WeightMethod::Lattice => "lattice",
            WeightMethod::Continuous => "continuous",
            WeightMethod::AlignedLattice => "aligned-lattice",
        })
    }
}

/// Checks that the pressure-gradient kernel shares the density kernel's support radius (one
/// table covers one radius).
pub(crate) fn check_gradient_radius<KD: Kernel, KG: Kernel>(
    density_kernel: &KD,
    gradient_kernel: &KG,
) -> Result<(), WallWeightError> {
    let density = density_kernel.support_radius_f64();
    let gradient = gradient_kernel.support_radius_f64();
    if (density - gradient).abs() > 1e-12 * density {
        return Err(WallWeightError::GradientSupportRadiusMismatch { density, gradient });
    }
    Ok(())
}

/// Checks spacing against a support radius; returns `support radius / spacing`.
pub(crate) fn check_spacing(support_radius: f64, spacing: f64) -> Result<f64, WallWeightError> {
    if !(spacing.is_finite() && spacing > 0.0) {
        return Err(WallWeightError::InvalidSpacing(spacing));
    }
    if support_radius < spacing {
        return Err(WallWeightError::SupportSmallerThanSpacing {
            support_radius,
            spacing,
        });
    }
    let ratio = support_radius / spacing;
    if ratio > MAX_SUPPORT_OVER_SPACING {
        return Err(WallWeightError::SpacingTooFine {
            ratio,
            max: MAX_SUPPORT_OVER_SPACING,
        });
    }
    Ok(ratio)
}

/// `∫ f(|x|) dA` over a plane at distance `z ≥ 0` from the origin: `2π ∫_z^{r_e} u f(u) du`
/// (polar coordinates in the plane, `u² = ρ² + z²`).
fn plane_integral(f: &impl Fn(f64) -> f64, support_radius: f64, z: f64) -> f64 {
    if z >= support_radius {
        return 0.0;
    }
    2.0 * PI * integrate(z.max(0.0), support_radius, support_radius, |u| u * f(u))
}

/// `∫ f(|x|) dV` over the half-space `x·n > d`, any `d`: `2π ∫_d^{r_e} (u − d) u f(u) du` for
/// `d ≥ 0` (slab integration, order of integration swapped), and the full-ball integral minus the
/// mirror half-space for `d < 0`.
fn half_space_integral_of(f: &impl Fn(f64) -> f64, support_radius: f64, d: f64) -> f64 {
    if d >= support_radius {
        0.0
    } else if d >= 0.0 {
        2.0 * PI * integrate(d, support_radius, support_radius, |u| (u - d) * u * f(u))
    } else {
        let ball = 4.0 * PI * integrate(0.0, support_radius, support_radius, |u| u * u * f(u));
        ball - half_space_integral_of(f, support_radius, -d)
    }
}

/// `∫_a^{r_e} 2π z² f(|z|) dz`, any `a`: the normal second moment of a half-space of wall
/// material `x·n > a` (the normal part of `∫ (x − x_i) ⊗ ∇f dV`, plane by plane; see
/// [`WallWeightFunctions::gradient_moments`]).
fn normal_moment_half_space_of(f: &impl Fn(f64) -> f64, support_radius: f64, a: f64) -> f64 {
    let moment = |lo: f64, hi: f64| integrate(lo, hi, support_radius, |z| z * z * f(z));
    if a >= support_radius {
        0.0
    } else if a >= 0.0 {
        2.0 * PI * moment(a, support_radius)
    } else {
        2.0 * PI * (moment(0.0, support_radius) + moment(0.0, (-a).min(support_radius)))
    }
}

/// `d/dd` of [`half_space_integral_of`]: minus the plane integral at `|d|`.
fn half_space_slope_of(f: &impl Fn(f64) -> f64, support_radius: f64, d: f64) -> f64 {
    -plane_integral(f, support_radius, d.abs())
}

/// The fraction of `∫ W dV` that lies beyond a plane at distance `d` (m) from the kernel's centre:
/// `∫_{x·n > d} W(|x|) dV` (dimensionless; 1/2 at `d = 0`, 0 for `d ≥ r_e`, 1 for `d ≤ −r_e`).
///
/// For poly6 this is the closed form of DESIGN.md §1,
/// `315/(256 r_e⁹) ∫_d^{r_e} (r_e² − z²)⁴ dz`; for any kernel it is evaluated by Gauss–Legendre
/// quadrature of `2π ∫_d^{r_e} (u − d) u W(u) du`, exact for polynomial kernel pieces.
#[must_use]
pub fn half_space_integral<K: Kernel>(kernel: &K, distance: f64) -> f64 {
    half_space_integral_of(
        &|u| kernel.value_f64(u),
        kernel.support_radius_f64(),
        distance,
    )
}

/// `Σ_j W(|x_i − x_j|)` over a full, infinite cubic lattice of spacing Δx around a lattice
/// particle `i`, including `j = i` (1/m³). With particle mass `m`, the interior density of the
/// rest lattice is `ρ0 = m · Σ_j W`, so a solver that wants rest density `ρ0` uses
/// `m = ρ0 / interior_density_sum(kernel, Δx)` (paper eq. 5 with eq. 12's "density at the
/// initial particle distribution").
pub fn interior_density_sum<K: Kernel>(kernel: &K, spacing: f64) -> Result<f64, WallWeightError> {
    let support_radius = kernel.support_radius_f64();
    check_spacing(support_radius, spacing)?;
    Ok(interior_lattice_sum(
        &|u| kernel.value_f64(u),
        support_radius,
        spacing,
    ))
}

/// The interior gradient moment `F` (1/m³, per unit mass) of a full, infinite cubic lattice of
/// spacing Δx around a lattice particle `i`:
/// `Σ_{j≠i} (x_j − x_i) ⊗ ∇W(x_i − x_j) = F I` with
/// `F = −(1/3) Σ_{j≠i} (x_i − x_j)·∇W(x_i − x_j) = −(1/3) Σ_{j≠i} r_ij W′(r_ij) ≥ 0`
/// (`∇W(x) = W′(|x|) x/|x|`; the cubic lattice makes the tensor isotropic). It tends to the
/// number density `1/Δx³` as `r_e/Δx` grows (`∫ x ⊗ ∇W dV = −I`). A fluid particle next to a
/// flat wall has fluid part + [`WallWeightFunctions::gradient_moments`] ≈ `F I` (exactly, for
/// the aligned virtual lattice).
pub fn interior_gradient_moment<K: Kernel>(
    kernel: &K,
    spacing: f64,
) -> Result<f64, WallWeightError> {
    let support_radius = kernel.support_radius_f64();
    check_spacing(support_radius, spacing)?;
    Ok(interior_gradient_moment_of(kernel, spacing))
}

pub(crate) fn interior_gradient_moment_of<K: Kernel>(kernel: &K, spacing: f64) -> f64 {
    interior_lattice_sum(
        &|u| {
            if u > 0.0 {
                -u * kernel.derivative_f64(u) / 3.0
            } else {
                0.0
            }
        },
        kernel.support_radius_f64(),
        spacing,
    )
}

fn interior_lattice_sum(f: &impl Fn(f64) -> f64, support_radius: f64, spacing: f64) -> f64 {
    let n = (support_radius / spacing).floor() as i64;
    let mut sum = 0.0;
    for a in -n..=n {
        for b in -n..=n {
            for c in -n..=n {
                let r = spacing * ((a * a + b * b + c * c) as f64).sqrt();
                if r < support_radius {
                    sum += f(r);
                }
            }
        }
    }
    sum
}

/// The paper's literal wall sum (eq. 22 without the mass): `Σ_k W(|x_i − x_k|)` (1/m³) over
/// virtual wall particles `k` on a cubic lattice of spacing Δx filling the half-space behind a
/// flat wall, for a particle at `distance` (m) in front of it.
///
/// Placement: the wall surface lies Δx/2 in front of the first virtual layer (layers at depths
/// `Δx/2, 3Δx/2, …` behind the surface). `lateral_offset` (m, two components along the wall)
/// shifts the lattice sideways relative to the particle's foot point; `[0, 0]` puts a virtual
/// column right behind the particle, which is where a fluid lattice aligned with the virtual
/// lattice sees it. [`WeightMethod::Lattice`] is the average of this sum over all offsets.
pub fn lattice_wall_sum<K: Kernel>(
    kernel: &K,
    spacing: f64,
    distance: f64,
    lateral_offset: [f64; 2],
) -> Result<f64, WallWeightError> {
    let support_radius = kernel.support_radius_f64();
    check_spacing(support_radius, spacing)?;
    Ok(aligned_lattice_sum(
        &|u| kernel.value_f64(u),
        support_radius,
        spacing,
        distance.max(0.0),
        lateral_offset,
    ))
}

fn aligned_lattice_sum(
    f: &impl Fn(f64) -> f64,
    support_radius: f64,
    spacing: f64,
    distance: f64,
    lateral_offset: [f64; 2],
) -> f64 {
    lattice_points_sum(
        |r, _, _| f(r),
        support_radius,
        spacing,
        distance,
        lateral_offset,
    )
}

/// `Σ g(r, z, x²)` over the virtual lattice points within `support_radius` of a particle at
/// `distance` in front of the wall: lateral positions `(aΔx, bΔx) + lateral_offset`, depths
/// `z = distance + (n + ½)Δx` behind it, `r = √(x² + y² + z²)`, `x` the first lateral axis'
/// offset.
fn lattice_points_sum(
    g: impl Fn(f64, f64, f64) -> f64,
    support_radius: f64,
    spacing: f64,
    distance: f64,
    lateral_offset: [f64; 2],
) -> f64 {
    let n = (support_radius / spacing).ceil() as i64 + 1;
    let mut sum = 0.0;
    for k in 0.. {
        let z = distance + spacing * (k as f64 + 0.5);
        if z >= support_radius {
            break;
        }
        for a in -n..=n {
            for b in -n..=n {
                let x = a as f64 * spacing + lateral_offset[0];
                let y = b as f64 * spacing + lateral_offset[1];
                let r = (x * x + y * y + z * z).sqrt();
                if r < support_radius {
                    sum += g(r, z, x * x);
                }
            }
        }
    }
    sum
}

/// `d/dd` of a function `f` of the distance at `d ≥ 0` by a central difference over `±h`,
/// second-order one-sided within `h` of 0 (the wall functions are defined for `d ≥ 0`).
fn central_slope(h: f64, d: f64, f: impl Fn(f64) -> f64) -> f64 {
    if d >= h {
        (f(d + h) - f(d - h)) / (2.0 * h)
    } else {
        (-3.0 * f(d) + 4.0 * f(d + h) - f(d + 2.0 * h)) / (2.0 * h)
    }
}

/// The wall weight functions of Harada et al. 2007 (§4.1–4.2, eqs. 22 and 25) for a flat wall,
/// evaluated directly in f64. [`crate::WallWeightTable`] is their f32 tabulation.
///
/// Geometry and conventions (DESIGN.md §1):
/// - A fluid lattice at rest next to a flat wall has its layers at `Δx/2, 3Δx/2, …` in front
///   of the wall surface; the virtual wall lattice continues it behind, at `Δx/2, 3Δx/2, …` behind
///   the surface. Fluid and virtual particles then form one cubic lattice, so fluid sum + wall sum
///   is the interior sum for every fluid particle (exactly, for an aligned virtual lattice).
/// - The rest distance of eq. 26 is therefore `d_rest = Δx/2`: particles of the rest lattice
///   are not pushed, and a particle closer than half a spacing is pushed back to it.
#[derive(Debug, Clone, Copy)]
pub struct WallWeightFunctions<KD: Kernel, KV: Kernel> {
    density_kernel: KD,
    viscosity_kernel: KV,
    spacing: f64,
    support_radius: f64,
    method: WeightMethod,
    interior_density_sum: f64,
    continuous_wall_offset: f64,
}

impl<KD: Kernel, KV: Kernel> WallWeightFunctions<KD, KV> {
    /// The wall weight functions for a fluid of initial spacing `spacing` (m), with the density
    /// kernel (`W` of eq. 22) and the viscosity kernel (`∇²W` of eq. 25). Both kernels must have
    /// the same support radius, at least the spacing and at most 64 spacings.
    pub fn new(
        density_kernel: &KD,
        viscosity_kernel: &KV,
        spacing: f64,
        method: WeightMethod,
    ) -> Result<Self, WallWeightError> {
        let support_radius = density_kernel.support_radius_f64();
        let viscosity_radius = viscosity_kernel.support_radius_f64();
        if (support_radius - viscosity_radius).abs() > 1e-12 * support_radius {
            return Err(WallWeightError::SupportRadiusMismatch {
                density: support_radius,
                viscosity: viscosity_radius,
            });
        }
        check_spacing(support_radius, spacing)?;
        let w = |u: f64| density_kernel.value_f64(u);
        let interior = interior_lattice_sum(&w, support_radius, spacing);
        let continuous_wall_offset = match method {
            WeightMethod::Lattice | WeightMethod::AlignedLattice => 0.0,
            WeightMethod::Continuous => {
                // The first rest layer (distance Δx/2) sees the aligned virtual lattice's sum
                // exactly (fluid + wall = one lattice); find where the continuum must start so
                // that S · H(Δx/2 + δ) equals it. H decreases in its argument; bisection on
                // [−r_e, r_e], where S·H spans [S, 0] and the target lies in [0, S/2].
                let target =
                    aligned_lattice_sum(&w, support_radius, spacing, 0.5 * spacing, [0.0; 2]);
                let (mut lo, mut hi) = (-support_radius, support_radius);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if interior * half_space_integral_of(&w, support_radius, mid) > target {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                    if hi - lo <= 1e-15 * support_radius {
                        break;
                    }
                }
                0.5 * (lo + hi) - 0.5 * spacing
            }
        };
        Ok(Self {
            density_kernel: *density_kernel,
            viscosity_kernel: *viscosity_kernel,
            spacing,
            support_radius,
            method,
            interior_density_sum: interior,
            continuous_wall_offset,
        })
    }

    /// `Z_ρ(d)/m = Σ_k W(r_ik)` (1/m³) for a particle at distance `d` (m) from the wall; the
    /// paper's eq. 22 divided by the particle mass. `d < 0` clamps to 0.
    ///
    /// - [`WeightMethod::Lattice`]: `(1/Δx²) Σ_{n≥0} P(d + (n + ½)Δx)` with the plane integral
    ///   `P(z) = 2π ∫_z^{r_e} u W(u) du` (the lattice sum averaged over lateral offsets).
    /// - [`WeightMethod::Continuous`]: `S · H(d + δ)` with the interior lattice sum `S` (the
    ///   fluid's kernel-sampled number density) and the half-space integral `H`
    ///   ([`half_space_integral`]).
    /// - [`WeightMethod::AlignedLattice`]: `Σ_{a,b,n} W(√((a² + b²)Δx² + z_n²))`,
    ///   `z_n = d + (n + ½)Δx` ([`lattice_wall_sum`] at offset `[0, 0]`).
    #[must_use]
    pub fn density(&self, distance: f64) -> f64 {
        let kernel = self.density_kernel;
        self.wall_sum(&|u| kernel.value_f64(u), distance.max(0.0))
    }

    /// `d/dd` of [`Self::density`], 1/m⁴ (analytic; used for the table's Hermite slopes).
    #[must_use]
    pub fn density_slope(&self, distance: f64) -> f64 {
        let kernel = self.density_kernel;
        self.wall_slope(&|u| kernel.value_f64(u), distance.max(0.0))
    }

    /// `Σ_k ∇²W_visc(r_ik)` (1/m⁵) for a particle at distance `d` (m) from the wall; times `m/ρ0`
    /// it is `Z_ν` of the paper's eq. 25. Built like [`Self::density`] with `∇²W` in place of `W`
    /// (and, for the continuous method, the same number density `S` and offset `δ`).
    #[must_use]
    pub fn viscosity(&self, distance: f64) -> f64 {
        let kernel = self.viscosity_kernel;
        self.wall_sum(&|u| kernel.laplacian_f64(u), distance.max(0.0))
    }

    /// `d/dd` of [`Self::viscosity`], 1/m⁶.
    #[must_use]
    pub fn viscosity_slope(&self, distance: f64) -> f64 {
        let kernel = self.viscosity_kernel;
        self.wall_slope(&|u| kernel.laplacian_f64(u), distance.max(0.0))
    }

    /// The wall's pressure-gradient weight `G(d)` (1/m⁴, per unit mass) for a particle at
    /// `distance` `d` (m) from the wall: `Σ_k ∇W(x_i − x_k) = −G(d) n` over the virtual wall
    /// particles, with `W` = `gradient_kernel` (the pressure kernel, spiky in the paper, eq. 19)
    /// and `n` the wall normal pointing into the fluid. By symmetry the lateral part vanishes;
    /// `G ≥ 0` for a non-negative kernel (every virtual particle lies behind the particle).
    /// `d < 0` clamps to 0.
    ///
    /// It serves the pressure force of eq. 11 with the wall's particles taking the fluid
    /// particle's own pressure and density (`p_k = p_i`, `ρ_k = ρ_i`; mirrored pressure, as for
    /// the boundary particles of Akinci et al. 2012): `f_i^{p,wall} = m (p_i/ρ_i) G(d_i) n_i`
    /// per unit volume. The paper (§4.3) instead pushes particles back with eq. 26; this weight
    /// is the extension that makes a fluid at uniform pressure next to a wall feel no net force.
    ///
    /// `G(d) = −dZ/dd` for the wall sum `Z(d) = Σ_k W(r_ik)` of the same kernel (moving the
    /// particle along `n` moves it away from every virtual particle, so `∇_i Z = Z'(d) n`),
    /// built on the geometry of [`Self::density`] (same spacing, method, `S` and `δ`):
    /// - [`WeightMethod::Lattice`]: `(1/Δx²) Σ_{n≥0} 2π z_n W(z_n)`, `z_n = d + (n + ½)Δx`
    ///   (the plane integral of the normal component of `∇W` at depth `z` is `−2π z W(z)`,
    ///   since `W(r_e) = 0`).
    /// - [`WeightMethod::Continuous`]: `S · P(d + δ)` with `P(z) = 2π ∫_{|z|}^{r_e} u W(u) du`,
    ///   `S` and `δ` the interior sum and offset of the density weight (calibrated with the
    ///   density kernel, not with `gradient_kernel`).
    ///
    /// `gradient_kernel` should share the support radius of the functions
    /// ([`crate::WallWeightTable::build_with_gradient`] checks it); the sums here use its own
    /// support radius, so the value is right for any radius.
    #[must_use]
    pub fn pressure_gradient<KG: Kernel>(&self, gradient_kernel: &KG, distance: f64) -> f64 {
        let kernel = *gradient_kernel;
        if self.method == WeightMethod::AlignedLattice {
            // −dZ/dd = −Σ W′(r) ∂r/∂d with ∂r/∂d = z/r (z ≥ Δx/2 > 0, so r > 0).
            return 0.0
                - self.aligned_sum(kernel.support_radius_f64(), distance.max(0.0), |r, z, _| {
                    kernel.derivative_f64(r) * z / r
                });
        }
        // `0 − slope`, not `−slope`: +0 (not −0) where no virtual particle is in reach.
        0.0 - self.wall_slope_within(
            &|u| kernel.value_f64(u),
            kernel.support_radius_f64(),
            distance.max(0.0),
        )
    }

    /// `d/dd` of [`Self::pressure_gradient`], 1/m⁵ (analytic; used for the table's Hermite
    /// slopes): lattice `(1/Δx²) Σ_n 2π (W(z_n) + z_n W'(z_n))`, continuous
    /// `−S · 2π (d + δ) W(|d + δ|)`.
    #[must_use]
    pub fn pressure_gradient_slope<KG: Kernel>(&self, gradient_kernel: &KG, distance: f64) -> f64 {
        let kernel = *gradient_kernel;
        let support_radius = kernel.support_radius_f64();
        let d = distance.max(0.0);
        match self.method {
            WeightMethod::Lattice => {
                let sum: f64 = self
                    .lattice_layers(d, support_radius)
                    .map(|z| 2.0 * PI * (kernel.value_f64(z) + z * kernel.derivative_f64(z)))
                    .sum();
                sum / (self.spacing * self.spacing)
            }
            WeightMethod::AlignedLattice => {
                self.aligned_slope(d, |x| self.pressure_gradient(gradient_kernel, x))
            }
            WeightMethod::Continuous => {
                let z = d + self.continuous_wall_offset;
                if z.abs() >= support_radius {
                    0.0
                } else {
                    -self.interior_density_sum * 2.0 * PI * z * kernel.value_f64(z.abs())
                }
            }
        }
    }

    /// The wall's second gradient moments `(α(d), β(d))` (1/m³ each, per unit mass, both ≥ 0 for
    /// a non-negative kernel) for a particle at `distance` `d` (m) from the wall: over the virtual
    /// wall particles `k`,
    /// `T(d) = Σ_k (x_k − x_i) ⊗ ∇W(x_i − x_k) = α(d) n⊗n + β(d) (I − n⊗n)`,
    /// with `W` = `gradient_kernel` (the pressure kernel, spiky in the solver) and `n` the wall
    /// normal into the fluid. `d < 0` clamps to 0.
    ///
    /// They serve a hydrostatic wall pressure (Adami, Hu & Adams 2012, eq. 27 with a flat
    /// wall): with `p_k = p_i + ρ_i g·(x_k − x_i)` the wall's pressure sum picks up
    /// `Σ_k ρ_i (g·(x_k − x_i)) ∇W(x_i − x_k) = ρ_i Tᵀ g = ρ_i (α (g·n) n + β g_t)`, `g_t` the
    /// part of `g` along the wall. On the full rest lattice the same tensor is `F I` with
    /// `F` = [`interior_gradient_moment`], so fluid part + `T` = `F I` for an aligned wall.
    ///
    /// With a plane of virtual particles at depth `z` behind the particle (`u² = ρ² + z²`,
    /// `W(r_e) = 0`): the normal part is `∫ dA (−z) W′(u) z/u = −2π z² ∫_z^{r_e} W′ du =
    /// 2π z² W(z)`; one tangential direction is `∫ dA (−½ ρ² W′(u)/u) = −π ∫_z^{r_e} (u² − z²)
    /// W′(u) du = 2π ∫_z^{r_e} u W(u) du = P(z)` (by parts), the plane integral of the density
    /// weight. Hence, on the geometry of [`Self::density`] (same spacing, method, `S`, `δ`):
    /// - [`WeightMethod::Lattice`]: `α = (1/Δx²) Σ_n 2π z_n² W(z_n)`,
    ///   `β = (1/Δx²) Σ_n P(z_n)`, `z_n = d + (n + ½)Δx` (the lateral average of the lattice).
    /// - [`WeightMethod::Continuous`]: `α = S ∫_{d+δ}^{r_e} 2π z² W(|z|) dz`,
    ///   `β = S ∫_{d+δ}^{r_e} P(|z|) dz = S · H_W(d + δ)` ([`half_space_integral`] of `W`),
    ///   `S`, `δ` the density weight's.
    #[must_use]
    pub fn gradient_moments<KG: Kernel>(&self, gradient_kernel: &KG, distance: f64) -> (f64, f64) {
        let kernel = *gradient_kernel;
        let support_radius = kernel.support_radius_f64();
        let w = |u: f64| kernel.value_f64(u);
        let d = distance.max(0.0);
        match self.method {
            WeightMethod::Lattice => {
                let normal: f64 = self
                    .lattice_layers(d, support_radius)
                    .map(|z| 2.0 * PI * z * z * w(z))
                    .sum();
                (
                    normal / (self.spacing * self.spacing),
                    self.wall_sum_within(&w, support_radius, d),
                )
            }
            WeightMethod::AlignedLattice => {
                // (x_k − x_i) ⊗ ∇W(x_i − x_k) = −W′(r)/r (x_i − x_k) ⊗ (x_i − x_k); the
                // lattice's mirror symmetries leave the diagonal, the same along both lateral
                // axes (`lateral2` is one axis' offset squared).
                let normal = -self.aligned_sum(support_radius, d, |r, z, _| {
                    kernel.derivative_f64(r) * z * z / r
                });
                let tangential = -self.aligned_sum(support_radius, d, |r, _, lateral2| {
                    kernel.derivative_f64(r) * lateral2 / r
                });
                (normal, tangential)
            }
            WeightMethod::Continuous => {
                let z = d + self.continuous_wall_offset;
                (
                    self.interior_density_sum * normal_moment_half_space_of(&w, support_radius, z),
                    self.wall_sum_within(&w, support_radius, d),
                )
            }
        }
    }

    /// `d/dd` of [`Self::gradient_moments`], `(α′, β′)` in 1/m⁴ (analytic; used for the table's
    /// Hermite slopes): lattice `α′ = (1/Δx²) Σ_n 2π (2 z_n W(z_n) + z_n² W′(z_n))`,
    /// `β′ = −(1/Δx²) Σ_n 2π z_n W(z_n) = −G(d)` ([`Self::pressure_gradient`]); continuous
    /// `α′ = −S 2π z² W(|z|)`, `β′ = −S P(|z|)` at `z = d + δ`.
    #[must_use]
    pub fn gradient_moments_slope<KG: Kernel>(
        &self,
        gradient_kernel: &KG,
        distance: f64,
    ) -> (f64, f64) {
        let kernel = *gradient_kernel;
        let support_radius = kernel.support_radius_f64();
        let w = |u: f64| kernel.value_f64(u);
        let d = distance.max(0.0);
        match self.method {
            WeightMethod::Lattice => {
                let normal: f64 = self
                    .lattice_layers(d, support_radius)
                    .map(|z| 2.0 * PI * (2.0 * z * w(z) + z * z * kernel.derivative_f64(z)))
                    .sum();
                (
                    normal / (self.spacing * self.spacing),
                    self.wall_slope_within(&w, support_radius, d),
                )
            }
            WeightMethod::AlignedLattice => (
                self.aligned_slope(d, |x| self.gradient_moments(gradient_kernel, x).0),
                self.aligned_slope(d, |x| self.gradient_moments(gradient_kernel, x).1),
            ),
            WeightMethod::Continuous => {
                let z = d + self.continuous_wall_offset;
                if z.abs() >= support_radius {
                    return (0.0, 0.0);
                }
                let s = self.interior_density_sum;
                (
                    -s * 2.0 * PI * z * z * w(z.abs()),
                    s * half_space_slope_of(&w, support_radius, z),
                )
            }
        }
    }

    /// Monaghan's artificial viscosity (Monaghan 1992) against the virtual wall particles of a
    /// wall at rest, per unit mass and unit speed: for a particle at `distance` `d` (m) moving
    /// in the direction `v̂` with `v̂ · n = cos_approach` (`n` the wall normal into the fluid;
    /// −1 straight at the wall, +1 straight away),
    /// `A(d, v̂) = Σ_k ∇W(x_ik) (v̂ · x_ik) / (|x_ik|² + ε)` over the virtual particles `k` that
    /// the particle approaches (`v̂ · x_ik < 0`, Monaghan's switch), `x_ik = x_i − x_k`,
    /// `W` = `gradient_kernel`, `ε` = `softening` (m²). Returns `(normal, tangential)`: the
    /// components of `A` along `n` and along the wall-parallel part of `v̂` (1/m⁵ each; by
    /// symmetry `A` has no other). With the fluid pass's `Π`, the wall's acceleration is
    /// `a_i = (m α c h / ρ_i) |v_i| A`: the normal part ≥ 0 pushes off the wall (it brakes an
    /// approach, and lifts a particle sliding along the wall, whose switch keeps only the
    /// virtual particles ahead of it), the tangential part ≤ 0 drags. `cos_approach` is
    /// clamped to `[−1, 1]`, `d < 0` to 0.
    ///
    /// Plane by plane (a plane of virtual particles at signed depth `z` behind the particle,
    /// polar coordinates `(ρ, ψ)` in it, `ψ` from the direction of `v̂`'s wall-parallel part,
    /// `s = sin θ`, `c = cos θ`): the switch keeps the arc `cos ψ < q = −z c / (ρ s)`, whose
    /// integrals `I₀ = ∫ dψ`, `I₁ = ∫ cos ψ dψ`, `I₂ = ∫ cos² ψ dψ` are closed-form
    /// (`2(π − ψ₀)`, `−2 sin ψ₀`, `π − ψ₀ − sin ψ₀ cos ψ₀` with `ψ₀ = arccos q`); then, with
    /// `u² = ρ² + z²`,
    /// `A_n = ∫ W′(u)/(u² + ε) z (ρ s I₁ + z c I₀) du`, `A_t = ∫ W′(u)/(u² + ε) ρ (ρ s I₂ + z c I₁) du`
    /// over `|z| < u < r_e` (split where the arc closes), by the crate's Gauss–Legendre rule.
    /// Layers combine as in [`Self::density`]: the lattice's planes at `z_n = d + (n + ½)Δx`
    /// with `1/Δx²` each, or `S ∫_{d+δ}^{r_e} dz` for the continuum.
    #[must_use]
    pub fn artificial_viscosity<KG: Kernel>(
        &self,
        gradient_kernel: &KG,
        softening: f64,
        distance: f64,
        cos_approach: f64,
    ) -> (f64, f64) {
        let kernel = *gradient_kernel;
        let support_radius = kernel.support_radius_f64();
        let c = cos_approach.clamp(-1.0, 1.0);
        let s = (1.0 - c * c).max(0.0).sqrt();
        let plane = |z: f64| approach_plane(&kernel, softening, z, c, s);
        let d = distance.max(0.0);
        match self.method {
            // The aligned lattice keeps the offset average here (see `WeightMethod`).
            WeightMethod::Lattice | WeightMethod::AlignedLattice => {
                let (mut normal, mut tangential) = (0.0, 0.0);
                for z in self.lattice_layers(d, support_radius) {
                    let (n, t) = plane(z);
                    normal += n;
                    tangential += t;
                }
                let per_area = 1.0 / (self.spacing * self.spacing);
                (normal * per_area, tangential * per_area)
            }
            WeightMethod::Continuous => {
                let start = d + self.continuous_wall_offset;
                if start >= support_radius {
                    return (0.0, 0.0);
                }
                // Depths below −r_e are out of reach too; |z| < r_e is integrated in two
                // halves so that panels stay aligned with the kernel's pieces in |z|.
                let lo = start.max(-support_radius);
                let mut normal = 0.0;
                let mut tangential = 0.0;
                if lo < 0.0 {
                    normal += integrate(0.0, -lo, support_radius, |z| plane(-z).0);
                    tangential += integrate(0.0, -lo, support_radius, |z| plane(-z).1);
                }
                let from = lo.max(0.0);
                normal += integrate(from, support_radius, support_radius, |z| plane(z).0);
                tangential += integrate(from, support_radius, support_radius, |z| plane(z).1);
                let density = self.interior_density_sum;
                (normal * density, tangential * density)
            }
        }
    }

    /// The depths `z_n = d + (n + ½)Δx < support_radius` of the virtual lattice's layers behind
    /// a particle at distance `d` from the wall.
    fn lattice_layers(&self, d: f64, support_radius: f64) -> impl Iterator<Item = f64> + '_ {
        (0..)
            .map(move |k| d + self.spacing * (f64::from(k) + 0.5))
            .take_while(move |&z| z < support_radius)
    }

    /// `Σ g(r, z, a²Δx²)` over the aligned virtual lattice behind a particle at distance `d`:
    /// the points at lateral offsets `(aΔx, bΔx)` and depths `z = d + (n + ½)Δx`, with
    /// `r = √((a² + b²)Δx² + z²) < support_radius` ([`WeightMethod::AlignedLattice`]).
    fn aligned_sum(&self, support_radius: f64, d: f64, g: impl Fn(f64, f64, f64) -> f64) -> f64 {
        lattice_points_sum(g, support_radius, self.spacing, d, [0.0; 2])
    }

    /// `d/dd` of an aligned-lattice function `f` at `d ≥ 0` (for the table's Hermite slopes):
    /// a central difference over ±10⁻⁶ r_e, second-order one-sided within that of `d = 0`
    /// (the functions are defined for `d ≥ 0`). Rounding leaves ~10⁻¹⁰ of `f/r_e`; a lattice
    /// point crossing the support radius within the stencil (a kink of `f′`) is averaged over.
    fn aligned_slope(&self, d: f64, f: impl Fn(f64) -> f64) -> f64 {
        central_slope(1e-6 * self.support_radius, d, f)
    }

    fn wall_sum(&self, f: &impl Fn(f64) -> f64, d: f64) -> f64 {
        self.wall_sum_within(f, self.support_radius, d)
    }

    /// [`Self::wall_sum`] for a function `f` that vanishes at and beyond `support_radius`.
    fn wall_sum_within(&self, f: &impl Fn(f64) -> f64, support_radius: f64, d: f64) -> f64 {
        match self.method {
            WeightMethod::AlignedLattice => self.aligned_sum(support_radius, d, |r, _, _| f(r)),
            WeightMethod::Lattice => {
                let sum: f64 = self
                    .lattice_layers(d, support_radius)
                    .map(|z| plane_integral(f, support_radius, z))
                    .sum();
                sum / (self.spacing * self.spacing)
            }
            WeightMethod::Continuous => {
                self.interior_density_sum
                    * half_space_integral_of(f, support_radius, d + self.continuous_wall_offset)
            }
        }
    }

    fn wall_slope(&self, f: &impl Fn(f64) -> f64, d: f64) -> f64 {
        self.wall_slope_within(f, self.support_radius, d)
    }

    /// [`Self::wall_slope`] for a function `f` that vanishes at and beyond `support_radius`.
    fn wall_slope_within(&self, f: &impl Fn(f64) -> f64, support_radius: f64, d: f64) -> f64 {
        match self.method {
            WeightMethod::AlignedLattice => {
                self.aligned_slope(d, |x| self.wall_sum_within(f, support_radius, x))
            }
            WeightMethod::Lattice => {
                // d/dz P(z) = −2π z f(z).
                let sum: f64 = self
                    .lattice_layers(d, support_radius)
                    .map(|z| -2.0 * PI * z * f(z))
                    .sum();
                sum / (self.spacing * self.spacing)
            }
            WeightMethod::Continuous => {
                self.interior_density_sum
                    * half_space_slope_of(f, support_radius, d + self.continuous_wall_offset)
            }
        }
    }

    /// `d_rest` of eq. 26 (m): `Δx/2`, where the first layer of the rest lattice sits.
    #[must_use]
    pub fn rest_distance(&self) -> f64 {
        0.5 * self.spacing
    }

    /// The kernels' support radius `r_e`, m.
    #[must_use]
    pub fn support_radius(&self) -> f64 {
        self.support_radius
    }

    /// The fluid particle spacing Δx, m.
    #[must_use]
    pub fn spacing(&self) -> f64 {
        self.spacing
    }

    /// How the wall is summed.
    #[must_use]
    pub fn method(&self) -> WeightMethod {
        self.method
    }

    /// `S = Σ_j W` over the full rest lattice (1/m³), see [`interior_density_sum`].
    #[must_use]
    pub fn interior_density_sum(&self) -> f64 {
        self.interior_density_sum
    }

    /// For [`WeightMethod::Continuous`]: how far behind the wall surface (m) the continuum of wall
    /// material starts, δ, calibrated so that the first layer of a fluid lattice at rest gets the
    /// interior density exactly. Without it (δ = 0) that layer's density is 2–5 % high at
    /// `r_e/Δx = 2` (the continuum is not the lattice's layer-by-layer midpoint sum); δ is a small
    /// fraction of Δx that shrinks as `r_e/Δx` grows. 0 for [`WeightMethod::Lattice`].
    #[must_use]
    pub fn continuous_wall_offset(&self) -> f64 {
        self.continuous_wall_offset
    }
}

/// `∫ f(√(ρ² + z²)) dz` over a whole line at distance `rho ≥ 0` from the origin (1/m² for a
/// kernel): a lattice column's sum along the line averaged over its offset, times Δx.
pub(crate) fn line_integral_of(f: &impl Fn(f64) -> f64, support_radius: f64, rho: f64) -> f64 {
    if rho >= support_radius {
        return 0.0;
    }
    let top = (support_radius * support_radius - rho * rho).sqrt();
    2.0 * integrate(0.0, top, support_radius, |z| f((rho * rho + z * z).sqrt()))
}

/// The angle (rad) of the circle of radius `rho > 0` about the origin that lies in the quarter
/// plane `{a > lo_a, b > lo_b}` (either bound of any sign).
fn quarter_plane_arc(rho: f64, lo_a: f64, lo_b: f64) -> f64 {
    // {cos θ > lo/ρ} is the arc of half-width acos(lo/ρ) about its axis; the two axes are π/2
    // apart. The arcs' overlap, counted over the shifts of one by 2π (each arc is at most 2π
    // long, so no part is counted twice).
    let half = |lo: f64| (lo / rho).clamp(-1.0, 1.0).acos();
    let (ha, hb) = (half(lo_a), half(lo_b));
    [-2.0 * PI, 0.0, 2.0 * PI]
        .iter()
        .map(|shift| {
            let (b0, b1) = (0.5 * PI - hb + shift, 0.5 * PI + hb + shift);
            (ha.min(b1) - (-ha).max(b0)).max(0.0)
        })
        .sum()
}

impl<KD: Kernel, KV: Kernel> WallWeightFunctions<KD, KV> {
    /// The correction (1/m³) to add to the covered-share density weight of two orthogonal flat
    /// walls, `S (1 − (1 − w₁/S)(1 − w₂/S)) = w₁ + w₂ − w₁ w₂/S`, for a particle at distances
    /// `d1`, `d2` (m) from them, so that the sum becomes the wall weight of the union of the two
    /// half-spaces, `w₁ + w₂ − O`: `C = w₁ w₂/S − O(d₁, d₂)`, where `O` is the sum over the
    /// virtual particles behind both walls (counted twice by `w₁ + w₂`). The product `w₁ w₂/S`
    /// is `O` exactly only for a separable kernel; for the radial kernels of SPH it is not, and
    /// at the rest lattice's edge sites (Δx/2 from both walls) the covered share leaves the
    /// density short by a few tenths of a percent — as much as the hydrostatic compression of
    /// c = 10 v_max allows, so that edge particles lose their pressure.
    ///
    /// `O` is built like the density weight ([`Self::density`]): for [`WeightMethod::Lattice`]
    /// the virtual lattice's columns along the edge at `(d₁ + (i + ½)Δx, d₂ + (j + ½)Δx)`, each
    /// averaged over its offset along the edge (`(1/Δx) ∫ W dz`); for
    /// [`WeightMethod::Continuous`] `S ∫ W dV` over the quarter-space that starts δ behind both
    /// surfaces (the line integrals, then the circle of each radius within the quarter plane).
    /// Symmetric in `d1`, `d2`; 0 when either is at least `r_e`; negative distances clamp to 0.
    /// Evaluated by nested quadrature; [`crate::EdgeCorrections::edge`]
    /// tabulates it.
    #[must_use]
    pub fn edge_density_correction(&self, d1: f64, d2: f64) -> f64 {
        self.edge_density_correction_with(&|rho| self.density_line_integral(rho), d1, d2)
    }

    /// The correction (1/m³) that completes [`Self::edge_density_correction`] at a corner of
    /// three mutually orthogonal flat walls, at distances `d1`, `d2`, `d3` (m): the covered share
    /// `S (1 − Π_k (1 − w_k/S))` counts the region behind all three walls as
    /// `w₁ w₂ w₃/S²`, the union as `O₁₂₃`, so with the three edge corrections added the
    /// union's weight needs `T = O₁₂₃ − w₁ w₂ w₃/S²` more. `O₁₂₃`: for
    /// [`WeightMethod::Lattice`] the virtual lattice's points at
    /// `(d₁ + (i + ½)Δx, d₂ + (j + ½)Δx, d₃ + (k + ½)Δx)` (three walls fix the lattice: nothing is
    /// left to average over); for [`WeightMethod::Continuous`] `S ∫ W dV` over the octant that
    /// starts δ behind the three surfaces (product Gauss–Legendre). Symmetric; 0 when any
    /// distance is at least `r_e`; negative distances clamp to 0.
    #[must_use]
    pub fn corner_density_correction(&self, d1: f64, d2: f64, d3: f64) -> f64 {
        let (d1, d2, d3) = (d1.max(0.0), d2.max(0.0), d3.max(0.0));
        let support_radius = self.support_radius;
        if d1 >= support_radius || d2 >= support_radius || d3 >= support_radius {
            return 0.0;
        }
        let s = self.interior_density_sum;
        let product = self.density(d1) * self.density(d2) * self.density(d3) / (s * s);
        let kernel = self.density_kernel;
        self.corner_overlap_with(&|u| kernel.value_f64(u), support_radius, d1, d2, d3) - product
    }

    /// `O₁₂₃` of [`Self::corner_density_correction`] for the function `w` of the distance
    /// (a kernel's value, vanishing from `support_radius` on), `d`s clamped and within reach.
    fn corner_overlap_with(
        &self,
        w: &impl Fn(f64) -> f64,
        support_radius: f64,
        d1: f64,
        d2: f64,
        d3: f64,
    ) -> f64 {
        let w3 = |a: f64, b: f64, c: f64| w((a * a + b * b + c * c).sqrt());
        match self.method {
            WeightMethod::Lattice | WeightMethod::AlignedLattice => {
                let mut sum = 0.0;
                for a in self.lattice_layers(d1, support_radius) {
                    for b in self.lattice_layers(d2, support_radius) {
                        for c in self.lattice_layers(d3, support_radius) {
                            sum += w3(a, b, c);
                        }
                    }
                }
                sum
            }
            WeightMethod::Continuous => {
                let delta = self.continuous_wall_offset;
                let lo = |d: f64| (d + delta).max(-support_radius);
                let (la, lb, lc) = (lo(d1), lo(d2), lo(d3));
                // The integrand is smooth inside the ball and vanishes with the kernel's
                // derivatives at its surface: 4 panels of 8 nodes per axis reach ~1e-7 of S.
                let panels = 4;
                self.interior_density_sum
                    * integrate_panels(la, support_radius, panels, |a| {
                        integrate_panels(lb, support_radius, panels, |b| {
                            integrate_panels(lc, support_radius, panels, |c| w3(a, b, c))
                        })
                    })
            }
        }
    }

    /// `∫ W(√(ρ² + z²)) dz` of the density kernel over a whole line at distance `rho` (1/m²).
    pub(crate) fn density_line_integral(&self, rho: f64) -> f64 {
        let kernel = self.density_kernel;
        line_integral_of(&|u| kernel.value_f64(u), self.support_radius, rho)
    }

    /// [`Self::edge_density_correction`] with the line integral of the density kernel given
    /// (`line(ρ) = ∫ W(√(ρ² + z²)) dz`, e.g. interpolated from a fine table).
    pub(crate) fn edge_density_correction_with(
        &self,
        line: &impl Fn(f64) -> f64,
        d1: f64,
        d2: f64,
    ) -> f64 {
        let (d1, d2) = (d1.max(0.0), d2.max(0.0));
        let support_radius = self.support_radius;
        if d1 >= support_radius || d2 >= support_radius {
            return 0.0;
        }
        let product = self.density(d1) * self.density(d2) / self.interior_density_sum;
        let kernel = self.density_kernel;
        product - self.edge_overlap_with(&|u| kernel.value_f64(u), line, support_radius, d1, d2)
    }

    /// `O₁₂` of [`Self::edge_density_correction`] for the function `w` of the distance (a
    /// kernel's value, vanishing from `support_radius` on) whose line integral is `line`,
    /// `d`s clamped and within reach.
    fn edge_overlap_with(
        &self,
        w: &impl Fn(f64) -> f64,
        line: &impl Fn(f64) -> f64,
        support_radius: f64,
        d1: f64,
        d2: f64,
    ) -> f64 {
        match self.method {
            WeightMethod::Lattice => {
                let mut sum = 0.0;
                for a in self.lattice_layers(d1, support_radius) {
                    for b in self.lattice_layers(d2, support_radius) {
                        sum += line((a * a + b * b).sqrt());
                    }
                }
                sum / self.spacing
            }
            WeightMethod::AlignedLattice => {
                // The columns along the edge, summed point by point (aligned: a point in
                // line with the particle).
                let n = (support_radius / self.spacing).ceil() as i64;
                let mut sum = 0.0;
                for a in self.lattice_layers(d1, support_radius) {
                    for b in self.lattice_layers(d2, support_radius) {
                        for c in -n..=n {
                            let r2 = a * a + b * b + (c as f64 * self.spacing).powi(2);
                            if r2 < support_radius * support_radius {
                                sum += w(r2.sqrt());
                            }
                        }
                    }
                }
                sum
            }
            WeightMethod::Continuous => {
                let (lo_a, lo_b) = (
                    d1 + self.continuous_wall_offset,
                    d2 + self.continuous_wall_offset,
                );
                // The arc's length has kinks where the circle meets a bound or the corner:
                // integrate piecewise between them.
                let mut breaks = [
                    0.0,
                    lo_a.abs(),
                    lo_b.abs(),
                    lo_a.hypot(lo_b),
                    support_radius,
                ];
                breaks.sort_by(f64::total_cmp);
                let mut sum = 0.0;
                for w in breaks.windows(2) {
                    let (lo, hi) = (w[0].min(support_radius), w[1].min(support_radius));
                    sum += integrate(lo, hi, support_radius, |rho| {
                        line(rho) * rho * quarter_plane_arc(rho, lo_a, lo_b)
                    });
                }
                sum * self.interior_density_sum
            }
        }
    }

    /// The pressure-gradient counterpart of [`Self::edge_density_correction`] (1/m⁴): the
    /// virtual particles behind both of two orthogonal flat walls at distances `d1`, `d2` (m)
    /// enter the two walls' gradient weights `G₁ n₁ + G₂ n₂` twice; the union's
    /// `Σ_k ∇W(x_i − x_k)` is `−(G₁ n₁ + G₂ n₂) − ∇O`, with
    /// `∇O = (∂O/∂d₁) n₁ + (∂O/∂d₂) n₂` the gradient of their overlap `O(d₁, d₂)` for the
    /// gradient kernel (`n` the walls' normals into the fluid, along which the distances grow).
    /// Returns `∂O/∂d₁ ≤ 0`; `∂O/∂d₂` is this with the arguments swapped. The overlap is built
    /// like the density's (same method, `S`, `δ`) and differentiated by a central difference
    /// over ±10⁻⁴ r_e (one-sided within that of 0). 0 when either distance is at least `r_e`;
    /// negative distances clamp to 0.
    #[must_use]
    pub fn edge_gradient_correction<KG: Kernel>(
        &self,
        gradient_kernel: &KG,
        d1: f64,
        d2: f64,
    ) -> f64 {
        let kernel = *gradient_kernel;
        let support_radius = kernel.support_radius_f64();
        let line = |rho: f64| line_integral_of(&|u| kernel.value_f64(u), support_radius, rho);
        self.edge_gradient_correction_with(gradient_kernel, &line, d1, d2)
    }

    /// [`Self::edge_gradient_correction`] with the gradient kernel's line integral given.
    pub(crate) fn edge_gradient_correction_with<KG: Kernel>(
        &self,
        gradient_kernel: &KG,
        line: &impl Fn(f64) -> f64,
        d1: f64,
        d2: f64,
    ) -> f64 {
        let (d1, d2) = (d1.max(0.0), d2.max(0.0));
        let support_radius = gradient_kernel.support_radius_f64();
        if d1 >= support_radius || d2 >= support_radius {
            return 0.0;
        }
        let kernel = *gradient_kernel;
        let overlap =
            |a: f64| self.edge_overlap_with(&|u| kernel.value_f64(u), line, support_radius, a, d2);
        overlap_slope(support_radius, d1, overlap)
    }

    /// The pressure-gradient counterpart of [`Self::corner_density_correction`] (1/m⁴): with
    /// the three edges' [`Self::edge_gradient_correction`]s the union of three mutually
    /// orthogonal walls' `Σ_k ∇W` is `−Σ G_k n_k − Σ_edges ∇O_ab + ∇O₁₂₃` (inclusion–exclusion),
    /// `O₁₂₃` the region behind all three. Returns `∂O₁₂₃/∂d₁ ≤ 0` (permute the arguments for
    /// the others). 0 when any distance is at least `r_e`; negative distances clamp to 0.
    #[must_use]
    pub fn corner_gradient_correction<KG: Kernel>(
        &self,
        gradient_kernel: &KG,
        d1: f64,
        d2: f64,
        d3: f64,
    ) -> f64 {
        let (d1, d2, d3) = (d1.max(0.0), d2.max(0.0), d3.max(0.0));
        let support_radius = gradient_kernel.support_radius_f64();
        if d1 >= support_radius || d2 >= support_radius || d3 >= support_radius {
            return 0.0;
        }
        let kernel = *gradient_kernel;
        let overlap =
            |a: f64| self.corner_overlap_with(&|u| kernel.value_f64(u), support_radius, a, d2, d3);
        overlap_slope(support_radius, d1, overlap)
    }
}

/// `d/dd` of an overlap `f` at `d ≥ 0`: a central difference over ±10⁻⁴ `support_radius`,
/// second-order one-sided within that of 0 (the overlaps are defined for `d ≥ 0`). Truncation
/// ~10⁻⁸ of `f/r_e`; the quadratures' rounding (~10⁻⁹ of S for the continuum) is amplified
/// 10⁴ times, still below the tables' interpolation error.
fn overlap_slope(support_radius: f64, d: f64, f: impl Fn(f64) -> f64) -> f64 {
    central_slope(1e-4 * support_radius, d, f)
}

/// One plane of [`WallWeightFunctions::artificial_viscosity`] at signed depth `z` behind the
/// particle (per unit areal density): `(A_n, A_t)` for the direction `(s, c)`.
fn approach_plane<K: Kernel>(kernel: &K, softening: f64, z: f64, c: f64, s: f64) -> (f64, f64) {
    let support_radius = kernel.support_radius_f64();
    let depth = z.abs();
    if depth >= support_radius {
        return (0.0, 0.0);
    }
    // The arc integrals (I₀, I₁, I₂) of the switch at lateral radius ρ.
    let arcs = |rho: f64| -> (f64, f64, f64) {
        let closing = -z * c;
        let ring = rho * s;
        if closing >= ring {
            return if closing > 0.0 {
                (2.0 * PI, 0.0, PI)
            } else {
                (0.0, 0.0, 0.0)
            };
        }
        if closing <= -ring {
            return (0.0, 0.0, 0.0);
        }
        let q = closing / ring;
        let psi0 = q.acos();
        let (sin0, cos0) = psi0.sin_cos();
        (2.0 * (PI - psi0), -2.0 * sin0, PI - psi0 - sin0 * cos0)
    };
    let integrand = |u: f64| -> (f64, f64) {
        let rho = (u * u - z * z).max(0.0).sqrt();
        let (i0, i1, i2) = arcs(rho);
        let radial = kernel.derivative_f64(u) / (u * u + softening);
        (
            radial * z * (rho * s * i1 + z * c * i0),
            radial * rho * (rho * s * i2 + z * c * i1),
        )
    };
    // The arc opens or closes where |z c| = ρ s: split the integral there.
    let split = if s > 0.0 {
        let rho = (z * c).abs() / s;
        (rho * rho + z * z).sqrt().clamp(depth, support_radius)
    } else {
        depth
    };
    let mut normal = 0.0;
    let mut tangential = 0.0;
    for (a, b) in [(depth, split), (split, support_radius)] {
        normal += integrate(a, b, support_radius, |u| integrand(u).0);
        tangential += integrate(a, b, support_radius, |u| integrand(u).1);
    }
    (normal, tangential)
}
