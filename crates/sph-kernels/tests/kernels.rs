//! One generic check run over every kernel (moments, support, sign, derivatives against finite
//! differences, the Laplacian against `W'' + 2W'/r`), the paper's stated formulas, and a proptest
//! that the f32 hot path agrees with the f64 tabulation path.

use glam::Vec3;
use proptest::prelude::*;
use sph_kernels::{CubicSpline, Kernel, KernelError, Poly6, Spiky, Viscosity, WendlandC2};
use std::f64::consts::PI;

/// Nodes and weights of the 8-point Gauss–Legendre rule on [−1, 1].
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

/// Composite 8-point Gauss–Legendre quadrature of `f` over `[a, b]` with `pieces` panels.
/// Nodes are interior, so the viscosity kernel's `1/r` at `r = 0` is never evaluated; with the
/// `r²` of the volume element its integrand is a polynomial and the rule is exact.
fn integrate(a: f64, b: f64, pieces: usize, f: impl Fn(f64) -> f64) -> f64 {
    let width = (b - a) / pieces as f64;
    let mut sum = 0.0;
    for p in 0..pieces {
        let mid = a + (p as f64 + 0.5) * width;
        for (x, w) in GAUSS8 {
            sum += w * 0.5 * width * f(mid + 0.5 * width * x);
        }
    }
    sum
}

/// Spherical product rule over the ball of radius `r_e`: radial composite Gauss–Legendre ×
/// Gauss–Legendre in cos θ × uniform φ. Calls `f(x, dV)` at every node.
fn for_each_ball_node(support_radius: f64, mut f: impl FnMut(glam::DVec3, f64)) {
    let radial_pieces = 64;
    let azimuths = 24;
    let width = support_radius / radial_pieces as f64;
    for p in 0..radial_pieces {
        let mid = (p as f64 + 0.5) * width;
        for (xr, wr) in GAUSS8 {
            let r = mid + 0.5 * width * xr;
            let wr = wr * 0.5 * width;
            for (cos_theta, wt) in GAUSS8 {
                let sin_theta = (1.0 - cos_theta * cos_theta).sqrt();
                for a in 0..azimuths {
                    // Offset the azimuths so no node lies on a coordinate plane.
                    let phi = 2.0 * PI * (a as f64 + 0.3) / azimuths as f64;
                    let wp = 2.0 * PI / azimuths as f64;
                    let x = glam::DVec3::new(
                        r * sin_theta * phi.cos(),
                        r * sin_theta * phi.sin(),
                        r * cos_theta,
                    );
                    f(x, r * r * wr * wt * wp);
                }
            }
        }
    }
}

/// Radial points `s = r/r_e` in (0, 1) for pointwise checks, avoiding r = 0 (viscosity's
/// singularity) and staying 1e-3 away from the cubic spline's break at s = 1/2.
fn radial_samples() -> impl Iterator<Item = f64> {
    (0..97).map(|k| 0.02 + 0.97 * (k as f64 + 0.37) / 97.0)
}

