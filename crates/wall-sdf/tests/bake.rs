//! The mesh baker on procedural meshes (boxes, an L-shaped prism with a concave edge, a sharp
//! wedge, self-intersecting boxes, a thin slab, an open sheet), on the low-res bunny, and on
//! bad input. The universal bound: trilinear interpolation of exact node values of any
//! 1-Lipschitz φ errs by at most the weighted mean distance to the cell's corners,
//! ≤ √(Σ fᵢ(1−fᵢ)) h ≤ (√3/2) h; smooth regions do much better (O(h²)).
#![cfg(feature = "bake")]

use std::path::PathBuf;
use std::sync::OnceLock;

use glam::{DVec3, Quat, Vec3};
use proptest::prelude::*;
use wall_sdf::{
    BakedField, FieldParams, MappedField, MeshSdf, MeshSource, MeshTransform, Sdf, SdfError,
    SignMode, SolidBox, TriangleMesh, Union, measure_error,
};

const H: f32 = 0.02;
const BAND: f32 = 0.06;
/// (√3/2) h plus f32 rounding.
const LIPSCHITZ_BOUND: f32 = 0.866_026 * H + 2e-5;

fn box_mesh(min: DVec3, max: DVec3) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let vertices = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 == 1 { max.x } else { min.x },
                if i & 2 == 2 { max.y } else { min.y },
                if i & 4 == 4 { max.z } else { min.z },
            )
        })
        .collect();
    let triangles = vec![
        [0, 4, 6],
        [0, 6, 2],
        [1, 3, 7],
        [1, 7, 5],
        [0, 1, 5],
        [0, 5, 4],
        [2, 6, 7],
        [2, 7, 3],
        [0, 2, 3],
        [0, 3, 1],
        [4, 5, 7],
        [4, 7, 6],
    ];
    (vertices, triangles)
}

/// Extrudes a counter-clockwise polygon in xy from z0 to z1, with the given cap triangulation.
fn prism(
    polygon: &[(f64, f64)],
    cap: &[[u32; 3]],
    z0: f64,
    z1: f64,
) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let n = polygon.len() as u32;
    let mut vertices: Vec<DVec3> = polygon.iter().map(|&(x, y)| DVec3::new(x, y, z0)).collect();
    vertices.extend(polygon.iter().map(|&(x, y)| DVec3::new(x, y, z1)));
    let mut triangles = Vec::new();
    for i in 0..n {
        let j = (i + 1) % n;
        triangles.push([i, j, j + n]);
        triangles.push([i, j + n, i + n]);
    }
    for t in cap {
        triangles.push([t[0] + n, t[1] + n, t[2] + n]);
        triangles.push([t[0], t[2], t[1]]);
    }
    (vertices, triangles)
}

fn source(
    label: &str,
    (v, t): (Vec<DVec3>, Vec<[u32; 3]>),
    transform: MeshTransform,
) -> MeshSource {
    MeshSource::procedural(label, TriangleMesh::new(label, v, t).unwrap(), transform).unwrap()
}

fn uniform_points(lo: Vec3, hi: Vec3, count: usize, seed: u32) -> Vec<Vec3> {
    // A low-discrepancy (R3) sequence: deterministic and space-filling.
    let g = 1.220_744_1_f64;
    let a = [1.0 / g, 1.0 / (g * g), 1.0 / (g * g * g)];
    (0..count)
        .map(|k| {
            let k = (k as u32 + seed) as f64;
            let f = |i: usize| ((0.5 + a[i] * k) % 1.0) as f32;
            lo + (hi - lo) * Vec3::new(f(0), f(1), f(2))
        })
        .collect()
}

