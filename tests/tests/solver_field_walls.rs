//! Walls from baked distance fields (`field = "…"` in a scene): the field placed with `scale`
//! and `translate` matches the analytic shape it was sampled from, and fluid dropped on it does
//! not penetrate.

use sph_solver::glam::Vec3;
use sph_solver::{Scene, Simulation};
use wall_sdf::{ContainerBox, FieldParams, Provenance, Sdf, Sphere, sample_field};

#[test]
fn a_baked_sphere_placed_by_the_scene_holds_the_fluid() {
    // A unit ball baked at the origin; the scene scales it to r = 0.15 m and moves it.
    let ball = Sphere::new(Vec3::ZERO, 1.0).expect("ball");
    let params = FieldParams::new(0.05, 0.4);
    let provenance = Provenance {
        baker_version: wall_sdf::VERSION.to_string(),
        sign_mode: "analytic".into(),
        sources: Vec::new(),
    };
    let field = sample_field(
        &ball,
        Vec3::splat(-1.0),
        Vec3::splat(1.0),
        &params,
        provenance,
        &|_, _| {},
    )
    .expect("sample");
    let dir = std::env::temp_dir().join(format!("wallsph-solver-field-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    field.write(&dir.join("ball.sdf")).expect("write field");
    let scene_text = r#"
[fluid]
spacing = 0.02
viscosity = 5.0

[[fluid_block]]
min = [0.3, 0.45, 0.2]
max = [0.5, 0.55, 0.4]

[[wall]]
field = "ball.sdf"
scale = 0.15
translate = [0.4, 0.2, 0.3]

[[wall]]
box = { min = [0.0, 0.0, 0.0], max = [0.8, 0.8, 0.6] }
container = true
"#;
    let path = dir.join("scene.toml");
    std::fs::write(&path, scene_text).expect("write scene");
    let scene = Scene::from_file(&path).expect("scene loads");
    let mut sim = Simulation::new(&scene).expect("scene builds");

    // The placed field against the exact placed ball, near its surface (within the band).
    let exact = Sphere::new(Vec3::new(0.4, 0.2, 0.3), 0.15).expect("ball");
    let tank = ContainerBox::from_min_max(Vec3::ZERO, Vec3::new(0.8, 0.8, 0.6)).expect("tank");
    let mut worst: f32 = 0.0;
    for i in 0..40 {
        let dir = Vec3::new(
            (i as f32 * 0.7).cos(),
            (i as f32 * 1.3).sin(),
            (i as f32 * 0.4).cos(),
        )
        .normalize();
        for r in [0.16f32, 0.18, 0.2] {
            let p = Vec3::new(0.4, 0.2, 0.3) + dir * r;
            let expected = exact.distance(p).min(tank.distance(p));
            worst = worst.max((sim.wall_distance(p) - expected).abs());
        }
    }
    // Trilinear interpolation error of a unit ball sampled at h = 0.05, scaled by 0.15: of order
    // h²/(8R) · 0.15 ≈ 5e-5 m (measured ≈ 9e-5 m); bound 1 mm, a twentieth of the spacing.
    assert!(
        worst < 1e-3,
        "placed field differs from the ball by {worst} m"
    );

    let mut min_phi = f32::MAX;
    while sim.time() < 0.3 {
        sim.step().expect("stable");
        for p in sim.positions() {
            min_phi = min_phi.min(exact.distance(*p));
        }
    }
    println!("baked ball: field error {worst:.2e} m, min distance to the ball {min_phi:.5} m");
    // No particle inside the ball (beyond a tenth of a spacing).
    assert!(min_phi > -0.002, "penetration to {min_phi}");
}
