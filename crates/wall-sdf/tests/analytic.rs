//! Analytic shapes and combinations against independent reference formulas: exact distances,
//! unit normals equal to the finite-difference gradient, and the sign convention (φ > 0 in fluid).

use glam::{Quat, Vec3};
use proptest::prelude::*;
use wall_sdf::{
    Capsule, Complement, ContainerBox, Cylinder, Intersection, Plane, Sdf, SolidBox, Sphere,
    Transformed, Union, finite_difference_normal,
};

fn vec3(range: f32) -> impl Strategy<Value = Vec3> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// Reference signed distance to the axis-aligned box `min..max` written from its definition:
/// outside, the distance to the clamped (closest) point; inside, minus the distance to the
/// nearest face.
fn box_reference(p: Vec3, min: Vec3, max: Vec3) -> f32 {
    let closest = p.clamp(min, max);
    if closest != p {
        (p - closest).length()
    } else {
        let to_faces = (p - min).min(max - p);
        -to_faces.min_element()
    }
}

/// Reference distance from `p` to the segment `a..b` by dense sampling of the segment
/// (error ≤ half the sample spacing).
fn segment_distance_sampled(p: Vec3, a: Vec3, b: Vec3, samples: usize) -> f32 {
    (0..=samples)
        .map(|k| (p - a.lerp(b, k as f32 / samples as f32)).length())
        .fold(f32::INFINITY, f32::min)
}

/// Reference signed distance to a capped cylinder from the closest point of the solid (outside)
/// and the nearest of the lateral surface and the two caps (inside).
fn cylinder_reference(p: Vec3, a: Vec3, b: Vec3, radius: f32) -> f32 {
    let axis = (b - a).normalize();
    let length = (b - a).length();
    let t = (p - a).dot(axis);
    let radial = (p - a) - axis * t;
    let rho = radial.length();
    let inside = (0.0..=length).contains(&t) && rho <= radius;
    if inside {
        -(radius - rho).min(t).min(length - t)
    } else {
        let tc = t.clamp(0.0, length);
        let rc = rho.min(radius);
        ((t - tc).powi(2) + (rho - rc).powi(2)).sqrt()
    }
}

/// Asserts the normal contract where the field is smooth: unit length, equal to the
/// finite-difference gradient, and — where the field is an exact distance (`exact`) — the foot
/// `p - φ n` lies on the surface.
fn check_normal(sdf: &dyn Sdf, p: Vec3) -> Result<(), TestCaseError> {
    check_normal_where(sdf, p, true)
}