#[test]
fn box_mesh_is_exact_and_baked_within_bound() {
    let (lo, hi) = (DVec3::new(-0.3, -0.2, -0.1), DVec3::new(0.2, 0.25, 0.15));
    let analytic = SolidBox::from_min_max(lo.as_vec3(), hi.as_vec3()).unwrap();
    for sign in [SignMode::PseudoNormal, SignMode::WindingNumber] {
        let exact = MeshSdf::new(
            &[source("box", box_mesh(lo, hi), MeshTransform::default())],
            sign,
        )
        .unwrap();
        let field = exact.bake(&FieldParams::new(H, BAND), &|_, _| {}).unwrap();
        for p in uniform_points(Vec3::splat(-0.45), Vec3::splat(0.4), 4000, 0) {
            let a = analytic.distance(p);
            assert!(
                (exact.distance(p) - a).abs() < 1e-5,
                "{sign:?}: mesh {} vs box {a} at {p}",
                exact.distance(p)
            );
            let d = field.distance(p);
            if a.abs() <= BAND {
                assert!(
                    (d - a).abs() <= LIPSCHITZ_BOUND,
                    "{sign:?}: baked {d} vs {a} at {p}"
                );
            } else {
                assert!(
                    (d.abs() - BAND).abs() <= LIPSCHITZ_BOUND && d.signum() == a.signum(),
                    "{d} vs {a} at {p}"
                );
            }
        }
        let w = exact.winding_number(Vec3::ZERO);
        if sign == SignMode::WindingNumber {
            assert!((w.unwrap() - 1.0).abs() < 1e-9, "{w:?}");
            assert!(exact.winding_number(Vec3::splat(0.35)).unwrap().abs() < 1e-3);
        }
    }
}

#[test]
fn concave_l_prism_and_sharp_wedge() {
    let l = [
        (0.0, 0.0),
        (0.4, 0.0),
        (0.4, 0.2),
        (0.2, 0.2),
        (0.2, 0.4),
        (0.0, 0.4),
    ];
    let l_cap = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]];
    let exact = MeshSdf::new(
        &[source(
            "L",
            prism(&l, &l_cap, 0.0, 0.3),
            MeshTransform::default(),
        )],
        SignMode::WindingNumber,
    )
    .unwrap();
    let reference = Union::new(vec![
        SolidBox::from_min_max(Vec3::ZERO, Vec3::new(0.4, 0.2, 0.3)).unwrap(),
        SolidBox::from_min_max(Vec3::ZERO, Vec3::new(0.2, 0.4, 0.3)).unwrap(),
    ])
    .unwrap();
    let field = exact.bake(&FieldParams::new(H, BAND), &|_, _| {}).unwrap();
    for p in uniform_points(Vec3::splat(-0.1), Vec3::splat(0.5), 6000, 7) {
        let r = reference.distance(p);
        let e = exact.distance(p);
        // The union of boxes is exact in the fluid; inside, only its sign is.
        if r > 0.0 {
            assert!((e - r).abs() < 1e-5, "mesh {e} vs reference {r} at {p}");
        }
        assert_eq!(e > 0.0, r > 0.0, "sign at {p}");
        if e.abs() <= BAND {
            let d = field.distance(p);
            assert!((d - e).abs() <= LIPSCHITZ_BOUND, "baked {d} vs {e} at {p}");
        }
    }
    // In the concave corner's fluid quadrant (x, y > 0.2) the normal never points into
    // either wall and stays horizontal; at the bisector it turns between +x and +y.
    for k in 0..200 {
        let theta = std::f32::consts::FRAC_PI_2 * (k % 20) as f32 / 19.0;
        let r = 0.005 + 0.045 * (k / 20) as f32 / 9.0;
        let p = Vec3::new(0.2 + r * theta.cos(), 0.2 + r * theta.sin(), 0.15);
        let n = field.normal(p);
        assert!(
            n.x >= -0.05 && n.y >= -0.05 && n.z.abs() < 0.1,
            "normal {n} at {p} points into the walls"
        );
        let d = field.distance(p);
        let r_exact = reference.distance(p);
        assert!(
            (d - r_exact).abs() <= LIPSCHITZ_BOUND,
            "{d} vs {r_exact} at {p}"
        );
    }

    // A wedge with an 8.5° edge at x = 0.4: the fluid-side distance is exact-to-bound.
    let wedge = [(0.0, 0.0), (0.4, 0.0), (0.0, 0.06)];
    let exact = MeshSdf::new(
        &[source(
            "wedge",
            prism(&wedge, &[[0, 1, 2]], 0.0, 0.2),
            MeshTransform::default(),
        )],
        SignMode::PseudoNormal,
    )
    .unwrap();
    let field = exact.bake(&FieldParams::new(H, BAND), &|_, _| {}).unwrap();
    let points = exact.band_samples(4000, BAND, 3);
    let stats = measure_error(&field, &exact, &points, 0.866 * H);
    assert!(stats.max_distance_error <= LIPSCHITZ_BOUND, "{stats:?}");
    assert_eq!(stats.sign_errors, 0, "{stats:?}");
}

