//! Crash safety and resume: files cut at any length read as a complete prefix, a writer killed
//! with SIGKILL leaves every flushed frame readable, and a run resumes from its last frame.

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::Duration;

use common::{all_walls, scratch_dir, synthetic_frame, synthetic_stats};
use sph_io::{RESUME_METADATA, Recorder, RecorderOptions, Recording};

const PARTICLES: usize = 200;

/// A finished recording of `frames` frames, one chunk per two frames.
fn write_run(path: &std::path::Path, frames: usize) {
    let options = RecorderOptions {
        chunk_size: 2 * PARTICLES as u64 * 32,
        ..RecorderOptions::default()
    };
    let mut recorder = Recorder::create(path, options).unwrap();
    let mut scene = std::collections::BTreeMap::new();
    scene.insert("text".to_string(), "[fluid]".to_string());
    recorder.write_metadata("wallsph.scene", scene).unwrap();
    recorder.write_walls(0.0, &all_walls()).unwrap();
    for index in 0..frames {
        recorder
            .write_stats(&synthetic_stats(index, PARTICLES))
            .unwrap();
        recorder
            .write_frame(synthetic_frame(index, PARTICLES).as_ref())
            .unwrap();
    }
    recorder.finish().unwrap();
}

#[test]
fn a_file_cut_at_any_length_reads_as_a_complete_prefix() {
    let dir = scratch_dir("truncate");
    let path = dir.join("run.mcap");
    write_run(&path, 10);
    let bytes = std::fs::read(&path).unwrap();
    let full = Recording::from_bytes(&bytes, &path).unwrap();
    assert_eq!(full.frames().len(), 10);
    assert!(full.truncation().is_none());

    let mut previous_frames = 0;
    let mut lengths: Vec<usize> = (0..bytes.len()).step_by(97).collect();
    lengths.extend(0..64);
    lengths.extend(bytes.len() - 64..bytes.len());
    lengths.sort_unstable();
    for length in lengths {
        let cut = Recording::from_bytes(&bytes[..length], &path)
            .unwrap_or_else(|e| panic!("cut at {length} of {}: {e}", bytes.len()));
        assert!(
            cut.truncation().is_some(),
            "cut at {length} must say it is truncated"
        );
        let n = cut.frames().len();
        assert_eq!(
            cut.frames(),
            &full.frames()[..n],
            "cut at {length}: a prefix, exact"
        );
        assert_eq!(cut.stats(), &full.stats()[..cut.stats().len()]);
        assert!(
            n >= previous_frames,
            "a longer prefix never reads fewer frames"
        );
        previous_frames = n;
    }
    // Cut just before the summary, every frame is there.
    assert_eq!(previous_frames, 10);

    // The mcap crate's own streaming reader agrees on what a cut file holds.
    let half = bytes.len() / 2;
    let ours = Recording::from_bytes(&bytes[..half], &path).unwrap();
    let theirs = mcap::MessageStream::new(&bytes[..half])
        .unwrap()
        .take_while(Result::is_ok)
        .filter(|m| m.as_ref().unwrap().channel.topic == "/particles")
        .count();
    assert!(!ours.frames().is_empty());
    assert_eq!(ours.frames().len(), theirs);
}