fn check_normal_where(sdf: &dyn Sdf, p: Vec3, exact: bool) -> Result<(), TestCaseError> {
    let (d, n) = sdf.distance_and_normal(p);
    prop_assert!(
        (n.length() - 1.0).abs() < 1e-5,
        "normal {n} not unit at {p}"
    );
    prop_assert!((d - sdf.distance(p)).abs() <= 1e-6 * (1.0 + d.abs()));
    prop_assert!((n - sdf.normal(p)).length() < 1e-6);
    let step = 2e-4;
    let raw = Vec3::new(
        sdf.distance(p + Vec3::X * step) - sdf.distance(p - Vec3::X * step),
        sdf.distance(p + Vec3::Y * step) - sdf.distance(p - Vec3::Y * step),
        sdf.distance(p + Vec3::Z * step) - sdf.distance(p - Vec3::Z * step),
    ) / (2.0 * step);
    // |∇φ| = 1 where φ is smooth; a shorter difference quotient means a kink (medial axis,
    // box edge) lies within one step, where the gradient is not defined.
    // Also skip points within a few steps of a kink, where the difference quotient is biased.
    // (Two step sizes agree only where the field is smooth over both.)
    let fd = finite_difference_normal(sdf, p, step);
    let kink_free = (raw.length() - 1.0).abs() < 1e-3
        && fd.angle_between(finite_difference_normal(sdf, p, 5.0 * step)) < 2e-3;
    if kink_free {
        // f32 rounding of the distances bounds the quotient's accuracy at ~1e-7 / step.
        prop_assert!(
            n.angle_between(fd) < 3e-3,
            "normal {n} vs finite difference {fd} at {p}"
        );
    }
    if kink_free && exact {
        // Closest-point property of an exact distance field.
        let foot = p - d * n;
        prop_assert!(
            sdf.distance(foot).abs() < 2e-5,
            "foot {foot} of {p} not on surface"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn plane_is_signed_height(p in vec3(3.0), n in vec3(1.0), q in vec3(1.0)) {
        prop_assume!(n.length() > 0.1);
        let plane = Plane::new(n, q).unwrap();
        let expected = (p - q).dot(n.normalize());
        prop_assert!((plane.distance(p) - expected).abs() < 1e-5);
        check_normal(&plane, p)?;
    }

    #[test]
    fn solid_and_container_box_match_reference(p in vec3(2.0), c in vec3(0.5), h in vec3(1.0)) {
        let half = h.abs() + Vec3::splat(0.05);
        let (min, max) = (c - half, c + half);
        let solid = SolidBox::from_min_max(min, max).unwrap();
        let container = ContainerBox::from_min_max(min, max).unwrap();
        let expected = box_reference(p, min, max);
        prop_assert!((solid.distance(p) - expected).abs() < 1e-5, "{} vs {expected}", solid.distance(p));
        prop_assert!((container.distance(p) + expected).abs() < 1e-5);
        check_normal(&solid, p)?;
        check_normal(&container, p)?;
    }

    #[test]
    fn sphere_matches_reference(p in vec3(2.0), c in vec3(0.5), r in 0.05f32..1.0) {
        let sphere = Sphere::new(c, r).unwrap();
        prop_assert!((sphere.distance(p) - ((p - c).length() - r)).abs() < 1e-5);
        check_normal(&sphere, p)?;
    }

    #[test]
    fn capsule_matches_sampled_segment(p in vec3(2.0), a in vec3(0.7), b in vec3(0.7), r in 0.05f32..0.5) {
        let capsule = Capsule::new(a, b, r).unwrap();
        let samples = 4000;
        let expected = segment_distance_sampled(p, a, b, samples) - r;
        let tolerance = 0.5 * (b - a).length() / samples as f32 + 1e-5;
        prop_assert!(capsule.distance(p) <= expected + 1e-5);
        prop_assert!(capsule.distance(p) >= expected - tolerance);
        check_normal(&capsule, p)?;
    }

    #[test]
    fn cylinder_matches_reference(p in vec3(2.0), a in vec3(0.7), b in vec3(0.7), r in 0.05f32..0.5) {
        prop_assume!((b - a).length() > 0.05);
        let cylinder = Cylinder::new(a, b, r).unwrap();
        let expected = cylinder_reference(p, a, b, r);
        prop_assert!((cylinder.distance(p) - expected).abs() < 2e-5, "{} vs {expected}", cylinder.distance(p));
        check_normal(&cylinder, p)?;
    }

    #[test]
    fn transformed_box_is_rotated_box(p in vec3(2.0), axis in vec3(1.0), angle in -3.0f32..3.0, t in vec3(1.0)) {
        prop_assume!(axis.length() > 0.1);
        let rotation = Quat::from_axis_angle(axis.normalize(), angle);
        let local = SolidBox::from_min_max(Vec3::new(-0.3, -0.2, -0.1), Vec3::new(0.3, 0.2, 0.1)).unwrap();
        let moved = Transformed::new(local, rotation, t).unwrap();
        let expected = local.distance(rotation.inverse() * (p - t));
        prop_assert!((moved.distance(p) - expected).abs() < 1e-5);
        check_normal(&moved, p)?;
    }

    #[test]
    fn tank_with_ball_is_min_of_parts(p in vec3(1.2)) {
        let tank = ContainerBox::from_min_max(Vec3::splat(-1.0), Vec3::splat(1.0)).unwrap();
        let ball = Sphere::new(Vec3::new(0.2, -0.5, 0.0), 0.3).unwrap();
        let walls = Union::new(vec![Box::new(tank) as Box<dyn Sdf>, Box::new(ball)]).unwrap();
        let expected = tank.distance(p).min(ball.distance(p));
        prop_assert_eq!(walls.distance(p), expected);
        // In the fluid the union is the exact distance to the nearest wall.
        let in_fluid = p.abs().max_element() < 1.0 && (p - Vec3::new(0.2, -0.5, 0.0)).length() > 0.3;
        prop_assert_eq!(walls.distance(p) > 0.0, in_fluid);
        check_normal_where(&walls, p, in_fluid)?;
    }

    #[test]
    fn intersection_and_complement(p in vec3(1.5)) {
        let a = Sphere::new(Vec3::new(-0.2, 0.0, 0.0), 0.5).unwrap();
        let b = Sphere::new(Vec3::new(0.2, 0.0, 0.0), 0.5).unwrap();
        let lens = Intersection::new(vec![a, b]).unwrap();
        prop_assert_eq!(lens.distance(p), a.distance(p).max(b.distance(p)));
        prop_assert_eq!(lens.distance(p) < 0.0, a.distance(p) < 0.0 && b.distance(p) < 0.0);
        let tank = Complement(a);
        let (d, n) = tank.distance_and_normal(p);
        prop_assert_eq!(d, -a.distance(p));
        prop_assert!((n + a.normal(p)).length() < 1e-6);
        check_normal_where(&lens, p, lens.distance(p) < 0.0)?;
        check_normal(&tank, p)?;
    }
}

#[test]
fn sign_convention_positive_in_fluid() {
    let floor = Plane::new(Vec3::Y, Vec3::ZERO).unwrap();
    assert_eq!(floor.distance(Vec3::new(3.0, 0.25, -1.0)), 0.25);
    assert_eq!(floor.distance(Vec3::new(0.0, -0.5, 0.0)), -0.5);
    let tank = ContainerBox::from_min_max(Vec3::ZERO, Vec3::new(2.0, 1.0, 1.0)).unwrap();
    let (d, n) = tank.distance_and_normal(Vec3::new(1.0, 0.1, 0.5));
    assert!((d - 0.1).abs() < 1e-6);
    assert_eq!(n, Vec3::Y, "the floor's normal points up, into the fluid");
    let ball = Sphere::new(Vec3::ZERO, 1.0).unwrap();
    assert!((ball.distance(Vec3::new(0.0, 0.0, 2.0)) - 1.0).abs() < 1e-6);
    assert_eq!(ball.normal(Vec3::new(0.0, 0.0, 2.0)), Vec3::Z);
    // Degenerate points still get a unit normal.
    assert!((ball.normal(Vec3::ZERO).length() - 1.0).abs() < 1e-6);
    let cyl = Cylinder::new(Vec3::ZERO, Vec3::X, 0.5).unwrap();
    assert!((cyl.normal(Vec3::new(0.5, 0.0, 0.0)).length() - 1.0).abs() < 1e-6);
}

#[test]
fn invalid_shapes_are_errors_naming_the_fault() {
    let e = Sphere::new(Vec3::ZERO, -1.0).unwrap_err().to_string();
    assert!(
        e.contains("sphere") && e.contains("radius") && e.contains("-1"),
        "{e}"
    );
    let e = Plane::new(Vec3::ZERO, Vec3::ZERO).unwrap_err().to_string();
    assert!(e.contains("plane") && e.contains("normal"), "{e}");
    let e = SolidBox::from_min_max(Vec3::ONE, Vec3::ZERO)
        .unwrap_err()
        .to_string();
    assert!(e.contains("max corner"), "{e}");
    assert!(Cylinder::new(Vec3::ONE, Vec3::ONE, 0.1).is_err());
    assert!(Capsule::new(Vec3::NAN, Vec3::ONE, 0.1).is_err());
    assert!(Union::<Sphere>::new(vec![]).is_err());
    assert!(
        Transformed::new(
            Sphere::new(Vec3::ZERO, 1.0).unwrap(),
            Quat::from_xyzw(0.0, 0.0, 0.0, 0.0),
            Vec3::ZERO
        )
        .is_err()
    );
}

#[test]
fn a_plane_says_it_is_one_and_other_shapes_do_not() {
    let plane = Plane::new(Vec3::new(0.0, 2.0, 0.0), Vec3::new(0.0, 0.3, 0.0)).unwrap();
    let (normal, offset) = plane.as_plane().expect("a plane is a plane");
    for p in [
        Vec3::ZERO,
        Vec3::new(1.0, -2.0, 0.5),
        Vec3::new(-3.0, 7.0, 2.0),
    ] {
        assert!((normal.dot(p) - offset - plane.distance(p)).abs() < 1e-6);
    }
    // Through the pointer types the solver stores parts in.
    let shared: std::sync::Arc<dyn Sdf> = std::sync::Arc::new(plane);
    assert_eq!(shared.as_plane(), Some((normal, offset)));
    let boxed: Box<dyn Sdf> = Box::new(shared);
    assert_eq!(boxed.as_plane(), Some((normal, offset)));
    let container = ContainerBox::from_min_max(Vec3::ZERO, Vec3::ONE).unwrap();
    assert_eq!(container.as_plane(), None);
    assert_eq!(Sphere::new(Vec3::ZERO, 1.0).unwrap().as_plane(), None);
}