fn check_kernel<K: Kernel>(kernel: K) {
    let name = format!("{kernel:?}");
    let re = kernel.support_radius_f64();
    assert_eq!(kernel.support_radius() as f64, (re as f32) as f64, "{name}");

    // ∫ W dV = 1, radially in f64 and over 3-D nodes in both precisions.
    let radial = integrate(0.0, re, 64, |r| 4.0 * PI * r * r * kernel.value_f64(r));
    assert!(
        (radial - 1.0).abs() < 1e-10,
        "{name}: radial ∫W dV = {radial}"
    );
    let (mut volume64, mut volume32) = (0.0, 0.0);
    let mut gradient_sum = glam::DVec3::ZERO;
    let mut gradient_abs = 0.0;
    // ∫ x_a ∂_b W dV = −δ_ab ∫ W dV = −δ_ab (integration by parts, W(r_e) = 0).
    let mut moment = [[0.0f64; 3]; 3];
    for_each_ball_node(re, |x, dv| {
        volume64 += kernel.value_f64(x.length()) * dv;
        volume32 += kernel.value(x.length() as f32) as f64 * dv;
        let g = kernel.gradient(x.as_vec3()).as_dvec3();
        gradient_sum += g * dv;
        gradient_abs += g.length() * dv;
        for a in 0..3 {
            for b in 0..3 {
                moment[a][b] += x[a] * g[b] * dv;
            }
        }
    });
    assert!(
        (volume64 - 1.0).abs() < 1e-10,
        "{name}: 3-D ∫W dV = {volume64}"
    );
    assert!(
        (volume32 - 1.0).abs() < 1e-4,
        "{name}: 3-D f32 ∫W dV = {volume32}"
    );
    assert!(
        gradient_sum.length() < 1e-6 * gradient_abs,
        "{name}: ∫∇W dV = {gradient_sum} (∫|∇W| dV = {gradient_abs})"
    );
    for (a, row) in moment.iter().enumerate() {
        for (b, &m) in row.iter().enumerate() {
            let expected = if a == b { -1.0 } else { 0.0 };
            assert!(
                (m - expected).abs() < 1e-4,
                "{name}: ∫ x_{a} ∂_{b}W dV = {m}, expected {expected}"
            );
        }
    }

    // Compact support: everything is exactly 0 at and beyond r_e.
    for r in [re, re * (1.0 + 1e-6), 1.5 * re, 1e3 * re] {
        assert_eq!(kernel.value_f64(r), 0.0, "{name}: W({r})");
        assert_eq!(kernel.derivative_f64(r), 0.0, "{name}: W'({r})");
        assert_eq!(kernel.laplacian_f64(r), 0.0, "{name}: ∇²W({r})");
        let r32 = r as f32;
        assert_eq!(kernel.value(r32), 0.0, "{name}: W({r32})");
        assert_eq!(kernel.derivative(r32), 0.0, "{name}: W'({r32})");
        assert_eq!(kernel.laplacian(r32), 0.0, "{name}: ∇²W({r32})");
        assert_eq!(
            kernel.gradient(Vec3::X * r32),
            Vec3::ZERO,
            "{name}: ∇W at {r32}"
        );
        let dir = Vec3::new(0.48, -0.6, 0.64);
        let outside = dir * r32 * (1.0 + 1e-5);
        assert_eq!(
            kernel.gradient(outside),
            Vec3::ZERO,
            "{name}: ∇W at {outside}"
        );
    }
    assert_eq!(kernel.gradient(Vec3::ZERO), Vec3::ZERO, "{name}: ∇W(0)");
    // ... and continuous there: W, W' → 0 as r → r_e from inside.
    let inside = re * (1.0 - 1e-4);
    assert!(kernel.value_f64(inside).abs() < 1e-9 / re.powi(3), "{name}");
    assert!(
        kernel.derivative_f64(inside).abs() < 1e-6 / re.powi(4),
        "{name}"
    );

    // W ≥ 0 and non-increasing in r (all five kernels are), including the f32 path.
    let mut previous = f64::INFINITY;
    for k in 0..=1000 {
        let r = re * k as f64 / 1000.0;
        let w = kernel.value_f64(r);
        assert!(
            w >= 0.0 && kernel.value(r as f32) >= 0.0,
            "{name}: W({r}) = {w}"
        );
        assert!(w <= previous, "{name}: W increases at r = {r}");
        previous = w;
    }

    // dW/dr and ∇²W = W'' + 2W'/r against central finite differences of W (f64, r > 0). The
    // steps are relative to r, so the viscosity kernel's 1/r term is resolved near 0; the
    // Laplacian (a difference of two large terms there) is checked from r = 0.1 r_e on.
    let value_scale = kernel.value_f64(0.5 * re).abs() + 1.0 / re.powi(3);
    for s in radial_samples() {
        let r = s * re;
        let step = 1e-5 * r;
        let fd = (kernel.value_f64(r + step) - kernel.value_f64(r - step)) / (2.0 * step);
        let exact = kernel.derivative_f64(r);
        assert!(
            (fd - exact).abs() < 1e-7 * value_scale / re + 1e-7 * exact.abs(),
            "{name}: W'({s} r_e) = {exact}, finite difference {fd}"
        );
        if s >= 0.1 {
            let step = 1e-4 * r;
            let first = (kernel.value_f64(r + step) - kernel.value_f64(r - step)) / (2.0 * step);
            let second = (kernel.value_f64(r + step) - 2.0 * kernel.value_f64(r)
                + kernel.value_f64(r - step))
                / (step * step);
            let fd_laplacian = second + 2.0 * first / r;
            let laplacian = kernel.laplacian_f64(r);
            assert!(
                (fd_laplacian - laplacian).abs()
                    < 1e-5 * (value_scale / (re * re) + laplacian.abs()),
                "{name}: ∇²W({s} r_e) = {laplacian}, finite difference {fd_laplacian}"
            );
        }
        // The vector gradient is W' along the offset, in any direction.
        let dir = Vec3::new(-0.36, 0.48, 0.8);
        let g = kernel.gradient(dir * r as f32);
        let expected = dir * kernel.derivative(r as f32);
        assert!(
            (g - expected).length() <= 1e-5 * expected.length() + 1e-6 * (value_scale / re) as f32,
            "{name}: ∇W({s} r_e) = {g}, expected {expected}"
        );
    }

    // Divergence theorem for the shell ε < r < r_e: ∫ ∇²W dV = −4π ε² W'(ε). The panels are
    // r_e/64 wide and aligned with the cubic spline's break at r_e/2.
    let eps = 0.125 * re;
    let shell = integrate(eps, re, 56, |r| 4.0 * PI * r * r * kernel.laplacian_f64(r));
    let flux = -4.0 * PI * eps * eps * kernel.derivative_f64(eps);
    assert!(
        (shell - flux).abs() < 1e-9 * (flux.abs() + 1.0 / (re * re)),
        "{name}: ∫∇²W dV over the shell = {shell}, surface flux {flux}"
    );
}