/// Run by `a_killed_writer_leaves_its_flushed_frames_readable` as a child process: writes
/// frames forever, printing the count after each flush, until killed.
#[test]
#[ignore = "helper: runs as a child process of the kill test"]
fn child_writer() {
    let Ok(path) = std::env::var("SPH_IO_CHILD_OUT") else {
        return;
    };
    let options = RecorderOptions {
        chunk_size: u64::MAX,
        flush_interval: Duration::from_secs(3600),
        ..RecorderOptions::default()
    };
    let mut recorder = Recorder::create(path.as_ref(), options).unwrap();
    recorder.write_walls(0.0, &all_walls()).unwrap();
    for index in 0.. {
        recorder
            .write_stats(&synthetic_stats(index, PARTICLES))
            .unwrap();
        recorder
            .write_frame(synthetic_frame(index, PARTICLES).as_ref())
            .unwrap();
        if index % 3 == 2 {
            recorder.flush().unwrap();
            println!("flushed {}", index + 1);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_killed_writer_leaves_its_flushed_frames_readable() {
    let dir = scratch_dir("kill");
    let path = dir.join("killed.mcap");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "child_writer",
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("SPH_IO_CHILD_OUT", &path)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let mut flushed = 0;
    while flushed < 12 {
        let line = lines.next().expect("child is writing").unwrap();
        if let Some(n) = line.strip_prefix("flushed ") {
            flushed = n.trim().parse().unwrap();
        }
    }
    child.kill().unwrap(); // SIGKILL: no destructor, no summary
    child.wait().unwrap();

    let recording = Recording::open(&path).unwrap();
    assert!(
        recording.truncation().is_some(),
        "a killed run has no footer"
    );
    assert!(!recording.has_summary());
    let frames = recording.frames();
    assert!(
        frames.len() >= flushed,
        "{} frames read, {flushed} flushed",
        frames.len()
    );
    for (index, frame) in frames.iter().enumerate() {
        assert_eq!(frame, &synthetic_frame(index, PARTICLES), "frame {index}");
    }
    assert_eq!(recording.walls(), all_walls().as_slice());
}

#[test]
fn resume_in_place_continues_a_cut_recording() {
    let dir = scratch_dir("resume");
    let path = dir.join("run.mcap");
    write_run(&path, 10);
    // Simulate a crash: keep 60% of the file.
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let cut = Recording::open(&path).unwrap();
    let kept = cut.frames().len();
    assert!((1..10).contains(&kept), "{kept} frames survive the cut");

    let (mut recorder, point) = Recorder::resume(&path, &path, RecorderOptions::default()).unwrap();
    assert_eq!(point.frame, synthetic_frame(kept - 1, PARTICLES));
    assert_eq!(point.frames_copied, kept);
    assert!(point.source_truncated);
    assert_eq!(point.last_stats, Some(synthetic_stats(kept - 1, PARTICLES)));
    assert!(
        !dir.join("run.mcap.resuming").exists(),
        "the copy replaced the source"
    );
    for index in kept..12 {
        recorder
            .write_stats(&synthetic_stats(index, PARTICLES))
            .unwrap();
        recorder
            .write_frame(synthetic_frame(index, PARTICLES).as_ref())
            .unwrap();
    }
    recorder.finish().unwrap();

    let resumed = Recording::open(&path).unwrap();
    assert!(resumed.truncation().is_none());
    let expected: Vec<_> = (0..12).map(|i| synthetic_frame(i, PARTICLES)).collect();
    assert_eq!(
        resumed.frames(),
        expected.as_slice(),
        "old frames bit-exact, then new ones"
    );
    let expected_stats: Vec<_> = (0..12).map(|i| synthetic_stats(i, PARTICLES)).collect();
    assert_eq!(resumed.stats(), expected_stats.as_slice());
    assert_eq!(resumed.walls(), all_walls().as_slice());
    assert!(
        resumed.metadata_named("wallsph.scene").is_some(),
        "metadata copied"
    );
    let resume = resumed.metadata_named(RESUME_METADATA).unwrap();
    assert_eq!(resume["frames_copied"], kept.to_string());
    assert_eq!(resume["source_truncated"], "true");
}

#[test]
fn resume_to_another_file_leaves_the_source_alone() {
    let dir = scratch_dir("resume-copy");
    let source = dir.join("run.mcap");
    let destination = dir.join("more.mcap");
    write_run(&source, 4);
    let before = std::fs::read(&source).unwrap();
    let (recorder, point) =
        Recorder::resume(&source, &destination, RecorderOptions::default()).unwrap();
    assert!(!point.source_truncated);
    assert_eq!(point.frame, synthetic_frame(3, PARTICLES));
    recorder.finish().unwrap();
    assert_eq!(std::fs::read(&source).unwrap(), before);
    assert_eq!(Recording::open(&destination).unwrap().frames().len(), 4);

    let empty = dir.join("empty.mcap");
    Recorder::create(&empty, RecorderOptions::default())
        .unwrap()
        .finish()
        .unwrap();
    let err = Recorder::resume(&empty, &destination, RecorderOptions::default()).unwrap_err();
    assert!(
        err.to_string().contains("no complete `/particles` frame"),
        "{err}"
    );
}
