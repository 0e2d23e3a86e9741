//! Monaghan's artificial viscosity between the fluid and a wall at rest: the wall-weight model's
//! tabulated term (distance × direction of motion, with the approach switch) against the
//! boundary-particle model's pair sum over a literal lattice of wall particles, averaged over
//! the particle's lateral position (the wall-weight lattice construction is that average).

use std::sync::Arc;

use sph_kernels::{Poly6, Spiky, Viscosity};
use sph_solver::glam::Vec3;
use sph_solver::{Boundary, FluidConstants, FluidState, ParticleBoundary, WallWeightBoundary};
use wall_sdf::{Plane, Sdf, Sphere, Union};
use wall_weights::{ArtificialViscosityTable, WallWeightTable, WeightMethod};

const SPACING: f32 = 0.02;
const SUPPORT: f32 = 2.0 * SPACING;

fn constants() -> FluidConstants {
    FluidConstants {
        mass: 8.0,
        rest_density: 1000.0,
        viscosity: 0.0,
        support_radius: SUPPORT,
        gradient_correction: 1.0,
        gravity: Vec3::ZERO,
        // α c h for α = 0.05, c = 20 m/s, h = r_e/2.
        artificial_viscosity_scale: 0.05 * 20.0 * 0.5 * SUPPORT,
    }
}

fn softening() -> f64 {
    let h = 0.5 * f64::from(SUPPORT);
    0.01 * h * h
}

/// The floor y = 0 as a wall-weight boundary (no mirrored pressure, μ = 0: only the
/// artificial viscosity acts), with the table built as the solver builds it.
fn wall_weights() -> WallWeightBoundary {
    let field: Arc<dyn Sdf> = Arc::new(Plane::new(Vec3::Y, Vec3::ZERO).unwrap());
    wall_weights_of(Arc::clone(&field), vec![field])
}

/// The wall weights (lattice table, artificial viscosity) of `parts`, whose union is `field`.
fn wall_weights_of(field: Arc<dyn Sdf>, parts: Vec<Arc<dyn Sdf>>) -> WallWeightBoundary {
    let re = f64::from(SUPPORT);
    let (poly6, spiky) = (Poly6::new(re), Spiky::new(re));
    let table = WallWeightTable::build_with_gradient(
        &poly6,
        &Viscosity::new(re),
        &spiky,
        f64::from(SPACING),
        WeightMethod::Lattice,
        1000,
    )
    .unwrap();
    let artificial =
        ArtificialViscosityTable::build(&poly6, &spiky, f64::from(SPACING), softening()).unwrap();
    assert!(
        artificial.accuracy() < 5e-3,
        "table error {}",
        artificial.accuracy()
    );
    WallWeightBoundary::new(field, parts, table, constants(), false)
        .with_artificial_viscosity(artificial)
}

/// The floor plane and nine balls resting on it (ten parts: a plane, fields behind the trait,
/// and parts past the eighth, which the candidates' part masks do not cover).
fn floor_and_balls() -> WallWeightBoundary {
    let mut parts: Vec<Arc<dyn Sdf>> = vec![Arc::new(Plane::new(Vec3::Y, Vec3::ZERO).unwrap())];
    for k in 0..9 {
        let (a, b) = ((k % 3) as f32, (k / 3) as f32);
        let center = Vec3::new(0.02 + 0.08 * a, 0.03, 0.02 + 0.08 * b);
        parts.push(Arc::new(Sphere::new(center, 0.02).unwrap()));
    }
    let union: Arc<dyn Sdf> = Arc::new(Union::new(parts.clone()).unwrap());
    wall_weights_of(union, parts)
}

/// Wall particles on the lattice below y = 0 (layers at −(k + ½)Δx), wide enough for every
/// probe position.
fn wall_particles() -> ParticleBoundary {
    let mut positions = Vec::new();
    for k in 0..4 {
        for a in -6..=6 {
            for b in -6..=6 {
                positions.push(Vec3::new(
                    a as f32 * SPACING,
                    -(k as f32 + 0.5) * SPACING,
                    b as f32 * SPACING,
                ));
            }
        }
    }
    ParticleBoundary::new(positions, constants()).unwrap()
}

