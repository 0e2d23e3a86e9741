//! Round trips through a file: frames bit-exact, stats exact, walls and metadata as written.

mod common;

use std::collections::BTreeMap;

use common::{all_walls, scratch_dir, synthetic_frame, synthetic_stats};
use proptest::prelude::*;
use sph_io::{Compression, FrameRef, IoError, Recorder, RecorderOptions, Recording, WallShape};

fn bits3(v: &[[f32; 3]]) -> Vec<[u32; 3]> {
    v.iter().map(|p| p.map(f32::to_bits)).collect()
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn frames_stats_walls_and_metadata_read_back_exactly() {
    let dir = scratch_dir("round-trip");
    for compression in [Compression::Zstd, Compression::Lz4, Compression::None] {
        let path = dir.join(format!("{compression:?}.mcap"));
        let options = RecorderOptions {
            compression,
            chunk_size: 20_000, // several chunks
            ..RecorderOptions::default()
        };
        let mut recorder = Recorder::create(&path, options).unwrap();
        let mut scene = BTreeMap::new();
        scene.insert("path".to_string(), "scenes/dam_break.toml".to_string());
        scene.insert(
            "text".to_string(),
            "[fluid]\nrest_density = 1000.0\n".to_string(),
        );
        recorder
            .write_metadata("wallsph.scene", scene.clone())
            .unwrap();
        recorder.write_walls(0.0, &all_walls()).unwrap();
        for index in 0..12 {
            recorder.write_stats(&synthetic_stats(index, 300)).unwrap();
            recorder
                .write_frame(synthetic_frame(index, 300).as_ref())
                .unwrap();
        }
        let summary = recorder.finish().unwrap();
        assert_eq!(summary.frames, 12);
        assert_eq!(summary.stats, 12);
        assert_eq!(summary.file_size, std::fs::metadata(&path).unwrap().len());

        let recording = Recording::open(&path).unwrap();
        assert!(recording.truncation().is_none(), "{compression:?}");
        assert!(recording.has_summary());
        assert_eq!(recording.frames().len(), 12);
        for (index, frame) in recording.frames().iter().enumerate() {
            let expected = synthetic_frame(index, 300);
            assert_eq!(frame.log_time_ns, expected.log_time_ns);
            assert_eq!(frame.time, expected.time);
            assert_eq!(bits3(&frame.positions), bits3(&expected.positions));
            assert_eq!(bits3(&frame.velocities), bits3(&expected.velocities));
            assert_eq!(bits(&frame.densities), bits(&expected.densities));
            assert_eq!(bits(&frame.pressures), bits(&expected.pressures));
        }
        let expected_stats: Vec<_> = (0..12).map(|i| synthetic_stats(i, 300)).collect();
        assert_eq!(recording.stats(), expected_stats.as_slice());
        assert_eq!(recording.walls(), all_walls().as_slice());
        assert_eq!(recording.metadata_named("wallsph.scene"), Some(&scene));
        assert_eq!(recording.time_span(), Some((0.0, 0.11)));
        let topics: Vec<_> = recording
            .channels()
            .iter()
            .map(|c| c.topic.as_str())
            .collect();
        assert_eq!(topics, ["/particles", "/stats", "/walls"]);
        let counts: Vec<_> = recording
            .channels()
            .iter()
            .map(|c| c.message_count)
            .collect();
        assert_eq!(counts, [12, 12, 1]);
    }
}

#[test]
fn frame_at_picks_the_last_frame_not_after_the_time() {
    let dir = scratch_dir("frame-at");
    let path = dir.join("run.mcap");
    let mut recorder = Recorder::create(&path, RecorderOptions::default()).unwrap();
    for index in 0..5 {
        recorder
            .write_frame(synthetic_frame(index, 4).as_ref())
            .unwrap();
    }
    recorder.finish().unwrap();
    let recording = Recording::open(&path).unwrap();
    let at = |t: f64| recording.frame_at(t).map(|f| f.log_time_ns);
    assert_eq!(at(-1.0), Some(0), "before the first frame: the first");
    assert_eq!(at(0.0), Some(0));
    assert_eq!(at(0.015), Some(10_000_000));
    assert_eq!(at(0.02), Some(20_000_000));
    assert_eq!(at(99.0), Some(40_000_000), "after the last frame: the last");
}

#[test]
fn bad_input_is_an_error_that_names_the_problem() {
    let dir = scratch_dir("errors");
    let missing = dir.join("no/such/dir/run.mcap");
    let err = Recorder::create(&missing, RecorderOptions::default()).unwrap_err();
    assert!(matches!(err, IoError::Create { .. }));
    assert!(err.to_string().contains("no/such/dir/run.mcap"), "{err}");

    let path = dir.join("run.mcap");
    let mut recorder = Recorder::create(&path, RecorderOptions::default()).unwrap();
    let positions = [[0.0; 3]; 3];
    let err = recorder
        .write_frame(FrameRef {
            time: 0.0,
            positions: &positions,
            velocities: &positions,
            densities: &[1.0, 2.0],
            pressures: &[0.0; 3],
        })
        .unwrap_err();
    assert!(
        err.to_string().contains("`densities` has 2 entries"),
        "{err}"
    );
    let err = recorder
        .write_frame(FrameRef {
            time: -1.0,
            positions: &positions,
            velocities: &positions,
            densities: &[0.0; 3],
            pressures: &[0.0; 3],
        })
        .unwrap_err();
    assert!(matches!(err, IoError::BadTime { .. }), "{err}");
    recorder.finish().unwrap();

    let not_mcap = dir.join("scene.toml");
    std::fs::write(&not_mcap, "[fluid]\n").unwrap();
    let err = Recording::open(&not_mcap).unwrap_err();
    assert!(matches!(err, IoError::NotMcap { .. }), "{err}");
    assert!(err.to_string().contains("scene.toml"), "{err}");
}

#[test]
fn mesh_walls_keep_every_vertex_and_triangle() {
    let dir = scratch_dir("mesh");
    let path = dir.join("run.mcap");
    let walls = all_walls();
    let mut recorder = Recorder::create(&path, RecorderOptions::default()).unwrap();
    recorder.write_walls(0.0, &walls).unwrap();
    recorder.finish().unwrap();
    let recording = Recording::open(&path).unwrap();
    let mesh = recording
        .walls()
        .iter()
        .find_map(|w| match &w.shape {
            WallShape::Mesh {
                vertices,
                triangles,
                source,
            } => Some((vertices, triangles, source)),
            _ => None,
        })
        .expect("the mesh wall is read back");
    assert_eq!(mesh.0.len(), 4);
    assert_eq!(mesh.1, &vec![[0, 1, 2], [2, 1, 3]]);
    assert_eq!(mesh.2, "meshes/ramp.obj");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Any f32 bit pattern (NaN payloads, infinities, subnormals, −0) survives a round trip.
    #[test]
    fn any_f32_bits_round_trip(
        raw in prop::collection::vec(any::<u32>(), 0..64 * 8),
        time_ns in 0u64..10_000_000_000_000,
    ) {
        let count = raw.len() / 8;
        let f = |k: usize, i: usize| f32::from_bits(raw[8 * i + k]);
        let positions: Vec<[f32; 3]> = (0..count).map(|i| [f(0, i), f(1, i), f(2, i)]).collect();
        let velocities: Vec<[f32; 3]> = (0..count).map(|i| [f(3, i), f(4, i), f(5, i)]).collect();
        let densities: Vec<f32> = (0..count).map(|i| f(6, i)).collect();
        let pressures: Vec<f32> = (0..count).map(|i| f(7, i)).collect();
        let dir = scratch_dir("proptest");
        let path = dir.join("run.mcap");
        let mut recorder = Recorder::create(&path, RecorderOptions::default()).unwrap();
        let time = time_ns as f64 * 1e-9;
        recorder.write_frame(FrameRef {
            time,
            positions: &positions,
            velocities: &velocities,
            densities: &densities,
            pressures: &pressures,
        }).unwrap();
        recorder.finish().unwrap();
        let recording = Recording::open(&path).unwrap();
        let frame = &recording.frames()[0];
        prop_assert_eq!(frame.log_time_ns, time_ns);
        prop_assert_eq!(bits3(&frame.positions), bits3(&positions));
        prop_assert_eq!(bits3(&frame.velocities), bits3(&velocities));
        prop_assert_eq!(bits(&frame.densities), bits(&densities));
        prop_assert_eq!(bits(&frame.pressures), bits(&pressures));
    }
}
