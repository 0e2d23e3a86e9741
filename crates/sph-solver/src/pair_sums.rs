//! The fluid passes' neighbour sums for one particle: the density sum (eqs. 5, 18) and the
//! pressure / viscosity sums of the force pass (Monaghan's symmetric pressure, eq. 17, Monaghan's
//! artificial viscosity). Each has a scalar form and, on x86-64 CPUs with AVX2 and FMA (detected
//! at run time, [`PairSums::detect`]), a form that takes eight neighbours at a time (compiled
//! twice: with AVX-512F/VL, where present, for its 32 registers). Both forms
//! evaluate the same formulas; they differ only in rounding (fused multiply-adds, summation
//! order), which the tests bound.
//!
//! Both are branch-free: pairs in the lists' skin (r ≥ r_e) add exactly 0. A chunk's unused
//! lanes are filled with the particle itself, which adds 0 to the force sums (r = 0) and is
//! masked out of the density sum.
//!
//! The rows come as [`CheckedRow`]s, whose indices are known to be below a bound (the lists'
//! particle count, guaranteed by sph-grid): the eight-lane forms check the bound against the
//! records once per row and then read the neighbours' records without a bounds check each, and
//! read a full chunk's eight indices without a per-lane end-of-row test (measured on a 22 k
//! jittered lattice, one thread, against checking each read: density sum 34 ns per particle
//! against 45, force sums 68 ns against 73; the peer scene's step 2.1 ms against 2.4–2.5 on 2
//! threads), the same results bit for bit.

use glam::{Vec3, Vec4};
use sph_grid::{NeighborLists, NeighborRow};

/// A row of neighbour indices as the lists store it: `u32` indices, or `u16` offsets from a
/// base (the pair sums are compiled once for each).
trait IndexRow: Copy {
    fn len(self) -> usize;
    /// The `k`-th index (`k < len()`).
    fn at(self, k: usize) -> u32;
    /// The `k`-th index without checking `k`.
    ///
    /// # Safety
    /// `k < len()`.
    unsafe fn at_unchecked(self, k: usize) -> u32;
}

impl IndexRow for &[u32] {
    #[inline]
    fn len(self) -> usize {
        <[u32]>::len(self)
    }
    #[inline]
    fn at(self, k: usize) -> u32 {
        self[k]
    }
    #[inline]
    unsafe fn at_unchecked(self, k: usize) -> u32 {
        // SAFETY: `k < len()` is required of the caller.
        unsafe { *self.get_unchecked(k) }
    }
}

impl IndexRow for (u32, &[u16]) {
    #[inline]
    fn len(self) -> usize {
        self.1.len()
    }
    #[inline]
    fn at(self, k: usize) -> u32 {
        self.0 + u32::from(self.1[k])
    }
    #[inline]
    unsafe fn at_unchecked(self, k: usize) -> u32 {
        // SAFETY: `k < len()` is required of the caller.
        self.0 + u32::from(unsafe { *self.1.get_unchecked(k) })
    }
}

/// A neighbour row whose indices are all below `bound`: what lets the eight-lane sums read the
/// records without a bounds check per neighbour (they check `bound ≤ records.len()` once per
/// row instead).
#[derive(Clone, Copy, Debug)]
pub(crate) struct CheckedRow<'a> {
    row: NeighborRow<'a>,
    bound: usize,
}

impl<'a> CheckedRow<'a> {
    /// Row `i` of `lists`: sph-grid guarantees that every index of a row is below
    /// `lists.len()` ([`NeighborLists`]), so nothing is checked here.
    ///
    /// # Panics
    /// If `i >= lists.len()`.
    #[inline]
    pub(crate) fn of(lists: &'a NeighborLists, i: usize) -> Self {
        Self {
            row: lists.neighbors(i),
            bound: lists.len(),
        }
    }

    /// Number of neighbours.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.row.len()
    }

    /// `row` once every index has been checked to be below `bound` (one pass over the row);
    /// `None` if one is not.
    #[cfg(test)]
    pub(crate) fn check(row: NeighborRow<'a>, bound: usize) -> Option<Self> {
        row.iter()
            .all(|j| (j as usize) < bound)
            .then_some(Self { row, bound })
    }
}

/// What the force pass reads of one neighbour, packed so that a neighbour costs one 32-byte
/// record (two aligned loads) instead of four scattered loads of the position, velocity,
/// density and pressure arrays. Rewritten every step before the force pass.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct NeighborRecord {
    /// x, y, z of the position (m) and p/ρ² (m⁵/(kg s²)), the pressure force's factor.
    pub(crate) position_term: Vec4,
    /// x, y, z of the velocity (m/s) and the density ρ (kg/m³).
    pub(crate) velocity_density: Vec4,
}

/// The constants of the force sums.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ForceConstants {
    /// 1/r_e, 1/m.
    pub(crate) inv_support: f32,
    /// Monaghan's α c h, m²/s (0 when unused).
    pub(crate) artificial_scale: f32,
    /// Monaghan's softening 0.01 h², m².
    pub(crate) softening: f32,
}

/// The two raw force sums of particle i (constant factors not applied):
/// `pressure` = Σ_j t² (x_i − x_j)/r (p_i/ρ_i² + p_j/ρ_j² + Π_ij) with t = max(1 − r/r_e, 0)
/// (∇W_spiky without W'(0)), `viscosity` = Σ_j t (v_j − v_i)/ρ_j (∇²W_visc without ∇²W(0)).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct ForceSums {
    pub(crate) pressure: Vec3,
    pub(crate) viscosity: Vec3,
}

/// The kernel-gradient sums of DFSPH's factor for one particle (constant factors not applied):
/// `gradient` = Σ_j t² (x_i − x_j)/r and `squared` = Σ_j t⁴ with t = max(1 − r/r_e, 0), i.e.
/// Σ_j ∇W_spiky and Σ_j |∇W_spiky|² without W'(0) and W'(0)², and Σ_j W_poly6 without W(0)
/// (the density sum of the same pairs: DFSPH's factors and densities in one pass).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct GradientSums {
    pub(crate) gradient: Vec3,
    pub(crate) squared: f32,
    pub(crate) density: f32,
}

/// The continuity density's raw sums of particle i (constant factors not applied), with
/// t = max(1 − r/r_e, 0), w = max(1 − r²/r_e², 0)³ and x_ij = x_i − x_j:
/// - `divergence` = Σ_j t² (v_i − v_j)·x_ij/r (the density's rate Σ_j m v_ij·∇W_spiky without
///   m W'(0));
/// - `diffusion` = Σ_j (ρ_j − ρ_i + s g·x_ij) t²/(r ρ_j) (δ-SPH's
///   Σ_j (ρ_j − ρ_i − ρ^H_ji) (x_ji·∇W_ij)/r² V_j without −m W'(0), s = ρ0/c² the
///   hydrostatic density per unit of g·x);
/// - `shepard_mass` = Σ_j w (ρ_j + s g·x_ij)/ρ_j and `shepard_volume` = Σ_j w/ρ_j, particle i
///   included (w = 1): Shepard's normalised density about hydrostatics is their ratio,
///   Σ_j V_j W_ij (ρ_j − ρ^H_j + ρ^H_i) / Σ_j V_j W_ij with the poly6 kernel (eq. 18).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct ContinuitySums {
    pub(crate) divergence: f32,
    pub(crate) diffusion: f32,
    pub(crate) shepard_mass: f32,
    pub(crate) shepard_volume: f32,
}