#[test]
fn self_intersecting_boxes_need_the_winding_number() {
    // Two closed boxes overlapping, as one soup: the faces of each inside the other are
    // buried in the solid, which pseudo-normals read as "outside".
    let (mut v, mut t) = box_mesh(DVec3::ZERO, DVec3::splat(0.4));
    let (v2, t2) = box_mesh(DVec3::new(0.2, 0.1, 0.1), DVec3::new(0.6, 0.3, 0.3));
    t.extend(t2.iter().map(|t| t.map(|i| i + 8)));
    v.extend(v2);
    let soup = source("overlapping boxes", (v, t), MeshTransform::default());
    let reference = Union::new(vec![
        SolidBox::from_min_max(Vec3::ZERO, Vec3::splat(0.4)).unwrap(),
        SolidBox::from_min_max(Vec3::new(0.2, 0.1, 0.1), Vec3::new(0.6, 0.3, 0.3)).unwrap(),
    ])
    .unwrap();
    let points = uniform_points(Vec3::splat(-0.1), Vec3::splat(0.7), 8000, 11);
    let count_wrong = |sdf: &dyn Sdf| {
        points
            .iter()
            .filter(|&&p| {
                reference.distance(p).abs() > H
                    && (sdf.distance(p) > 0.0) != (reference.distance(p) > 0.0)
            })
            .count()
    };
    let winding = MeshSdf::new(std::slice::from_ref(&soup), SignMode::WindingNumber).unwrap();
    let pseudo = MeshSdf::new(std::slice::from_ref(&soup), SignMode::PseudoNormal).unwrap();
    assert_eq!(count_wrong(&winding), 0);
    assert!(
        count_wrong(&pseudo) > 0,
        "the soup should defeat pseudo-normals somewhere"
    );
    let field = winding
        .bake(&FieldParams::new(H, BAND), &|_, _| {})
        .unwrap();
    assert_eq!(count_wrong(&field), 0);
    assert!((winding.winding_number(Vec3::new(0.3, 0.2, 0.2)).unwrap() - 2.0).abs() < 1e-6);
}

