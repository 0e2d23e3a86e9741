//! Mesh walls baked on first use (`mesh = "…"` without `field`, sph-solver feature `bake`): the
//! first load bakes and caches, the second reuses the cache, an edited mesh is baked again, and
//! fluid dropped on the (low-res, coarse-cell) bunny stays out of it.

use std::path::{Path, PathBuf};

use sph_solver::{Scene, Simulation, mesh_bake_parameters, prepare_mesh_walls};
use wall_sdf::{BakedField, Sdf};

fn bunny() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/meshes/bunny.obj")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wallsph-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// The bunny (about 9.9 × 9.7 × 7.5 units, feet at y = 0) scaled to 0.2 m, on the floor of a tank,
/// with a slab of fluid 2 cm above its back.
const SCENE: &str = r#"
[fluid]
spacing = 0.02
viscosity = 5.0

[[fluid_block]]
min = [0.22, 0.21, 0.24]
max = [0.38, 0.27, 0.36]

[[wall]]
mesh = "bunny.obj"
scale = 0.02
translate = [0.3, 0.0, 0.3]

[[wall]]
box = { min = [0.0, 0.0, 0.0], max = [0.6, 0.5, 0.6] }
container = true
"#;

#[test]
fn a_mesh_wall_bakes_once_and_holds_the_fluid() {
    let dir = temp_dir("mesh-wall");
    std::fs::copy(bunny(), dir.join("bunny.obj")).expect("copy bunny");
    let path = dir.join("scene.toml");
    std::fs::write(&path, SCENE).expect("write scene");
    let scene = Scene::from_file(&path).expect("scene loads");

    // Rule: h = Δx/2, band = max(r_e, 0) + Δx for wall weights.
    let (cell, band) = mesh_bake_parameters(&scene);
    assert_eq!((cell, band), (0.01, 0.06));

    let first = prepare_mesh_walls(&scene).expect("bake");
    assert_eq!(first.len(), 1);
    assert!(!first[0].reused, "the first load bakes");
    assert!(first[0].field.starts_with(dir.join(".sdf-cache")));
    assert!(first[0].field.is_file());
    let second = prepare_mesh_walls(&scene).expect("cache");
    assert!(second[0].reused, "the second load hits the cache");
    assert_eq!(second[0].field, first[0].field);

    // The cached field is the placed bunny: its provenance records the scale and translation.
    let field = BakedField::read(&first[0].field).expect("cached field reads");
    let source = &field.data().provenance.sources[0];
    assert_eq!(source.scale, [0.02; 3]);
    assert_eq!(source.translation, [0.3, 0.0, 0.3]);

    let mut sim = Simulation::new(&scene).expect("simulation builds from the cache");
    assert!(
        prepare_mesh_walls(&scene).expect("cache")[0].reused,
        "Simulation::new did not rebake"
    );
    let spacing = scene.fluid.spacing;
    let support = scene.fluid.support_ratio * spacing;
    let epsilon = 0.1 * spacing;
    let mut closest = f32::MAX;
    let mut deepest = f32::MAX;
    while sim.time() < 0.2 {
        sim.step().expect("stable");
        for p in sim.positions() {
            let phi = field.distance(*p);
            closest = closest.min(phi);
            deepest = deepest.min(sim.wall_distance(*p));
        }
    }
    println!(
        "bunny: {} particles, closest to the bunny {closest:.4} m, min φ of all walls \
         {deepest:.4} m",
        sim.particle_count()
    );
    // The fluid reached the bunny (within the kernel support), and no particle is inside it.
    assert!(
        closest < support,
        "the fluid never reached the bunny ({closest} m)"
    );
    assert!(
        closest > -epsilon,
        "a particle is {closest} m inside the bunny"
    );
    assert!(
        deepest > -epsilon,
        "a particle is {deepest} m inside a wall"
    );

    // An edited mesh is baked again, under a new key.
    let mut text = std::fs::read_to_string(dir.join("bunny.obj")).expect("read copy");
    text.push_str("\n# edited\n");
    std::fs::write(dir.join("bunny.obj"), text).expect("edit copy");
    let third = prepare_mesh_walls(&scene).expect("rebake");
    assert!(!third[0].reused, "an edited mesh must be baked again");
    assert_ne!(third[0].field, first[0].field);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_missing_mesh_names_its_key_and_path() {
    let dir = temp_dir("mesh-missing");
    let text = SCENE.replace("bunny.obj", "no_such_bunny.obj");
    let err = Scene::from_toml_str(&text, &dir).expect_err("missing mesh is rejected");
    let message = err.to_string();
    assert!(
        message.contains("wall[0].mesh") && message.contains("no_such_bunny.obj"),
        "{message}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_file_that_is_not_a_mesh_names_its_key_and_path() {
    let dir = temp_dir("mesh-bad");
    std::fs::write(dir.join("bunny.obj"), [0xffu8, 0xfe, 0x00, 0x01]).expect("write junk");
    let scene = Scene::from_toml_str(SCENE, &dir).expect("the scene itself is valid");
    let err = Simulation::new(&scene)
        .err()
        .expect("a non-OBJ mesh is rejected");
    let message = err.to_string();
    assert!(
        message.contains("wall[0].mesh") && message.contains("bunny.obj"),
        "{message}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