/// The constants of [`ContinuitySums`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct ContinuityConstants {
    /// 1/r_e, 1/m.
    pub(crate) inv_support: f32,
    /// 1/r_e², 1/m² (the poly6 weight of the Shepard sums).
    pub(crate) inv_support2: f32,
    /// s g with s = ρ0/c²: the gravity times ρ0/c², kg/m⁴. In the hydrostatic state
    /// ρ^H(x) = ρ0 + s g·x + const, so ρ^H_j − ρ^H_i = −s g·x_ij: the diffusion's difference
    /// ρ_j − ρ_i + s g·x_ij is 0 there (Fourtakas et al. 2019).
    pub(crate) hydrostatic: Vec3,
}

/// One pair sum for a row of either storage (`u32` indices or `u16` offsets, each a
/// monomorphised [`IndexRow`]) in the form this CPU runs: the function call `{ $simd }` of
/// [`x86_evex`] or [`x86`] (the eight-lane forms) when [`PairSums::detect`] saw their
/// features, `$scalar` elsewhere; `$row` names the row in both.
macro_rules! dispatch {
    ($sums:ident, $neighbors:expr, $row:ident => { $($simd:tt)+ }, $scalar:expr) => {
        match $neighbors.row {
            NeighborRow::Wide($row) => dispatch!(@form $sums, { $($simd)+ }, $scalar),
            NeighborRow::Narrow { base, offsets } => {
                let $row = (base, offsets);
                dispatch!(@form $sums, { $($simd)+ }, $scalar)
            }
        }
    };
    (@form $sums:ident, { $($simd:tt)+ }, $scalar:expr) => {{
        #[cfg(target_arch = "x86_64")]
        match $sums.form {
            // SAFETY: `Evex` is set only by `PairSums::detect` (or the tests' `avx2`, a
            // subset), which saw AVX2, FMA, AVX-512F and AVX-512VL on this CPU; the row's
            // indices are below its bound, which the caller checked against `records.len()`
            // ([`PairSums::check`]), as the functions of both modules require.
            Form::Evex => return unsafe { x86_evex::$($simd)+ },
            // SAFETY: `Avx2` is set only where AVX2 and FMA were seen; the rows as above.
            Form::Avx2 => return unsafe { x86::$($simd)+ },
            Form::Scalar => {}
        }
        $scalar
    }};
}

/// The instruction sets a [`PairSums`] runs its sums with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Form {
    Scalar,
    /// AVX2 + FMA ([`x86`]).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    Avx2,
    /// AVX2 + FMA compiled with AVX-512F/VL ([`x86_evex`]).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    Evex,
}

/// Which form of the sums this CPU runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct PairSums {
    form: Form,
}

impl PairSums {
    /// Eight lanes at a time where the CPU has AVX2 and FMA (with AVX-512F/VL's 32 registers
    /// where it has those too), else scalar.
    pub(crate) fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        let form = if !(std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma"))
        {
            Form::Scalar
        } else if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
        {
            Form::Evex
        } else {
            Form::Avx2
        };
        #[cfg(not(target_arch = "x86_64"))]
        let form = Form::Scalar;
        Self { form }
    }

    /// The AVX2 + FMA form where [`Self::detect`] picks the AVX-512 one (the tests run both).
    #[cfg(test)]
    pub(crate) fn avx2() -> Self {
        let detected = Self::detect();
        Self {
            form: if detected.form == Form::Evex {
                Form::Avx2
            } else {
                detected.form
            },
        }
    }

    /// Panics unless `neighbors`' bound is within `records`: its indices then all have a record
    /// (what lets the eight-lane forms read them unchecked; one compare per row).
    #[inline]
    fn check(records: &[NeighborRecord], neighbors: CheckedRow<'_>) {
        assert!(
            neighbors.bound <= records.len(),
            "a neighbour row indexing {} particles with {} records",
            neighbors.bound,
            records.len()
        );
    }

    /// The scalar form everywhere (the reference the tests compare against).
    #[cfg(test)]
    pub(crate) fn scalar() -> Self {
        Self { form: Form::Scalar }
    }

    /// Σ_j t³ with t = max(1 − |x_i − x_j|²/r_e², 0) over `neighbors` (eq. 18 without W(0)),
    /// reading only the positions (`position_term.xyz`) of the records. A row bound for more
    /// particles than `records` holds, or an `i` past them, panics (a bug of the caller).
    #[inline]
    pub(crate) fn density(
        self,
        records: &[NeighborRecord],
        i: usize,
        neighbors: CheckedRow<'_>,
        inv_support2: f32,
    ) -> f32 {
        Self::check(records, neighbors);
        dispatch!(self, neighbors, row =>
            { density(records, i, row, inv_support2) },
            density_scalar(records, i, row, inv_support2))
    }

    /// The force sums of particle `i` over `neighbors` (see [`ForceSums`]), with the viscosity
    /// and the artificial viscosity compiled in only when used.
    #[inline]
    pub(crate) fn forces<const VISCOUS: bool, const ARTIFICIAL: bool>(
        self,
        records: &[NeighborRecord],
        i: usize,
        neighbors: CheckedRow<'_>,
        constants: &ForceConstants,
    ) -> ForceSums {
        Self::check(records, neighbors);
        dispatch!(self, neighbors, row =>
            { forces::<VISCOUS, ARTIFICIAL, _>(records, i, row, constants) },
            forces_scalar::<VISCOUS, ARTIFICIAL, _>(records, i, row, constants))
    }

    /// DFSPH's factor sums of particle `i` (see [`GradientSums`]), reading the positions of the
    /// records.
    #[inline]
    pub(crate) fn gradients(
        self,
        records: &[NeighborRecord],
        i: usize,
        neighbors: CheckedRow<'_>,
        inv_support: f32,
        inv_support2: f32,
    ) -> GradientSums {
        Self::check(records, neighbors);
        dispatch!(self, neighbors, row =>
            { gradients(records, i, row, inv_support, inv_support2) },
            gradients_scalar(records, i, row, inv_support, inv_support2))
    }

    /// The continuity density's sums of particle `i` (see [`ContinuitySums`]), positions,
    /// velocities and densities from the records.
    #[inline]
    pub(crate) fn continuity(
        self,
        records: &[NeighborRecord],
        i: usize,
        neighbors: CheckedRow<'_>,
        constants: &ContinuityConstants,
    ) -> ContinuitySums {
        Self::check(records, neighbors);
        dispatch!(self, neighbors, row =>
            { continuity(records, i, row, constants) },
            continuity_scalar(records, i, row, constants))
    }

