//! Criterion benches of wall-sdf: baked-field lookups (distance + normal at random band points,
//! owned and memory-mapped, against an analytic box) and a small bake.

use std::path::PathBuf;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use wall_sdf::{
    ContainerBox, FieldParams, MappedField, MeshSdf, MeshSource, MeshTransform, Sdf, SignMode,
};

fn bunny(size: f32) -> MeshSdf {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/meshes/bunny.obj");
    // The bunny's largest extent is 9.907 units (assets/meshes/README.md).
    let transform = MeshTransform {
        scale: Vec3::splat(size / 9.907),
        ..Default::default()
    };
    let source = MeshSource::load(&path, transform).expect("shipped bunny.obj");
    MeshSdf::new(&[source], SignMode::WindingNumber).expect("bunny mesh")
}

fn lookups(c: &mut Criterion) {
    let exact = bunny(1.0);
    let (cell, band) = (0.005, 0.02);
    let field = exact
        .bake(&FieldParams::new(cell, band), &|_, _| {})
        .expect("bake");
    let points = exact.band_samples(4096, band, 3);
    let path = std::env::temp_dir().join(format!("wall-sdf-bench-{}.sdf", std::process::id()));
    field.write(&path).expect("write field");
    let mapped = MappedField::open(&path).expect("map field");
    let tank = ContainerBox::from_min_max(Vec3::splat(-0.6), Vec3::splat(0.6)).expect("box");

    let mut group = c.benchmark_group("lookup distance+normal");
    group.throughput(Throughput::Elements(points.len() as u64));
    let mut run = |name: &str, sdf: &dyn Sdf| {
        group.bench_with_input(
            BenchmarkId::new(name, points.len()),
            &points,
            |b, points| {
                b.iter(|| {
                    let mut acc = 0.0f32;
                    for &p in points {
                        let (d, n) = sdf.distance_and_normal(p);
                        acc += d + n.x;
                    }
                    acc
                });
            },
        );
    };
    run("baked bunny 5 mm (owned)", &field);
    run("baked bunny 5 mm (memory map)", &mapped);
    run("analytic container box", &tank);
    run("exact mesh (parry + winding)", &exact);
    group.finish();
    drop(mapped);
    let _ = std::fs::remove_file(&path);
}

fn small_bake(c: &mut Criterion) {
    let exact = bunny(0.5);
    let mut group = c.benchmark_group("bake");
    group.sample_size(10);
    group.bench_function("bunny 0.5 m, cell 10 mm, band 30 mm", |b| {
        b.iter(|| {
            exact
                .bake(&FieldParams::new(0.01, 0.03), &|_, _| {})
                .expect("bake")
        });
    });
    group.finish();
}

criterion_group!(benches, lookups, small_bake);
criterion_main!(benches);
