//! Composite Gauss–Legendre quadrature on panels aligned to a fixed grid of the support radius.

/// Nodes and weights of the 8-point Gauss–Legendre rule on [−1, 1] (exact for degree ≤ 15).
const GAUSS8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// Number of grid panels the support radius is divided into. Panel ends fall on multiples of
/// `r_e/32`, so a piecewise-polynomial kernel whose pieces break there (the cubic spline at
/// `r_e/2`) is integrated exactly up to degree 15 per piece; the nodes are interior, so a
/// kernel singular at `u = 0` is never evaluated there.
const GRID_PANELS: usize = 32;

/// `∫_a^b f(u) du` for `0 ≤ a ≤ b ≤ support_radius`.
pub(crate) fn integrate(a: f64, b: f64, support_radius: f64, f: impl Fn(f64) -> f64) -> f64 {
    if b <= a {
        return 0.0;
    }
    let panel = support_radius / GRID_PANELS as f64;
    let mut sum = 0.0;
    let mut lo = a;
    // The first grid line strictly above `a`.
    let mut k = (a / panel).floor() as usize + 1;
    while lo < b {
        let hi = (k as f64 * panel).min(b);
        if hi > lo {
            let half = 0.5 * (hi - lo);
            let mid = 0.5 * (hi + lo);
            for (x, w) in GAUSS8 {
                sum += w * half * f(mid + half * x);
            }
        }
        lo = hi;
        k += 1;
    }
    sum
}

/// `∫_a^b f(u) du` for any `a ≤ b` on `panels` equal panels (8-point Gauss–Legendre each): for
/// nested integrals, where the fixed grid of [`integrate`] would cost too many nodes.
pub(crate) fn integrate_panels(a: f64, b: f64, panels: usize, f: impl Fn(f64) -> f64) -> f64 {
    if b <= a {
        return 0.0;
    }
    let width = (b - a) / panels as f64;
    let mut sum = 0.0;
    for p in 0..panels {
        let mid = a + (p as f64 + 0.5) * width;
        let half = 0.5 * width;
        for (x, w) in GAUSS8 {
            sum += w * half * f(mid + half * x);
        }
    }
    sum
}