    /// Σ_j t² (v_i − v_j)·(x_i − x_j)/r over `neighbors` (the density's rate of change
    /// Σ_j m (v_i − v_j)·∇W_spiky without m W'(0)), positions and velocities from the records.
    #[inline]
    pub(crate) fn divergence(
        self,
        records: &[NeighborRecord],
        i: usize,
        neighbors: CheckedRow<'_>,
        inv_support: f32,
    ) -> f32 {
        Self::check(records, neighbors);
        dispatch!(self, neighbors, row =>
            { divergence(records, i, row, inv_support) },
            divergence_scalar(records, i, row, inv_support))
    }
}

fn continuity_scalar<R: IndexRow>(
    records: &[NeighborRecord],
    i: usize,
    neighbors: R,
    k: &ContinuityConstants,
) -> ContinuitySums {
    let x_i = records[i].position_term.truncate();
    let v_i = records[i].velocity_density.truncate();
    let rho_i = records[i].velocity_density.w;
    let mut sums = ContinuitySums::default();
    for n in 0..neighbors.len() {
        let j = neighbors.at(n) as usize;
        let offset = x_i - records[j].position_term.truncate();
        let (v_j, rho_j) = (
            records[j].velocity_density.truncate(),
            records[j].velocity_density.w,
        );
        let inv_rho_j = 1.0 / rho_j;
        let hydrostatic = k.hydrostatic.dot(offset);
        let r2 = offset.length_squared();
        let w = (1.0 - r2 * k.inv_support2).max(0.0);
        let w = w * w * w;
        sums.shepard_mass += w * (rho_j + hydrostatic) * inv_rho_j;
        sums.shepard_volume += w * inv_rho_j;
        let r = r2.sqrt();
        if r > 0.0 {
            let t = (1.0 - r * k.inv_support).max(0.0);
            let weight = t * t / r;
            sums.divergence += weight * (v_i - v_j).dot(offset);
            sums.diffusion += weight * (rho_j - rho_i + hydrostatic) * inv_rho_j;
        }
    }
    sums
}

fn gradients_scalar<R: IndexRow>(
    records: &[NeighborRecord],
    i: usize,
    neighbors: R,
    inv_support: f32,
    inv_support2: f32,
) -> GradientSums {
    let x_i = records[i].position_term.truncate();
    let mut sums = GradientSums::default();
    for n in 0..neighbors.len() {
        let j = neighbors.at(n) as usize;
        let offset = x_i - records[j].position_term.truncate();
        let poly6 = (1.0 - offset.length_squared() * inv_support2).max(0.0);
        sums.density += poly6 * poly6 * poly6;
        let r = offset.length();
        if r > 0.0 {
            let t = (1.0 - r * inv_support).max(0.0);
            let t2 = t * t;
            sums.gradient += offset * (t2 / r);
            sums.squared += t2 * t2;
        }
    }
    sums
}

fn divergence_scalar<R: IndexRow>(
    records: &[NeighborRecord],
    i: usize,
    neighbors: R,
    inv_support: f32,
) -> f32 {
    let x_i = records[i].position_term.truncate();
    let v_i = records[i].velocity_density.truncate();
    let mut sum = 0.0;
    for n in 0..neighbors.len() {
        let j = neighbors.at(n) as usize;
        let offset = x_i - records[j].position_term.truncate();
        let r = offset.length();
        if r > 0.0 {
            let t = (1.0 - r * inv_support).max(0.0);
            sum += t * t * (v_i - records[j].velocity_density.truncate()).dot(offset) / r;
        }
    }
    sum
}

fn density_scalar<R: IndexRow>(
    records: &[NeighborRecord],
    i: usize,
    neighbors: R,
    inv_support2: f32,
) -> f32 {
    let x_i = records[i].position_term.truncate();
    let mut sum = 0.0;
    for n in 0..neighbors.len() {
        let j = neighbors.at(n);
        let x_j = records[j as usize].position_term.truncate();
        let t = (1.0 - x_i.distance_squared(x_j) * inv_support2).max(0.0);
        sum += t * t * t;
    }
    sum
}

fn forces_scalar<const VISCOUS: bool, const ARTIFICIAL: bool, R: IndexRow>(
    records: &[NeighborRecord],
    i: usize,
    neighbors: R,
    k: &ForceConstants,
) -> ForceSums {
    // Keeps x, y, z of a record's first half: the offset's w is 0, so 4-lane dots are 3-D.
    let xyz = Vec4::new(1.0, 1.0, 1.0, 0.0);
    let record_i = records[i];
    let (x_i, v_i) = (record_i.position_term, record_i.velocity_density);
    let (term_i, rho_i) = (x_i.w, v_i.w);
    let mut fp = Vec4::ZERO;
    let mut fv = Vec4::ZERO;
    for n in 0..neighbors.len() {
        let j = neighbors.at(n);
        let record_j = &records[j as usize];
        let (x_j, v_j) = (record_j.position_term, record_j.velocity_density);
        let offset = (x_i - x_j) * xyz;
        let r2 = offset.length_squared();
        let r = r2.sqrt();
        // r = 0 is the particle itself (or a coincident one: no direction): both factors 0.
        let inside = r2 > 0.0;
        let t = if inside {
            (1.0 - r * k.inv_support).max(0.0)
        } else {
            0.0
        };
        let inv_r = if inside { 1.0 / r } else { 0.0 };
        let mut pair = term_i + x_j.w;
        if ARTIFICIAL {
            // Only approaching pairs (v_ij · x_ij < 0) feel it.
            let approach = (v_i - v_j).dot(offset).min(0.0);
            pair -= k.artificial_scale * approach / (0.5 * (rho_i + v_j.w) * (r2 + k.softening));
        }
        fp += offset * (t * t * inv_r * pair);
        if VISCOUS {
            fv += (v_j - v_i) * (t / v_j.w);
        }
    }
    ForceSums {
        pressure: fp.truncate(),
        viscosity: fv.truncate(),
    }
}

