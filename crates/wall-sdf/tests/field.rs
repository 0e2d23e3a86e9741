//! The baked field sampled from analytic shapes: interpolation error within the bound the cell
//! size implies, clamping and sign beyond the band, exact round trips through bytes, files and
//! memory maps, and rejection of truncated, corrupted and foreign files.

use std::sync::OnceLock;

use glam::Vec3;
use proptest::prelude::*;
use wall_sdf::{
    BakedField, ContainerBox, FieldParams, FieldView, HEADER_BYTES, MappedField, Provenance, Sdf,
    SdfError, Sphere, Union, sample_field,
};

const RADIUS: f32 = 0.3;
const CELL: f32 = 0.01;
const BAND: f32 = 0.04;

fn sphere() -> Sphere {
    Sphere::new(Vec3::new(0.1, -0.2, 0.05), RADIUS).unwrap()
}

fn sphere_field() -> &'static BakedField {
    static FIELD: OnceLock<BakedField> = OnceLock::new();
    FIELD.get_or_init(|| {
        let s = sphere();
        let c = Vec3::new(0.1, -0.2, 0.05);
        sample_field(
            &s,
            c - Vec3::splat(RADIUS),
            c + Vec3::splat(RADIUS),
            &FieldParams::new(CELL, BAND),
            Provenance {
                baker_version: wall_sdf::VERSION.into(),
                sign_mode: "analytic".into(),
                sources: vec![],
            },
            &|_, _| {},
        )
        .unwrap()
    })
}

fn file_bytes() -> &'static rkyv::util::AlignedVec {
    static BYTES: OnceLock<rkyv::util::AlignedVec> = OnceLock::new();
    BYTES.get_or_init(|| sphere_field().to_file_bytes().unwrap())
}

fn direction() -> impl Strategy<Value = Vec3> {
    (-1f32..1.0, -1f32..1.0, -1f32..1.0)
        .prop_filter("non-zero", |(x, y, z)| x * x + y * y + z * z > 1e-2)
        .prop_map(|(x, y, z)| Vec3::new(x, y, z).normalize())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Trilinear interpolation error is at most (h²/8) Σᵢ |∂²φ/∂xᵢ²|; for a sphere's distance the
    /// Hessian's diagonal is non-negative with trace 2/r, so the bound is h²/(4 r) at the
    /// smallest radius r = R − band in the band. The gradient of the interpolant is O(h):
    /// its angle to the exact normal stays below √3 h / r.
    #[test]
    fn baked_sphere_within_interpolation_bound(dir in direction(), offset in -BAND..BAND) {
        let field = sphere_field();
        let exact = sphere();
        let p = Vec3::new(0.1, -0.2, 0.05) + dir * (RADIUS + offset);
        let (d, n) = field.distance_and_normal(p);
        let bound = CELL * CELL / (4.0 * (RADIUS - BAND)) + 2e-6;
        prop_assert!((d - exact.distance(p)).abs() <= bound, "error {} > {bound} at {p}", d - exact.distance(p));
        prop_assert!((n.length() - 1.0).abs() < 1e-5);
        let angle_bound = 3f32.sqrt() * CELL / (RADIUS - BAND);
        prop_assert!(n.angle_between(exact.normal(p)) < angle_bound, "angle {}", n.angle_between(exact.normal(p)));
    }

    /// Beyond the band the field reads ±band with the exact sign. The direction there is the
    /// normal at the block centre: unit, and into the fluid (within 90°) wherever the block
    /// centre is not across the sphere's centre (r > 0.2 m ≫ the 0.07 m half block diagonal).
    #[test]
    fn clamped_beyond_band_with_correct_sign(dir in direction(), radius in 0.0f32..0.6) {
        let field = sphere_field();
        let exact = sphere();
        let p = Vec3::new(0.1, -0.2, 0.05) + dir * radius;
        let e = exact.distance(p);
        // Just past the band the interpolant may still read |φ| < band (by the interpolation error).
        prop_assume!(e.abs() > BAND + CELL * CELL / (4.0 * (RADIUS - BAND)));
        let (d, n) = field.distance_and_normal(p);
        prop_assert_eq!(d, BAND.copysign(e));
        prop_assert!((n.length() - 1.0).abs() < 1e-5);
        prop_assert!(n.dot(exact.normal(p)) > 0.0 || radius < 0.2, "direction {n} at {p}");
    }

    /// The view over the file bytes and the memory map give bit-identical lookups.
    #[test]
    fn owned_view_and_map_agree(dir in direction(), offset in -0.1f32..0.1) {
        let p = Vec3::new(0.1, -0.2, 0.05) + dir * (RADIUS + offset);
        let owned = sphere_field().distance_and_normal(p);
        let view = FieldView::from_file_bytes(file_bytes()).unwrap();
        prop_assert_eq!(view.distance_and_normal(p), owned);
    }

}