macro_rules! generic_check {
    ($($test:ident: $kernel:ident),* $(,)?) => {$(
        #[test]
        fn $test() {
            for support_radius in [1e-3, 0.04, 1.0, 7.5] {
                check_kernel($kernel::new(support_radius));
            }
        }
    )*};
}

generic_check!(
    poly6_passes_the_generic_check: Poly6,
    spiky_passes_the_generic_check: Spiky,
    viscosity_passes_the_generic_check: Viscosity,
    cubic_spline_passes_the_generic_check: CubicSpline,
    wendland_c2_passes_the_generic_check: WendlandC2,
);

/// Relative agreement with a literal transcription of a paper formula.
fn assert_close(actual: f64, expected: f64, what: &str) {
    assert!(
        (actual - expected).abs() <= 1e-12 * expected.abs().max(1e-300),
        "{what}: {actual} vs {expected}"
    );
}

#[test]
fn poly6_is_eq_18_and_its_derivatives() {
    let re: f64 = 0.04;
    let kernel = Poly6::new(re);
    for s in radial_samples() {
        let r = s * re;
        let q = re * re - r * r;
        assert_close(
            kernel.value_f64(r),
            315.0 / (64.0 * PI * re.powi(9)) * q.powi(3),
            "W",
        );
        assert_close(
            kernel.laplacian_f64(r),
            -945.0 / (32.0 * PI * re.powi(9)) * q * (3.0 * re * re - 7.0 * r * r),
            "∇²W",
        );
        let r32 = r as f32;
        assert_eq!(kernel.value_from_squared(r32 * r32), kernel.value(r32));
        assert_close(
            kernel.value_from_squared_f64(r * r),
            kernel.value_f64(r),
            "W(r²)",
        );
    }
    assert_eq!(kernel.value_from_squared((re * re) as f32), 0.0);
}

#[test]
fn spiky_gradient_is_eq_19() {
    let re: f64 = 0.04;
    let kernel = Spiky::new(re);
    for s in radial_samples() {
        let r = s * re;
        assert_close(
            kernel.derivative_f64(r),
            -45.0 / (PI * re.powi(6)) * (re - r).powi(2),
            "∇W_spiky",
        );
    }
    // The gradient keeps its strength as r → 0 (the point of the spiky kernel).
    let near = kernel.gradient(Vec3::new(1e-6, 0.0, 0.0));
    let limit = -45.0 / (PI * re.powi(4));
    assert!(
        ((near.x as f64) - limit).abs() < 1e-3 * limit.abs(),
        "{near} vs {limit}"
    );
}