fn acceleration(boundary: &mut dyn Boundary, x: Vec3, v: Vec3) -> Vec3 {
    let positions = [x];
    boundary.update(&positions);
    let mut a = [Vec3::ZERO];
    boundary.add_acceleration(
        FluidState {
            positions: &positions,
            velocities: &[v],
            densities: &[1000.0],
            pressures: &[0.0],
        },
        &mut a,
    );
    a[0]
}

#[test]
fn wall_weight_artificial_viscosity_is_the_lateral_average_of_the_particle_sum() {
    let mut ww = wall_weights();
    let mut bp = wall_particles();
    let offsets = 24;
    let mut worst = 0.0f32;
    let speed = 2.0;
    let braking = acceleration(
        &mut ww,
        Vec3::new(0.0, 0.5 * SPACING, 0.0),
        -Vec3::Y * speed,
    );
    assert!(
        braking.y > 0.0 && braking.x.abs() < 1e-6 * braking.y,
        "{braking}"
    );
    for d in [0.1, 0.5, 1.0, 1.4] {
        for angle in [0.0f32, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0] {
            // Angle from straight into the wall (0°) to straight away from it (180°), in x–y.
            let (s, c) = angle.to_radians().sin_cos();
            let v = Vec3::new(s, -c, 0.0) * speed;
            let x = Vec3::new(0.0, d * SPACING, 0.0);
            let tabulated = acceleration(&mut ww, x, v);
            let mut mean = Vec3::ZERO;
            for i in 0..offsets {
                for j in 0..offsets {
                    let o = |k: usize| (k as f32 + 0.5) / offsets as f32 * SPACING;
                    let shifted = x + Vec3::new(o(i), 0.0, o(j));
                    mean += acceleration(&mut bp, shifted, v) / (offsets * offsets) as f32;
                }
            }
            let err = (tabulated - mean).length() / braking.length();
            worst = worst.max(err);
            assert!(
                err < 5e-3,
                "d = {d}Δx, {angle}° from the normal: wall weights {tabulated}, particles {mean}"
            );
            if angle == 180.0 {
                assert_eq!(tabulated, Vec3::ZERO, "moving away from the wall: no term");
            }
            if angle == 90.0 {
                // Sliding along the wall: drag against the motion and lift off the wall.
                assert!(tabulated.x < 0.0 && tabulated.y > 0.0, "{tabulated}");
            }
        }
    }
    println!("worst |wall weights − mean of particles| = {worst:.2e} of the braking at d_rest");
}

/// `boundary.artificial_viscosity = false` turns the wall term off for both models, and α = 0
/// builds no table.
#[test]
fn the_wall_term_follows_the_scene_switch() {
    use sph_solver::{BoundaryMethod, FluidBlock, Scene, Simulation, Wall};
    for method in [BoundaryMethod::WallWeights, BoundaryMethod::Particles] {
        let run = |on: bool| {
            let mut scene = Scene::default();
            scene.fluid.spacing = SPACING;
            scene.fluid.viscosity = 0.0;
            scene.boundary.method = method;
            scene.boundary.artificial_viscosity = Some(on);
            scene
                .fluid_blocks
                .push(FluidBlock::new([0.0; 3], [0.1, 0.1, 0.1]));
            scene
                .walls
                .push(Wall::cuboid([0.0; 3], [0.4, 0.3, 0.1], true));
            let mut sim = Simulation::new(&scene).unwrap();
            sim.advance_to(0.1).unwrap();
            sim.velocities().to_vec()
        };
        let (on, off) = (run(true), run(false));
        assert!(
            on.iter().zip(&off).any(|(a, b)| a != b),
            "{method:?}: the switch changes nothing"
        );
    }
}

