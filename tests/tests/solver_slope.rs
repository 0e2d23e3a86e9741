//! Fluid on a 30° slope (issue 4, the paper's §4 motivation): a block slides down a plane inclined
//! by 30°. With wall weights the plane is flat in the field; boundary particles sample it as a
//! lattice staircase. Compared: the velocity component normal to the slope of the particles next
//! to it (within the support), RMS over the run — "noise", since a smooth flow along a flat slope
//! has none.

use sph_solver::glam::Vec3;
use sph_solver::{BoundaryMethod, FluidBlock, Scene, Simulation, Wall};

fn slope(method: BoundaryMethod) -> Scene {
    let mut scene = Scene::default();
    scene.fluid.spacing = 0.02;
    scene.fluid.viscosity = 5.0;
    scene.boundary.method = method;
    let (s, c) = (30f32.to_radians().sin(), 30f32.to_radians().cos());
    // The slope through (0, 0.6, 0) descending towards +x; the block sits on it and the lattice
    // points below the plane are removed at start-up.
    scene.walls.push(Wall::plane([0.0, 0.6, 0.0], [s, c, 0.0]));
    scene
        .walls
        .push(Wall::cuboid([0.0; 3], [1.6, 1.0, 0.2], true));
    scene
        .fluid_blocks
        .push(FluidBlock::new([0.02, 0.5, 0.0], [0.3, 0.75, 0.2]));
    scene
}

fn normal_noise(method: BoundaryMethod) -> (f32, usize) {
    let mut sim = Simulation::new(&slope(method)).expect("scene builds");
    let normal = Vec3::new(30f32.to_radians().sin(), 30f32.to_radians().cos(), 0.0);
    let point = Vec3::new(0.0, 0.6, 0.0);
    let support = sim.parameters().support_radius;
    let (mut sum, mut count) = (0.0f64, 0usize);
    let mut next = 0.05;
    while sim.time() < 0.4 {
        sim.advance_to(next).expect("stable");
        next += 0.01;
        for (p, v) in sim.positions().iter().zip(sim.velocities()) {
            let d = (*p - point).dot(normal);
            // Next to the slope, away from the tank's walls.
            if d < support && p.x > 0.1 && p.x < 1.0 && p.y > 0.1 {
                sum += f64::from(v.dot(normal)).powi(2);
                count += 1;
            }
        }
    }
    (((sum / count.max(1) as f64).sqrt()) as f32, count)
}

#[test]
fn wall_weights_flow_down_a_slope_with_less_normal_noise_than_boundary_particles() {
    let (weights, n_w) = normal_noise(BoundaryMethod::WallWeights);
    let (particles, n_p) = normal_noise(BoundaryMethod::Particles);
    println!(
        "slope-normal velocity RMS next to the slope: wall weights {weights:.4} m/s ({n_w} samples), \
         boundary particles {particles:.4} m/s ({n_p} samples)"
    );
    assert!(n_w > 100 && n_p > 100, "too few samples next to the slope");
    // The paper's claim (§4): a flat field gives a smooth flow, a particle staircase a bumpy
    // one. Bound: the wall-weight noise is below the boundary particles'.
    assert!(
        weights < particles,
        "wall weights {weights} vs particles {particles}"
    );
}