#[test]
fn viscosity_laplacian_is_eq_20_and_the_laplacian_of_its_w() {
    let re: f64 = 0.04;
    let kernel = Viscosity::new(re);
    for s in radial_samples() {
        let r = s * re;
        let stated = 45.0 / (PI * re.powi(6)) * (re - r);
        assert_close(kernel.laplacian_f64(r), stated, "∇²W_visc");
        assert!(kernel.laplacian(r as f32) > 0.0);
        // W of Müller et al. 2003 eq. 22, transcribed independently.
        let w = 15.0 / (2.0 * PI * re.powi(3))
            * (-(r.powi(3)) / (2.0 * re.powi(3)) + r * r / (re * re) + re / (2.0 * r) - 1.0);
        assert_close(kernel.value_f64(r), w, "W_visc");
        // ∇²W by a 3-D finite-difference stencil on W itself (not on the radial formula).
        let h = 2e-4 * r;
        let centre = glam::DVec3::new(0.6, 0.0, 0.8) * r;
        let w_at = |p: glam::DVec3| kernel.value_f64(p.length());
        let mut stencil = -6.0 * w_at(centre);
        for axis in [glam::DVec3::X, glam::DVec3::Y, glam::DVec3::Z] {
            stencil += w_at(centre + axis * h) + w_at(centre - axis * h);
        }
        let stencil = stencil / (h * h);
        assert!(
            (stencil - stated).abs() < 1e-4 * (45.0 / (PI * re.powi(5))) + 1e-3 * stated.abs(),
            "3-D stencil ∇²W_visc({s} r_e) = {stencil}, eq. 20 gives {stated}"
        );
    }
    assert_close(
        kernel.laplacian_f64(0.0),
        45.0 / (PI * re.powi(5)),
        "∇²W_visc(0)",
    );
    assert_eq!(
        kernel.value(0.0),
        f32::INFINITY,
        "W_visc is singular at 0 (documented)"
    );
}

#[test]
fn invalid_support_radii_are_rejected() {
    for bad in [0.0, -0.04, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(matches!(
            Poly6::try_new(bad),
            Err(KernelError::InvalidSupportRadius(_))
        ));
        assert!(Spiky::try_new(bad).is_err());
        assert!(Viscosity::try_new(bad).is_err());
        assert!(CubicSpline::try_new(bad).is_err());
        assert!(WendlandC2::try_new(bad).is_err());
    }
    let message = Poly6::try_new(-1.0).unwrap_err().to_string();
    assert!(
        message.contains("-1") && message.contains("> 0"),
        "{message}"
    );
}

#[test]
#[should_panic(expected = "support radius")]
fn new_panics_with_the_reason() {
    let _ = Spiky::new(0.0);
}

/// f32 agrees with f64 to `1e-5` relative, plus `1e-5` of the kernel's natural scale
/// `1/r_e^(3+order)` for values near a zero crossing.
fn assert_f32_matches(f32_value: f32, f64_value: f64, scale: f64, what: &str) {
    let diff = (f32_value as f64 - f64_value).abs();
    let tolerance = 1e-5 * f64_value.abs() + 1e-5 * scale;
    assert!(
        diff <= tolerance,
        "{what}: f32 {f32_value} vs f64 {f64_value}"
    );
}

fn check_precision<K: Kernel>(kernel: K, s: f64, direction: Vec3) {
    let re = kernel.support_radius_f64();
    // Feed both paths the same (f32-representable) distance.
    let r32 = (s * re) as f32;
    let r = r32 as f64;
    let name = format!("{kernel:?} at r = {r}");
    assert_f32_matches(
        kernel.value(r32),
        kernel.value_f64(r),
        10.0 / re.powi(3),
        &name,
    );
    assert_f32_matches(
        kernel.derivative(r32),
        kernel.derivative_f64(r),
        10.0 / re.powi(4),
        &name,
    );
    assert_f32_matches(
        kernel.laplacian(r32),
        kernel.laplacian_f64(r),
        100.0 / re.powi(5),
        &name,
    );
    let offset = direction * r32;
    let g = kernel.gradient(offset);
    let expected = kernel.derivative_f64(offset.length() as f64);
    let along = g.dot(direction) as f64;
    assert_f32_matches(along as f32, expected, 10.0 / re.powi(4), &name);
    assert!(g.cross(direction).length() as f64 <= 1e-5 * (along.abs() + 10.0 / re.powi(4)));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]
    #[test]
    fn f32_path_agrees_with_f64_path(
        log_radius in -3.0f64..1.0,
        s in 1e-3f64..1.2,
        theta in 0.0f64..PI,
        phi in 0.0f64..(2.0 * PI),
    ) {
        let re = 10f64.powf(log_radius);
        let direction = Vec3::new(
            (theta.sin() * phi.cos()) as f32,
            (theta.sin() * phi.sin()) as f32,
            theta.cos() as f32,
        ).normalize();
        check_precision(Poly6::new(re), s, direction);
        check_precision(Spiky::new(re), s, direction);
        check_precision(Viscosity::new(re), s, direction);
        check_precision(CubicSpline::new(re), s, direction);
        check_precision(WendlandC2::new(re), s, direction);
    }
}