/// A block of fluid sliding along a floor (a plane, nothing else): with free-slip walls every
/// wall force is normal to the floor, so the momentum along it is kept (μ = 0; the fluid's own
/// artificial viscosity conserves momentum); with the walls' artificial viscosity the floor
/// drags the block. Measured after 0.05 s from 1 m/s: 1.00000 and 0.98219 m/s.
#[test]
fn the_wall_term_drags_a_block_sliding_on_a_floor() {
    use sph_solver::{FluidBlock, Scene, Simulation, Wall};
    let slide = |on: bool| {
        let mut scene = Scene::default();
        scene.fluid.spacing = SPACING;
        scene.fluid.viscosity = 0.0;
        scene.boundary.artificial_viscosity = Some(on);
        let mut block = FluidBlock::new([0.0; 3], [0.12, 0.06, 0.12]);
        block.velocity = [1.0, 0.0, 0.0];
        scene.fluid_blocks.push(block);
        scene.walls.push(Wall::plane([0.0; 3], [0.0, 1.0, 0.0]));
        let mut sim = Simulation::new(&scene).unwrap();
        sim.advance_to(0.05).unwrap();
        let v = sim.velocities();
        v.iter().map(|v| f64::from(v.x)).sum::<f64>() / v.len() as f64
    };
    let (free, dragged) = (slide(false), slide(true));
    println!(
        "mean along-floor speed after 0.05 s: free-slip {free:.5}, with the wall term {dragged:.5} m/s"
    );
    assert!(
        (free - 1.0).abs() < 1e-3,
        "free-slip floor changed the momentum: {free}"
    );
    assert!(
        dragged < free - 0.005,
        "the floor does not drag: {dragged} vs {free}"
    );
}

/// Between `refresh_candidates` calls the wall weights gather contacts only for the candidates
/// they kept (particles within the support plus twice the reach of the wall): after every
/// particle moves less than the reach — some of them from beyond the support into it — the
/// densities, accelerations and eq. 26 results equal those of a model that looks at every
/// particle, bit for bit: for a plane, and for a plane with nine balls (fields behind the
/// trait, and parts past the eighth, which the candidates' masks do not cover).
#[test]
fn wall_weight_candidates_give_the_results_of_a_full_lookup() {
    let reach = 0.1 * SUPPORT;
    let mut state = 0x9e37_79b9_u32;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state as f32 / u32::MAX as f32
    };
    // Heights from just above the floor to well beyond the support.
    let before: Vec<Vec3> = (0..2000)
        .map(|k| {
            let y = 0.2 * SPACING + 1.6 * SUPPORT * (k as f32 / 2000.0);
            Vec3::new(next() * 0.2, y, next() * 0.2)
        })
        .collect();
    let after: Vec<Vec3> = before
        .iter()
        .map(|x| {
            let d = Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5).normalize_or_zero();
            *x + d * (0.99 * reach * next())
        })
        .map(|x| Vec3::new(x.x, x.y.max(0.1 * SPACING), x.z))
        .collect();
    let entering = before
        .iter()
        .zip(&after)
        .filter(|(b, a)| b.y >= SUPPORT && a.y < SUPPORT)
        .count();
    assert!(entering > 0, "some particles move into the support");
    let velocities: Vec<Vec3> = (0..after.len())
        .map(|_| Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5))
        .collect();
    let densities = vec![1001.0; after.len()];
    let pressures = vec![50.0; after.len()];
    let run = |boundary: &mut WallWeightBoundary| {
        boundary.update(&after);
        let mut rho = densities.clone();
        boundary.add_density(&after, &mut rho);
        let mut a = vec![Vec3::ZERO; after.len()];
        boundary.add_acceleration(
            FluidState {
                positions: &after,
                velocities: &velocities,
                densities: &densities,
                pressures: &pressures,
            },
            &mut a,
        );
        let (mut x, mut v) = (after.clone(), velocities.clone());
        let push = boundary.constrain_to_walls(1e-4, &mut x, &mut v);
        (rho, a, x, v, push)
    };
    let walls = [
        ("a floor plane", wall_weights as fn() -> WallWeightBoundary),
        ("a floor and nine balls", floor_and_balls),
    ];
    for (what, walls) in walls {
        let mut candidates = walls();
        candidates.refresh_candidates(&before, reach);
        let with = run(&mut candidates);
        let without = run(&mut walls());
        assert!(with.0 == without.0, "{what}: densities");
        assert!(with.1 == without.1, "{what}: accelerations");
        assert!(with.2 == without.2 && with.3 == without.3, "{what}: eq. 26");
        assert_eq!(with.4, without.4, "{what}");
        assert!(with.0.iter().zip(&densities).any(|(a, b)| a != b), "{what}");
    }
}