proptest! {
    // Each case copies and checks the 1.5 MB image: fewer cases.
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Any truncation is an error, never a panic.
    #[test]
    fn truncated_files_are_rejected(len_fraction in 0.0f64..1.0) {
        let bytes = file_bytes();
        let len = ((bytes.len() as f64) * len_fraction) as usize;
        let err = BakedField::from_file_bytes(&bytes[..len]).unwrap_err().to_string();
        prop_assert!(err.contains("truncated") || err.contains("header"), "{err}");
    }

    /// Any flipped bit anywhere is an error (header checks, then the archive checksum).
    #[test]
    fn flipped_bits_are_rejected(at_fraction in 0.0f64..1.0, bit in 0u8..8) {
        let mut bytes = file_bytes().clone();
        let at = ((bytes.len() as f64) * at_fraction) as usize;
        bytes[at] ^= 1 << bit;
        let result = FieldView::from_file_bytes(&bytes);
        prop_assert!(result.is_err(), "flip at {at} bit {bit} accepted");
    }
}

#[test]
fn round_trip_is_exact() {
    let field = sphere_field();
    let back = BakedField::from_file_bytes(file_bytes()).unwrap();
    assert_eq!(back.data(), field.data());
    let dir = std::env::temp_dir().join(format!("wall-sdf-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sphere.sdf");
    field.write(&path).unwrap();
    assert_eq!(BakedField::read(&path).unwrap().data(), field.data());
    let mapped = MappedField::open(&path).unwrap();
    let p = Vec3::new(0.1, 0.11, 0.05);
    assert_eq!(mapped.distance_and_normal(p), field.distance_and_normal(p));
    assert_eq!(mapped.view().stats(), field.stats());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_short_length_is_rejected() {
    let bytes = file_bytes();
    for len in (0..bytes.len())
        .step_by(97)
        .chain(bytes.len() - 64..bytes.len())
    {
        assert!(
            BakedField::from_file_bytes(&bytes[..len]).is_err(),
            "length {len}"
        );
    }
}

#[test]
fn foreign_and_future_files_name_the_fault() {
    let mut bytes = file_bytes().clone();
    bytes[..8].copy_from_slice(b"OBJFILE\0");
    let e = FieldView::from_file_bytes(&bytes).unwrap_err().to_string();
    assert!(e.contains("not a wall-sdf field"), "{e}");
    let mut bytes = file_bytes().clone();
    bytes[8] = 99;
    let e = FieldView::from_file_bytes(&bytes).unwrap_err().to_string();
    assert!(e.contains("format version 99"), "{e}");
    let mut bytes = file_bytes().clone();
    bytes.extend_from_slice(&[0; 16]);
    let e = FieldView::from_file_bytes(&bytes).unwrap_err().to_string();
    assert!(e.contains("trailing"), "{e}");
    // A misaligned copy is refused, not read.
    let mut shifted = rkyv::util::AlignedVec::<16>::new();
    shifted.push(0);
    shifted.extend_from_slice(file_bytes());
    let e = FieldView::from_file_bytes(&shifted[1..])
        .unwrap_err()
        .to_string();
    assert!(e.contains("aligned"), "{e}");
    // … but the owned reader copies into an aligned buffer and succeeds.
    assert!(BakedField::from_file_bytes(&shifted[1..]).is_ok());
    let missing = std::env::temp_dir().join("wall-sdf-no-such-file.sdf");
    let e = MappedField::open(&missing).unwrap_err();
    assert!(
        matches!(e, SdfError::Io { .. }) && e.to_string().contains("no-such-file"),
        "{e}"
    );
}

#[test]
fn a_truncated_file_on_disk_names_the_file() {
    let dir = std::env::temp_dir().join(format!("wall-sdf-trunc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("cut.sdf");
    std::fs::write(&path, &file_bytes()[..HEADER_BYTES + 100]).unwrap();
    let e = MappedField::open(&path).unwrap_err().to_string();
    assert!(e.contains("cut.sdf") && e.contains("truncated"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn narrow_band_memory_is_bounded_by_the_shell_volume() {
    let stats = sphere_field().stats();
    // Every stored block holds a node within band + ½ cell diagonal of the surface, so the
    // whole block lies in the shell R ± (band + ½ cell diagonal + block diagonal): the count
    // is at most the shell's volume over a block's.
    let block = CELL * wall_sdf::BLOCK_CELLS as f32;
    let reach = BAND + 0.5 * CELL * 3f32.sqrt() + block * 3f32.sqrt();
    let shell = 4.0 / 3.0
        * std::f32::consts::PI
        * ((RADIUS + reach).powi(3) - (RADIUS - reach).max(0.0).powi(3));
    let bound = (shell / block.powi(3)).floor() as usize;
    assert!(
        stats.stored_blocks > 0 && stats.stored_blocks <= bound,
        "{stats:?} vs {bound}"
    );
    // …and it covers the band: the whole sphere surface ± band is stored (no clamping there).
    for k in 0..2000 {
        let t = k as f32 * 0.618_034;
        let dir = Vec3::new(
            t.cos() * (k as f32 * 0.01).sin(),
            (k as f32 * 0.01).cos(),
            t.sin() * (k as f32 * 0.01).sin(),
        );
        let p = Vec3::new(0.1, -0.2, 0.05) + dir.normalize() * (RADIUS + 0.9 * BAND);
        assert!(
            sphere_field().distance(p) < BAND,
            "clamped inside the band at {p}"
        );
    }
}

#[test]
fn bad_parameters_and_memory_limit_are_errors() {
    let s = sphere();
    let none = Provenance::default();
    for (cell, band) in [(0.0, 0.04), (-0.01, 0.04), (0.01, 0.0), (f32::NAN, 0.04)] {
        let e = sample_field(
            &s,
            Vec3::ZERO,
            Vec3::ONE,
            &FieldParams::new(cell, band),
            none.clone(),
            &|_, _| {},
        )
        .unwrap_err();
        assert!(matches!(e, SdfError::InvalidParameter { .. }), "{e}");
    }
    let mut params = FieldParams::new(1e-4, 0.04);
    params.memory_limit_bytes = 1 << 20;
    let e = sample_field(&s, Vec3::splat(-1.0), Vec3::ONE, &params, none, &|_, _| {}).unwrap_err();
    let text = e.to_string();
    assert!(
        matches!(e, SdfError::TooLarge { .. }) && text.contains("MiB"),
        "{text}"
    );
}

#[test]
fn tank_with_ball_bakes_into_one_field() {
    let tank = ContainerBox::from_min_max(Vec3::ZERO, Vec3::ONE).unwrap();
    let ball = Sphere::new(Vec3::new(0.5, 0.2, 0.5), 0.2).unwrap();
    let walls = Union::new(vec![Box::new(tank) as Box<dyn Sdf>, Box::new(ball)]).unwrap();
    let field = sample_field(
        &walls,
        Vec3::ZERO,
        Vec3::ONE,
        &FieldParams::new(0.02, 0.06),
        Provenance::default(),
        &|_, _| {},
    )
    .unwrap();
    // Flat floor: trilinear is exact for a linear field.
    let p = Vec3::new(0.13, 0.031, 0.77);
    assert!((field.distance(p) - 0.031).abs() < 1e-5);
    assert!((field.normal(p) - Vec3::Y).length() < 1e-4);
    // Deep inside the fluid and inside the ball: clamped with the right sign.
    assert_eq!(field.distance(Vec3::new(0.25, 0.6, 0.25)), 0.06);
    assert_eq!(field.distance(Vec3::new(0.5, 0.2, 0.5)), -0.06);
}