/// The eight-lane forms, compiled once per instruction set: [`x86`] for AVX2 + FMA and
/// [`x86_evex`] for AVX2 + FMA with AVX-512F/VL enabled. The code is the same (256-bit
/// operations); with AVX-512VL the compiler has 32 vector registers instead of 16 and keeps the
/// force sum's accumulators and constants in registers (the AVX2 build spills them to the
/// stack inside the loop). Measured on the peer scene (22 k, t = 0.3 s, one thread, alternating
/// binaries): force pass 1.54–1.63 ms per step with AVX-512VL against 1.64–1.89 with AVX2
/// alone, the density pass the same. The same instructions apart from encoding, so the same
/// results bit for bit.
macro_rules! eight_lane_sums {
    ($module:ident, $features:literal) => {
        #[cfg(target_arch = "x86_64")]
        mod $module {
    use std::arch::x86_64::{
        __m256, __m256i, _CMP_GT_OQ, _mm_add_ps, _mm_add_ss, _mm_cvtss_f32, _mm_load_ps, _mm_movehl_ps,
        _mm_shuffle_ps, _mm256_add_ps, _mm256_and_ps, _mm256_castps128_ps256,
        _mm256_castps256_ps128, _mm256_castsi256_ps, _mm256_cmp_ps, _mm256_cmpgt_epi32,
        _mm256_div_ps, _mm256_extractf128_ps, _mm256_fmadd_ps, _mm256_fnmadd_ps,
        _mm256_insertf128_ps, _mm256_max_ps, _mm256_min_ps, _mm256_mul_ps, _mm256_set1_epi32,
        _mm256_set1_ps, _mm256_setr_epi32, _mm256_setzero_ps, _mm256_shuffle_ps, _mm256_sqrt_ps,
        _mm256_sub_ps, _mm256_unpackhi_ps, _mm256_unpacklo_ps,
    };

    use glam::Vec3;

    use super::{
        ContinuityConstants, ContinuitySums, ForceConstants, ForceSums, GradientSums, IndexRow,
        NeighborRecord,
    };

    const LANES: usize = 8;

    /// The sum of the eight lanes.
    #[inline]
    #[target_feature(enable = $features)]
    fn horizontal_sum(v: __m256) -> f32 {
        let quad = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
        let pair = _mm_add_ps(quad, _mm_movehl_ps(quad, quad));
        _mm_cvtss_f32(_mm_add_ss(pair, _mm_shuffle_ps::<0b01>(pair, pair)))
    }

    /// All-ones in the lanes below `remaining` (of 0, 1, …, 7 in `lane_numbers`), zero past
    /// the row's end: the mask of a chunk's real neighbours (the fill lanes repeat particle i).
    #[inline]
    #[target_feature(enable = $features)]
    fn valid_lanes(remaining: usize, lane_numbers: __m256i) -> __m256 {
        let remaining = remaining.min(LANES) as i32;
        _mm256_castsi256_ps(_mm256_cmpgt_epi32(
            _mm256_set1_epi32(remaining),
            lane_numbers,
        ))
    }

    /// The records of one chunk: references to `records[lanes[l]]`, the lanes past the row's
    /// end filled with `records[fill]`. A full chunk reads its eight indices without a check
    /// per lane (scalar index loads: building a vector of indices first would need eight
    /// extractions to address the records).
    ///
    /// # Safety
    /// `start < neighbors.len()`, and every index of `neighbors` and `fill` are below
    /// `records.len()` (the sums' callers check the first, `records[i]` the second).
    #[inline]
    unsafe fn chunk_records<R: IndexRow>(
        records: &[NeighborRecord],
        neighbors: R,
        start: usize,
        fill: u32,
    ) -> [&NeighborRecord; LANES] {
        if start + LANES <= neighbors.len() {
            return std::array::from_fn(|l| {
                // SAFETY: `start + l < len()` (a full chunk); the row's indices are below
                // `records.len()` (required of the caller).
                unsafe { records.get_unchecked(neighbors.at_unchecked(start + l) as usize) }
            });
        }
        std::array::from_fn(|l| {
            let k = start + l;
            let j = if k < neighbors.len() {
                // SAFETY: `k < len()`, just checked.
                unsafe { neighbors.at_unchecked(k) }
            } else {
                fill
            };
            // SAFETY: `j` is an index of the row or `fill`, all below `records.len()` (required
            // of the caller).
            unsafe { records.get_unchecked(j as usize) }
        })
    }

    /// One half of eight records transposed into lanes: (x, y, z, p/ρ²) for `hi = false`,
    /// (v_x, v_y, v_z, ρ) for `hi = true`; lanes 0–3 from records 0–3, lanes 4–7 from 4–7.
    #[inline]
    #[target_feature(enable = $features)]
    fn transpose(r: &[&NeighborRecord; LANES], hi: bool) -> (__m256, __m256, __m256, __m256) {
        // SAFETY: each pointer comes from a reference to a 32-byte-aligned record, so both
        // 16-byte halves are valid, aligned reads.
        let load = |l: usize| unsafe {
            let q = if hi {
                &r[l].velocity_density
            } else {
                &r[l].position_term
            };
            _mm_load_ps(std::ptr::from_ref(q).cast::<f32>())
        };
        let a: [__m256; 4] = std::array::from_fn(|l| {
            _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(load(l)), load(l + 4))
        });
        let t0 = _mm256_unpacklo_ps(a[0], a[1]);
        let t1 = _mm256_unpackhi_ps(a[0], a[1]);
        let t2 = _mm256_unpacklo_ps(a[2], a[3]);
        let t3 = _mm256_unpackhi_ps(a[2], a[3]);
        (
            _mm256_shuffle_ps::<0b01_00_01_00>(t0, t2),
            _mm256_shuffle_ps::<0b11_10_11_10>(t0, t2),
            _mm256_shuffle_ps::<0b01_00_01_00>(t1, t3),
            _mm256_shuffle_ps::<0b11_10_11_10>(t1, t3),
        )
    }

    /// [`super::density_scalar`], eight neighbours at a time.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA, and every index of `neighbors` must be below
    /// `records.len()` (particle `i` is checked here).
    #[target_feature(enable = $features)]
    pub(super) unsafe fn density<R: IndexRow>(
        records: &[NeighborRecord],
        i: usize,
        neighbors: R,
        inv_support2: f32,
    ) -> f32 {
        let x_i = records[i].position_term;
        let (xi, yi, zi) = (
            _mm256_set1_ps(x_i.x),
            _mm256_set1_ps(x_i.y),
            _mm256_set1_ps(x_i.z),
        );
        let one = _mm256_set1_ps(1.0);
        let zero = _mm256_setzero_ps();
        let scale = _mm256_set1_ps(inv_support2);
        let lane_numbers = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let mut sum = zero;
        let mut start = 0;
        while start < neighbors.len() {
            let (x, y, z, _) =
                // SAFETY: `start < len()` (loop condition); the row's indices are below
            // `records.len()` (required of the caller) and `i` is (`records[i]` above).
                transpose(&unsafe { chunk_records(records, neighbors, start, i as u32) }, false);
            let (dx, dy, dz) = (
                _mm256_sub_ps(xi, x),
                _mm256_sub_ps(yi, y),
                _mm256_sub_ps(zi, z),
            );
            let r2 = _mm256_fmadd_ps(dz, dz, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dx, dx)));
            // The fill lanes repeat the particle itself (t = 1): masked out.
            let valid = valid_lanes(neighbors.len() - start, lane_numbers);
            let t = _mm256_and_ps(_mm256_max_ps(_mm256_fnmadd_ps(r2, scale, one), zero), valid);
            sum = _mm256_fmadd_ps(_mm256_mul_ps(t, t), t, sum);
            start += LANES;
        }
        horizontal_sum(sum)
    }

    /// One chunk's offsets to particle i and the spiky kernel's factors (eqs. 19–20): the
    /// offset (dx, dy, dz) = x_i − x_j, r², t = max(1 − r/r_e, 0) and 1/r, both 0 where r = 0
    /// (the particle itself, a coincident one or a fill lane: the pair adds 0).
    struct Spiky {
        dx: __m256,
        dy: __m256,
        dz: __m256,
        r2: __m256,
        t: __m256,
        inv_r: __m256,
    }

    #[inline]
    #[target_feature(enable = $features)]
    #[allow(clippy::too_many_arguments)]
    fn spiky(
        xi: __m256,
        yi: __m256,
        zi: __m256,
        x: __m256,
        y: __m256,
        z: __m256,
        inv_support: __m256,
    ) -> Spiky {
        let zero = _mm256_setzero_ps();
        let one = _mm256_set1_ps(1.0);
        let (dx, dy, dz) = (
            _mm256_sub_ps(xi, x),
            _mm256_sub_ps(yi, y),
            _mm256_sub_ps(zi, z),
        );
        let r2 = _mm256_fmadd_ps(dz, dz, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dx, dx)));
        let dist = _mm256_sqrt_ps(r2);
        let inside = _mm256_cmp_ps::<_CMP_GT_OQ>(r2, zero);
        let t = _mm256_and_ps(
            _mm256_max_ps(_mm256_fnmadd_ps(dist, inv_support, one), zero),
            inside,
        );
        let inv_r = _mm256_and_ps(_mm256_div_ps(one, dist), inside);
        Spiky {
            dx,
            dy,
            dz,
            r2,
            t,
            inv_r,
        }
    }

    /// [`super::forces_scalar`], eight neighbours at a time: the records of a chunk are
    /// transposed into lanes (x, y, z, p/ρ², v_x, v_y, v_z, ρ).
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA, and every index of `neighbors` must be below
    /// `records.len()` (particle `i` is checked here).
    #[target_feature(enable = $features)]
    pub(super) unsafe fn forces<const VISCOUS: bool, const ARTIFICIAL: bool, R: IndexRow>(
        records: &[NeighborRecord],
        i: usize,
        neighbors: R,
        k: &ForceConstants,
    ) -> ForceSums {
        let record_i = records[i];
        let (p_i, v_i) = (record_i.position_term, record_i.velocity_density);
        let (xi, yi, zi, term_i) = (
            _mm256_set1_ps(p_i.x),
            _mm256_set1_ps(p_i.y),
            _mm256_set1_ps(p_i.z),
            _mm256_set1_ps(p_i.w),
        );
        let (vxi, vyi, vzi, rho_i) = (
            _mm256_set1_ps(v_i.x),
            _mm256_set1_ps(v_i.y),
            _mm256_set1_ps(v_i.z),
            _mm256_set1_ps(v_i.w),
        );
        let zero = _mm256_setzero_ps();
        let one = _mm256_set1_ps(1.0);
        let half = _mm256_set1_ps(0.5);
        let inv_support = _mm256_set1_ps(k.inv_support);
        let artificial = _mm256_set1_ps(k.artificial_scale);
        let softening = _mm256_set1_ps(k.softening);
        let (mut fpx, mut fpy, mut fpz) = (zero, zero, zero);
        let (mut fvx, mut fvy, mut fvz) = (zero, zero, zero);
        let mut start = 0;
        while start < neighbors.len() {
            // SAFETY: `start < len()` (loop condition); the row's indices are below
            // `records.len()` (required of the caller) and `i` is (`records[i]` above).
            let r = unsafe { chunk_records(records, neighbors, start, i as u32) };
            let (x, y, z, term) = transpose(&r, false);
            let Spiky {
                dx,
                dy,
                dz,
                r2,
                t,
                inv_r,
            } = spiky(xi, yi, zi, x, y, z, inv_support);
            let mut pair = _mm256_add_ps(term_i, term);
            let need_velocity = ARTIFICIAL || VISCOUS;
            let (vx, vy, vz, rho) = if need_velocity {
                transpose(&r, true)
            } else {
                (zero, zero, zero, one)
            };
            if ARTIFICIAL {
                let approach = _mm256_min_ps(
                    _mm256_fmadd_ps(
                        _mm256_sub_ps(vzi, vz),
                        dz,
                        _mm256_fmadd_ps(
                            _mm256_sub_ps(vyi, vy),
                            dy,
                            _mm256_mul_ps(_mm256_sub_ps(vxi, vx), dx),
                        ),
                    ),
                    zero,
                );
                let denominator = _mm256_mul_ps(
                    _mm256_mul_ps(half, _mm256_add_ps(rho_i, rho)),
                    _mm256_add_ps(r2, softening),
                );
                pair = _mm256_sub_ps(
                    pair,
                    _mm256_div_ps(_mm256_mul_ps(artificial, approach), denominator),
                );
            }
            let factor = _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(t, t), inv_r), pair);
            fpx = _mm256_fmadd_ps(dx, factor, fpx);
            fpy = _mm256_fmadd_ps(dy, factor, fpy);
            fpz = _mm256_fmadd_ps(dz, factor, fpz);
            if VISCOUS {
                let w = _mm256_div_ps(t, rho);
                fvx = _mm256_fmadd_ps(_mm256_sub_ps(vx, vxi), w, fvx);
                fvy = _mm256_fmadd_ps(_mm256_sub_ps(vy, vyi), w, fvy);
                fvz = _mm256_fmadd_ps(_mm256_sub_ps(vz, vzi), w, fvz);
            }
            start += LANES;
        }
        ForceSums {
            pressure: Vec3::new(
                horizontal_sum(fpx),
                horizontal_sum(fpy),
                horizontal_sum(fpz),
            ),
            viscosity: Vec3::new(
                horizontal_sum(fvx),
                horizontal_sum(fvy),
                horizontal_sum(fvz),
            ),
        }
    }

    /// [`super::gradients_scalar`], eight neighbours at a time.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA, and every index of `neighbors` must be below
    /// `records.len()` (particle `i` is checked here).
    #[target_feature(enable = $features)]
    pub(super) unsafe fn gradients<R: IndexRow>(
        records: &[NeighborRecord],
        i: usize,
        neighbors: R,
        inv_support: f32,
        inv_support2: f32,
    ) -> GradientSums {
        let p_i = records[i].position_term;
        let (xi, yi, zi) = (
            _mm256_set1_ps(p_i.x),
            _mm256_set1_ps(p_i.y),
            _mm256_set1_ps(p_i.z),
        );
        let zero = _mm256_setzero_ps();
        let inv_support = _mm256_set1_ps(inv_support);
        let inv_support2 = _mm256_set1_ps(inv_support2);
        let one = _mm256_set1_ps(1.0);
        let lane_numbers = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let (mut gx, mut gy, mut gz, mut squared) = (zero, zero, zero, zero);
        let mut density = zero;
        let mut start = 0;
        while start < neighbors.len() {
            // SAFETY: `start < len()` (loop condition); the row's indices are below
            // `records.len()` (required of the caller) and `i` is (`records[i]` above).
            let r = unsafe { chunk_records(records, neighbors, start, i as u32) };
            let (x, y, z, _) = transpose(&r, false);
            let Spiky {
                dx,
                dy,
                dz,
                r2,
                t,
                inv_r,
            } = spiky(xi, yi, zi, x, y, z, inv_support);
            let t2 = _mm256_mul_ps(t, t);
            let factor = _mm256_mul_ps(t2, inv_r);
            gx = _mm256_fmadd_ps(dx, factor, gx);
            gy = _mm256_fmadd_ps(dy, factor, gy);
            gz = _mm256_fmadd_ps(dz, factor, gz);
            squared = _mm256_fmadd_ps(t2, t2, squared);
            // The density sum as `density` computes it (the particle itself included, the fill
            // lanes masked out).
            let valid = valid_lanes(neighbors.len() - start, lane_numbers);
            let w = _mm256_and_ps(
                _mm256_max_ps(_mm256_fnmadd_ps(r2, inv_support2, one), zero),
                valid,
            );
            density = _mm256_fmadd_ps(_mm256_mul_ps(w, w), w, density);
            start += LANES;
        }
        GradientSums {
            gradient: Vec3::new(horizontal_sum(gx), horizontal_sum(gy), horizontal_sum(gz)),
            squared: horizontal_sum(squared),
            density: horizontal_sum(density),
        }
    }

    /// [`super::divergence_scalar`], eight neighbours at a time.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA, and every index of `neighbors` must be below
    /// `records.len()` (particle `i` is checked here).
    #[target_feature(enable = $features)]
    pub(super) unsafe fn divergence<R: IndexRow>(
        records: &[NeighborRecord],
        i: usize,
        neighbors: R,
        inv_support: f32,
    ) -> f32 {
        let record_i = records[i];
        let (p_i, v_i) = (record_i.position_term, record_i.velocity_density);
        let (xi, yi, zi) = (
            _mm256_set1_ps(p_i.x),
            _mm256_set1_ps(p_i.y),
            _mm256_set1_ps(p_i.z),
        );
        let (vxi, vyi, vzi) = (
            _mm256_set1_ps(v_i.x),
            _mm256_set1_ps(v_i.y),
            _mm256_set1_ps(v_i.z),
        );
        let zero = _mm256_setzero_ps();
        let inv_support = _mm256_set1_ps(inv_support);
        let mut sum = zero;
        let mut start = 0;
        while start < neighbors.len() {
            // SAFETY: `start < len()` (loop condition); the row's indices are below
            // `records.len()` (required of the caller) and `i` is (`records[i]` above).
            let r = unsafe { chunk_records(records, neighbors, start, i as u32) };
            let (x, y, z, _) = transpose(&r, false);
            let (vx, vy, vz, _) = transpose(&r, true);
            let Spiky {
                dx,
                dy,
                dz,
                r2: _,
                t,
                inv_r,
            } = spiky(xi, yi, zi, x, y, z, inv_support);
            let approach = _mm256_fmadd_ps(
                _mm256_sub_ps(vzi, vz),
                dz,
                _mm256_fmadd_ps(
                    _mm256_sub_ps(vyi, vy),
                    dy,
                    _mm256_mul_ps(_mm256_sub_ps(vxi, vx), dx),
                ),
            );
            sum = _mm256_fmadd_ps(_mm256_mul_ps(_mm256_mul_ps(t, t), inv_r), approach, sum);
            start += LANES;
        }
        horizontal_sum(sum)
    }

    /// [`super::continuity_scalar`], eight neighbours at a time.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA, and every index of `neighbors` must be below
    /// `records.len()` (particle `i` is checked here).
    #[target_feature(enable = $features)]
    pub(super) unsafe fn continuity<R: IndexRow>(
        records: &[NeighborRecord],
        i: usize,
        neighbors: R,
        k: &ContinuityConstants,
    ) -> ContinuitySums {
        let record_i = records[i];
        let (p_i, v_i) = (record_i.position_term, record_i.velocity_density);
        let (xi, yi, zi) = (
            _mm256_set1_ps(p_i.x),
            _mm256_set1_ps(p_i.y),
            _mm256_set1_ps(p_i.z),
        );
        let (vxi, vyi, vzi, rhoi) = (
            _mm256_set1_ps(v_i.x),
            _mm256_set1_ps(v_i.y),
            _mm256_set1_ps(v_i.z),
            _mm256_set1_ps(v_i.w),
        );
        let (gx, gy, gz) = (
            _mm256_set1_ps(k.hydrostatic.x),
            _mm256_set1_ps(k.hydrostatic.y),
            _mm256_set1_ps(k.hydrostatic.z),
        );
        let zero = _mm256_setzero_ps();
        let one = _mm256_set1_ps(1.0);
        let inv_support = _mm256_set1_ps(k.inv_support);
        let inv_support2 = _mm256_set1_ps(k.inv_support2);
        let lane_numbers = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let mut divergence = zero;
        let mut diffusion = zero;
        let mut shepard_mass = zero;
        let mut shepard_volume = zero;
        let mut start = 0;
        while start < neighbors.len() {
            // SAFETY: `start < len()` (loop condition); the row's indices are below
            // `records.len()` (required of the caller) and `i` is (`records[i]` above).
            let r = unsafe { chunk_records(records, neighbors, start, i as u32) };
            let (x, y, z, _) = transpose(&r, false);
            let (vx, vy, vz, rho) = transpose(&r, true);
            let Spiky {
                dx,
                dy,
                dz,
                r2,
                t,
                inv_r,
            } = spiky(xi, yi, zi, x, y, z, inv_support);
            let weight = _mm256_mul_ps(_mm256_mul_ps(t, t), inv_r);
            let approach = _mm256_fmadd_ps(
                _mm256_sub_ps(vzi, vz),
                dz,
                _mm256_fmadd_ps(
                    _mm256_sub_ps(vyi, vy),
                    dy,
                    _mm256_mul_ps(_mm256_sub_ps(vxi, vx), dx),
                ),
            );
            divergence = _mm256_fmadd_ps(weight, approach, divergence);
            let hydrostatic =
                _mm256_fmadd_ps(gz, dz, _mm256_fmadd_ps(gy, dy, _mm256_mul_ps(gx, dx)));
            // The fill lanes repeat the particle itself (ρ_i > 0): weight 0 there (r = 0),
            // and masked out of the Shepard sums (w = 1).
            let inv_rho = _mm256_div_ps(one, rho);
            let difference = _mm256_add_ps(_mm256_sub_ps(rho, rhoi), hydrostatic);
            diffusion = _mm256_fmadd_ps(
                weight,
                _mm256_mul_ps(difference, inv_rho),
                diffusion,
            );
            let valid = valid_lanes(neighbors.len() - start, lane_numbers);
            let w = _mm256_and_ps(
                _mm256_max_ps(_mm256_fnmadd_ps(r2, inv_support2, one), zero),
                valid,
            );
            let w_per_rho = _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(w, w), w), inv_rho);
            shepard_volume = _mm256_add_ps(shepard_volume, w_per_rho);
            shepard_mass =
                _mm256_fmadd_ps(w_per_rho, _mm256_add_ps(rho, hydrostatic), shepard_mass);
            start += LANES;
        }
        ContinuitySums {
            divergence: horizontal_sum(divergence),
            diffusion: horizontal_sum(diffusion),
            shepard_mass: horizontal_sum(shepard_mass),
            shepard_volume: horizontal_sum(shepard_volume),
        }
    }
}
    };
}