#[test]
fn thin_walls_keep_fluid_out() {
    // An open sheet (one quad) baked unsigned with a 2-cell thickness: solid within one cell
    // of the sheet, fluid on both sides, normals pointing away from the sheet.
    let sheet = (
        vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(0.5, 0.0, 0.0),
            DVec3::new(0.5, 0.5, 0.0),
            DVec3::new(0.0, 0.5, 0.0),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    );
    let thickness = 2.0 * H;
    let exact = MeshSdf::new(
        &[source("sheet", sheet, MeshTransform::default())],
        SignMode::Unsigned { thickness },
    )
    .unwrap();
    let field = exact.bake(&FieldParams::new(H, BAND), &|_, _| {}).unwrap();
    for k in 0..50 {
        let z = -0.05 + 0.1 * k as f32 / 49.0;
        let p = Vec3::new(0.21, 0.33, z);
        let expected = z.abs() - 0.5 * thickness;
        assert!(
            (field.distance(p) - expected).abs() <= LIPSCHITZ_BOUND,
            "{} vs {expected} at {p}",
            field.distance(p)
        );
        if z.abs() > H {
            assert!(
                field.normal(p).z * z.signum() > 0.99,
                "normal {} at z = {z}",
                field.normal(p)
            );
        }
    }
    // A closed slab thinner than a cell (0.4 h): no node lies inside it, so a signed bake
    // reads it as a positive valley (documented: use the unsigned mode or a finer cell). Its
    // normals still point away from the slab on both sides, so fluid is pushed back.
    let slab = box_mesh(
        DVec3::new(0.0, 0.0, -0.2 * H as f64),
        DVec3::new(0.5, 0.5, 0.2 * H as f64),
    );
    let exact = MeshSdf::new(
        &[source("slab", slab, MeshTransform::default())],
        SignMode::WindingNumber,
    )
    .unwrap();
    let field = exact.bake(&FieldParams::new(H, BAND), &|_, _| {}).unwrap();
    for z in [-0.05f32, -0.03, 0.03, 0.05] {
        let p = Vec3::new(0.21, 0.33, z);
        assert!(field.distance(p) > 0.0);
        assert!(
            field.normal(p).z * z.signum() > 0.99,
            "normal {} at z = {z}",
            field.normal(p)
        );
    }
}

#[test]
fn far_from_origin_and_transformed() {
    // A 0.4 m box placed 1 km away, rotated 30° about y and scaled ×2 from a 0.2 m box.
    let rotation = Quat::from_rotation_y(30f32.to_radians());
    let translation = Vec3::new(1000.0, -250.0, 500.0);
    let transform = MeshTransform {
        scale: Vec3::splat(2.0),
        rotation,
        translation,
    };
    let exact = MeshSdf::new(
        &[source(
            "box",
            box_mesh(DVec3::splat(-0.1), DVec3::splat(0.1)),
            transform,
        )],
        SignMode::WindingNumber,
    )
    .unwrap();
    let field = exact.bake(&FieldParams::new(H, BAND), &|_, _| {}).unwrap();
    let local = SolidBox::from_min_max(Vec3::splat(-0.2), Vec3::splat(0.2)).unwrap();
    for p in uniform_points(Vec3::splat(-0.3), Vec3::splat(0.3), 3000, 5) {
        let world = rotation * p + translation;
        let a = local.distance(p);
        // f32 resolution at 1 km is 6e-5 m.
        assert!(
            (exact.distance(world) - a).abs() < 2e-4,
            "{} vs {a}",
            exact.distance(world)
        );
        if a.abs() <= BAND {
            assert!(
                (field.distance(world) - a).abs() <= LIPSCHITZ_BOUND + 2e-4,
                "{} vs {a}",
                field.distance(world)
            );
        }
    }
}

fn bunny_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/meshes/bunny.obj")
}