eight_lane_sums!(x86, "avx2,fma");
eight_lane_sums!(x86_evex, "avx2,fma,avx512f,avx512vl");

#[cfg(test)]
mod tests {
    use super::*;

    /// A jittered lattice of particles with random-ish velocities, densities and pressure terms,
    /// and each particle's neighbours within `radius` (itself included, in a shuffled order).
    fn cloud(
        count_per_axis: usize,
        spacing: f32,
        radius: f32,
    ) -> (Vec<NeighborRecord>, Vec<Vec<u32>>) {
        let mut state = 0x2545_f491_u32;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            (state as f32 / u32::MAX as f32) - 0.5
        };
        let mut records = Vec::new();
        for x in 0..count_per_axis {
            for y in 0..count_per_axis {
                for z in 0..count_per_axis {
                    let p = Vec3::new(x as f32, y as f32, z as f32) * spacing
                        + Vec3::new(next(), next(), next()) * 0.3 * spacing;
                    let v = Vec3::new(next(), next(), next()) * 4.0;
                    records.push(NeighborRecord {
                        position_term: p.extend(next() * 1e-3),
                        velocity_density: v.extend(1000.0 + 40.0 * next()),
                    });
                }
            }
        }
        let lists = records
            .iter()
            .map(|a| {
                let mut list: Vec<u32> = records
                    .iter()
                    .enumerate()
                    .filter(|(_, b)| {
                        a.position_term
                            .truncate()
                            .distance(b.position_term.truncate())
                            < radius
                    })
                    .map(|(j, _)| j as u32)
                    .collect();
                list.reverse();
                list
            })
            .collect();
        (records, lists)
    }

    /// Calls `check(i, row, same_row_narrow)` for every row: the row as u32 indices and as the
    /// lists' narrow storage (u16 offsets from the row's smallest index).
    /// (Checked against the lists' count of rows: every index is a particle of the cloud.)
    fn for_each_row(lists: &[Vec<u32>], mut check: impl FnMut(usize, CheckedRow, CheckedRow)) {
        let n = lists.len();
        for (i, list) in lists.iter().enumerate() {
            let base = list.iter().copied().min().unwrap_or(0);
            let offsets: Vec<u16> = list.iter().map(|&j| (j - base) as u16).collect();
            let narrow = NeighborRow::Narrow {
                base,
                offsets: &offsets,
            };
            let checked = |row| CheckedRow::check(row, n).expect("indices of the cloud");
            check(i, checked(NeighborRow::Wide(list)), checked(narrow));
        }
    }

    fn close(a: Vec3, b: Vec3, scale: f32) -> bool {
        (a - b).length() <= 1e-5 * scale
    }

    #[test]
    fn both_forms_of_the_force_sums_agree() {
        let spacing = 0.02;
        let support = 2.0 * spacing;
        let (records, lists) = cloud(7, spacing, support * 1.1);
        let constants = ForceConstants {
            inv_support: 1.0 / support,
            artificial_scale: 0.05 * 40.0 * 0.5 * support,
            softening: 0.01 * (0.5 * support) * (0.5 * support),
        };
        let (fast, slow, avx2) = (PairSums::detect(), PairSums::scalar(), PairSums::avx2());
        for_each_row(&lists, |i, list, narrow_row| {
            let a = fast.forces::<true, true>(&records, i, list, &constants);
            // The AVX-512VL build runs the same instructions as the AVX2 one.
            assert_eq!(a, avx2.forces::<true, true>(&records, i, list, &constants));
            let b = slow.forces::<true, true>(&records, i, list, &constants);
            // The same indices stored as offsets: the same sums, bit for bit.
            assert_eq!(
                a,
                fast.forces::<true, true>(&records, i, narrow_row, &constants)
            );
            assert_eq!(
                b,
                slow.forces::<true, true>(&records, i, narrow_row, &constants)
            );
            // Scale: the sums of the magnitudes of the terms (rounding is relative to them).
            let scale_p = list.len() as f32 * 1e-2;
            let scale_v = list.len() as f32 * 4e-3;
            assert!(
                close(a.pressure, b.pressure, scale_p),
                "{i}: {a:?} vs {b:?}"
            );
            assert!(
                close(a.viscosity, b.viscosity, scale_v),
                "{i}: {a:?} vs {b:?}"
            );
            let c = fast.forces::<false, false>(&records, i, list, &constants);
            let d = slow.forces::<false, false>(&records, i, list, &constants);
            assert!(
                close(c.pressure, d.pressure, scale_p),
                "{i}: {c:?} vs {d:?}"
            );
            assert_eq!(c.viscosity, Vec3::ZERO);
            assert_eq!(d.viscosity, Vec3::ZERO);
        });
    }

    /// A row is checked once against its bound, and the bound against the records: an index
    /// past them is refused, and a row bound for more particles than the records hold panics
    /// before any (unchecked) read, in both forms.
    #[test]
    fn rows_are_checked_against_the_records() {
        let (records, lists) = cloud(3, 0.02, 0.05);
        let n = records.len();
        let row = NeighborRow::Wide(&lists[0]);
        assert!(CheckedRow::check(row, n).is_some());
        let past = [0, n as u32];
        assert!(CheckedRow::check(NeighborRow::Wide(&past), n).is_none());
        assert!(
            CheckedRow::check(
                NeighborRow::Narrow {
                    base: n as u32 - 1,
                    offsets: &[0, 1],
                },
                n
            )
            .is_none()
        );
        let bound_too_far = CheckedRow::check(row, n + 1).expect("indices below n + 1");
        for sums in [PairSums::detect(), PairSums::avx2(), PairSums::scalar()] {
            let short =
                std::panic::catch_unwind(|| sums.density(&records[..n], 0, bound_too_far, 1.0));
            assert!(short.is_err(), "{sums:?}: a bound past the records panics");
        }
    }

    #[test]
    fn both_forms_of_the_density_sum_agree_and_skip_the_skin() {
        let spacing = 0.02;
        let support = 2.0 * spacing;
        let (records, lists) = cloud(7, spacing, support * 1.1);
        let positions: Vec<Vec3> = records.iter().map(|r| r.position_term.truncate()).collect();
        let inv2 = 1.0 / (support * support);
        let (fast, slow, avx2) = (PairSums::detect(), PairSums::scalar(), PairSums::avx2());
        for_each_row(&lists, |i, list, narrow_row| {
            let a = fast.density(&records, i, list, inv2);
            assert_eq!(a, avx2.density(&records, i, list, inv2));
            let b = slow.density(&records, i, list, inv2);
            assert_eq!(a, fast.density(&records, i, narrow_row, inv2));
            assert_eq!(b, slow.density(&records, i, narrow_row, inv2));
            assert!((a - b).abs() <= 1e-5 * b.max(1.0), "{i}: {a} vs {b}");
            // Brute force over pairs strictly within r_e: the skin adds nothing.
            let reference: f32 = positions
                .iter()
                .map(|p| {
                    (1.0 - positions[i].distance_squared(*p) * inv2)
                        .max(0.0)
                        .powi(3)
                })
                .sum();
            assert!(
                (b - reference).abs() <= 1e-5 * reference,
                "{i}: {b} vs {reference}"
            );
        });
    }

    #[test]
    fn divergence_and_gradient_sums_match_brute_force_in_both_forms() {
        let spacing = 0.02;
        let support = 2.0 * spacing;
        let (records, lists) = cloud(7, spacing, support * 1.1);
        let inv = 1.0 / support;
        let (fast, slow, avx2) = (PairSums::detect(), PairSums::scalar(), PairSums::avx2());
        for_each_row(&lists, |i, list, narrow_row| {
            let a = fast.divergence(&records, i, list, inv);
            assert_eq!(a, avx2.divergence(&records, i, list, inv));
            let b = slow.divergence(&records, i, list, inv);
            assert_eq!(a, fast.divergence(&records, i, narrow_row, inv));
            assert_eq!(b, slow.divergence(&records, i, narrow_row, inv));
            let inv2 = inv * inv;
            let g = slow.gradients(&records, i, list, inv, inv2);
            assert_eq!(g, slow.gradients(&records, i, narrow_row, inv, inv2));
            let h = fast.gradients(&records, i, list, inv, inv2);
            assert_eq!(h, avx2.gradients(&records, i, list, inv, inv2));
            assert_eq!(h, fast.gradients(&records, i, narrow_row, inv, inv2));
            // The fused density sum is the density pass's.
            assert_eq!(h.density, fast.density(&records, i, list, inv2), "{i}");
            assert_eq!(g.density, slow.density(&records, i, list, inv2), "{i}");
            assert!(
                close(h.gradient, g.gradient, list.len() as f32),
                "{i}: {h:?} vs {g:?}"
            );
            assert!(
                (h.squared - g.squared).abs() <= 1e-5 * g.squared.max(1.0),
                "{i}"
            );
            // Brute force over every particle, with the gradient of W_spiky ∝ t² r̂ in f64.
            let x_i = records[i].position_term.truncate().as_dvec3();
            let v_i = records[i].velocity_density.truncate().as_dvec3();
            let (mut div, mut grad, mut squared, mut magnitude) =
                (0.0, glam::DVec3::ZERO, 0.0, 0.0);
            for r in &records {
                let offset = x_i - r.position_term.truncate().as_dvec3();
                let d = offset.length();
                if d > 0.0 && d < f64::from(support) {
                    let t = 1.0 - d / f64::from(support);
                    let term =
                        (v_i - r.velocity_density.truncate().as_dvec3()).dot(offset) * t * t / d;
                    div += term;
                    magnitude += term.abs();
                    grad += offset * (t * t / d);
                    squared += t.powi(4);
                }
            }
            let tolerance = 1e-5 * magnitude.max(1e-3);
            assert!((f64::from(a) - div).abs() <= tolerance, "{i}: {a} vs {div}");
            assert!((f64::from(b) - div).abs() <= tolerance, "{i}: {b} vs {div}");
            assert!(
                (g.gradient.as_dvec3() - grad).length() <= 1e-5 * list.len() as f64,
                "{i}: {g:?} vs {grad}"
            );
            assert!(
                (f64::from(g.squared) - squared).abs() <= 1e-5 * squared,
                "{i}"
            );
        });
    }

    #[test]
    fn continuity_sums_match_brute_force_in_both_forms() {
        let spacing = 0.02;
        let support = 2.0 * spacing;
        let (records, lists) = cloud(7, spacing, support * 1.1);
        let constants = ContinuityConstants {
            inv_support: 1.0 / support,
            inv_support2: 1.0 / (support * support),
            hydrostatic: Vec3::new(0.3, -9.81, 0.1) * (1000.0 / 400.0),
        };
        let (fast, slow, avx2) = (PairSums::detect(), PairSums::scalar(), PairSums::avx2());
        for_each_row(&lists, |i, list, narrow_row| {
            let a = fast.continuity(&records, i, list, &constants);
            assert_eq!(a, avx2.continuity(&records, i, list, &constants));
            assert_eq!(a, fast.continuity(&records, i, narrow_row, &constants));
            let b = slow.continuity(&records, i, list, &constants);
            assert_eq!(b, slow.continuity(&records, i, narrow_row, &constants));
            // The divergence is the DFSPH pass's sum.
            let divergence = slow.divergence(&records, i, list, constants.inv_support);
            assert!((b.divergence - divergence).abs() <= 1e-5 * divergence.abs().max(1.0));
            // Brute force in f64 over every particle.
            let x_i = records[i].position_term.truncate().as_dvec3();
            let v_i = records[i].velocity_density.truncate().as_dvec3();
            let rho_i = f64::from(records[i].velocity_density.w);
            let g = constants.hydrostatic.as_dvec3();
            let (mut div, mut diff, mut scale) = (0.0, 0.0, 0.0);
            let (mut mass, mut volume) = (0.0, 0.0);
            for r in &records {
                let offset = x_i - r.position_term.truncate().as_dvec3();
                let d = offset.length();
                if d < f64::from(support) {
                    let w = (1.0 - d * d / f64::from(support * support)).powi(3);
                    let rho_j = f64::from(r.velocity_density.w);
                    mass += w * (rho_j + g.dot(offset)) / rho_j;
                    volume += w / rho_j;
                }
                if d > 0.0 && d < f64::from(support) {
                    let t = 1.0 - d / f64::from(support);
                    let rho_j = f64::from(r.velocity_density.w);
                    let v_j = r.velocity_density.truncate().as_dvec3();
                    div += (v_i - v_j).dot(offset) * t * t / d;
                    let term = (rho_j - rho_i + g.dot(offset)) * t * t / (d * rho_j);
                    diff += term;
                    scale += term.abs() + (v_i - v_j).length() * t * t;
                }
            }
            let tolerance = 1e-5 * scale.max(1e-3);
            for s in [a, b] {
                assert!(
                    (f64::from(s.divergence) - div).abs() <= tolerance,
                    "{i}: {s:?} vs {div}"
                );
                assert!(
                    (f64::from(s.diffusion) - diff).abs() <= tolerance,
                    "{i}: {s:?} vs {diff}"
                );
                assert!(
                    (f64::from(s.shepard_volume) - volume).abs() <= 1e-5 * volume,
                    "{i}: {s:?} vs {volume}"
                );
                // The ratio is the density itself to rounding: compare it.
                let density = f64::from(s.shepard_mass / s.shepard_volume);
                assert!(
                    (density - mass / volume).abs() <= 1e-5 * mass / volume,
                    "{i}: {density} vs {}",
                    mass / volume
                );
            }
        });
    }
}