/// The low-res bunny scaled to 0.5 m, baked at 1 cm with a 3 cm band.
fn bunny() -> &'static (MeshSdf, BakedField) {
    static BUNNY: OnceLock<(MeshSdf, BakedField)> = OnceLock::new();
    BUNNY.get_or_init(|| {
        // The bunny's largest extent is 9.907 units (assets/meshes/README.md).
        let transform = MeshTransform {
            scale: Vec3::splat(0.5 / 9.907),
            ..Default::default()
        };
        let exact = MeshSdf::new(
            &[MeshSource::load(&bunny_path(), transform).unwrap()],
            SignMode::WindingNumber,
        )
        .unwrap();
        let field = exact
            .bake(&FieldParams::new(0.01, 0.03), &|_, _| {})
            .unwrap();
        (exact, field)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Baked vs exact (parry) distance on the bunny: within (√3/2) h everywhere in the band,
    /// the sign right wherever |φ| > (√3/2) h, unit normals.
    #[test]
    fn bunny_baked_matches_exact(seed in any::<u64>()) {
        let (exact, field) = bunny();
        let h = 0.01f32;
        for p in exact.band_samples(64, 0.03, seed) {
            let (d, n) = field.distance_and_normal(p);
            let e = exact.distance(p);
            prop_assert!((d - e).abs() <= 0.866_026 * h + 2e-5, "baked {d} vs exact {e} at {p}");
            if e.abs() > 0.866_026 * h {
                prop_assert_eq!(d > 0.0, e > 0.0);
            }
            prop_assert!((n.length() - 1.0).abs() < 1e-5);
        }
    }
}

#[test]
fn bunny_normals_within_stated_angles_and_round_trip() {
    let (exact, field) = bunny();
    let points = exact.band_samples(20_000, 0.03, 42);
    let stats = measure_error(field, exact, &points, 0.01);
    // Measured: RMS 0.22 rad, p95 0.34 rad over the band (a 1 cm cell on a 0.5 m bunny is
    // coarse: ears ~2 cm thick); the largest angles sit on the medial axes inside the ears,
    // where the exact normal itself jumps. Bounds with headroom:
    assert!(
        stats.rms_normal_angle < 0.3 && stats.p95_normal_angle < 0.45,
        "{stats:?}"
    );
    // Measured RMS distance error 0.05 h.
    assert!(stats.rms_distance_error < 0.1 * 0.01, "{stats:?}");
    let fluid: Vec<Vec3> = points
        .iter()
        .copied()
        .filter(|&p| exact.distance(p) > 0.01)
        .collect();
    let fluid_stats = measure_error(field, exact, &fluid, 0.01);
    assert!(
        fluid_stats.rms_normal_angle < 0.3 && fluid_stats.p95_normal_angle < 0.3,
        "{fluid_stats:?}"
    );
    let dir = std::env::temp_dir().join(format!("wall-sdf-bake-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bunny.sdf");
    field.write(&path).unwrap();
    let mapped = MappedField::open(&path).unwrap();
    assert_eq!(mapped.view().to_owned_field().unwrap().data(), field.data());
    let provenance = &field.data().provenance;
    assert_eq!(provenance.sources.len(), 1);
    assert!(provenance.sources[0].path.ends_with("bunny.obj"));
    assert_eq!(provenance.sources[0].content_hash.len(), 16);
    assert_eq!(provenance.sign_mode, "winding-number");
    for p in &points[..1000] {
        assert_eq!(
            mapped.distance_and_normal(*p),
            field.distance_and_normal(*p)
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

fn write_temp(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wall-sdf-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn bad_meshes_are_errors_naming_file_and_fault() {
    let load = |path: &PathBuf| MeshSource::load(path, MeshTransform::default()).unwrap_err();
    let missing = std::env::temp_dir().join("wall-sdf-missing-mesh.obj");
    let e = load(&missing);
    assert!(
        matches!(e, SdfError::Io { .. }) && e.to_string().contains("missing-mesh.obj"),
        "{e}"
    );

    let e = load(&write_temp(
        "binary.obj",
        &[0xff, 0xfe, 0x00, 0x80, 0x81, 0x9f],
    ));
    assert!(
        matches!(e, SdfError::NotObj { .. }) && e.to_string().contains("binary.obj"),
        "{e}"
    );

    let e = load(&write_temp("garbage.obj", b"v 1 2 x\nf 1 2 3\n"));
    assert!(matches!(e, SdfError::NotObj { .. }), "{e}");

    let e = load(&write_temp("points.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n"));
    assert!(
        matches!(e, SdfError::NoTriangles { .. }) && e.to_string().contains("points.obj"),
        "{e}"
    );

    let e = load(&write_temp(
        "nan.obj",
        b"v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n",
    ));
    assert!(
        matches!(e, SdfError::NonFiniteVertex { index: 2, .. })
            && e.to_string().contains("nan.obj"),
        "{e}"
    );

    let e = load(&write_temp(
        "inf.obj",
        b"v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n",
    ));
    assert!(
        matches!(e, SdfError::NonFiniteVertex { index: 1, .. }),
        "{e}"
    );

    let e = load(&write_temp(
        "flat.obj",
        b"v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3\nf 2 3 4\nf 1 1 2\n",
    ));
    assert!(
        matches!(e, SdfError::DegenerateMesh { count: 3, .. })
            && e.to_string().contains("flat.obj"),
        "{e}"
    );

    let e = TriangleMesh::new("procedural", vec![DVec3::ZERO; 3], vec![[0, 1, 5]]).unwrap_err();
    assert!(
        matches!(e, SdfError::IndexOutOfRange { vertex: 5, .. }),
        "{e}"
    );

    let bad_scale = MeshTransform {
        scale: Vec3::new(1.0, 0.0, 1.0),
        ..Default::default()
    };
    assert!(matches!(
        MeshSource::load(&bunny_path(), bad_scale),
        Err(SdfError::InvalidParameter { name: "scale", .. })
    ));

    let cube = source(
        "cube",
        box_mesh(DVec3::ZERO, DVec3::ONE),
        MeshTransform::default(),
    );
    let e = MeshSdf::new(
        std::slice::from_ref(&cube),
        SignMode::Unsigned { thickness: 0.0 },
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            SdfError::InvalidParameter {
                name: "thickness",
                ..
            }
        ),
        "{e}"
    );
    let exact = MeshSdf::new(std::slice::from_ref(&cube), SignMode::PseudoNormal).unwrap();
    for (cell, band) in [(0.0, 0.1), (0.01, -1.0)] {
        let e = exact
            .bake(&FieldParams::new(cell, band), &|_, _| {})
            .unwrap_err();
        assert!(matches!(e, SdfError::InvalidParameter { .. }), "{e}");
    }
    let mut params = FieldParams::new(1e-4, 0.01);
    params.memory_limit_bytes = 100 << 20;
    let e = exact.bake(&params, &|_, _| {}).unwrap_err().to_string();
    assert!(e.contains("MiB") && e.contains("limit"), "{e}");
    let dir = std::env::temp_dir().join(format!("wall-sdf-bad-{}", std::process::id()));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn several_meshes_in_one_field() {
    // The same unit-cube mesh placed twice: scaled to 0.2 m at the origin, and scaled to
    // (0.3, 0.1, 0.1) m, mirrored in x (re-oriented by the baker) and moved to x = 0.5.
    let cube = || box_mesh(DVec3::splat(-0.5), DVec3::splat(0.5));
    let a = MeshTransform {
        scale: Vec3::splat(0.2),
        ..Default::default()
    };
    let b = MeshTransform {
        scale: Vec3::new(-0.3, 0.1, 0.1),
        translation: Vec3::new(0.5, 0.0, 0.0),
        ..Default::default()
    };
    let exact = MeshSdf::new(
        &[source("cube a", cube(), a), source("cube b", cube(), b)],
        SignMode::PseudoNormal,
    )
    .unwrap();
    let reference = Union::new(vec![
        SolidBox::from_min_max(Vec3::splat(-0.1), Vec3::splat(0.1)).unwrap(),
        SolidBox::from_min_max(Vec3::new(0.35, -0.05, -0.05), Vec3::new(0.65, 0.05, 0.05)).unwrap(),
    ])
    .unwrap();
    let field = exact.bake(&FieldParams::new(H, BAND), &|_, _| {}).unwrap();
    assert_eq!(field.data().provenance.sources.len(), 2);
    for p in uniform_points(
        Vec3::new(-0.2, -0.15, -0.15),
        Vec3::new(0.75, 0.15, 0.15),
        4000,
        9,
    ) {
        let r = reference.distance(p);
        // Disjoint boxes: the union is exact everywhere.
        assert!(
            (exact.distance(p) - r).abs() < 1e-5,
            "{} vs {r} at {p}",
            exact.distance(p)
        );
        if r.abs() <= BAND {
            assert!(
                (field.distance(p) - r).abs() <= LIPSCHITZ_BOUND,
                "{} vs {r} at {p}",
                field.distance(p)
            );
        }
    }
}
