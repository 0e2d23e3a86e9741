//! [`Recorder`]: writes a run to MCAP, chunk by chunk, so that a killed process leaves a readable
//! prefix, and continues an earlier recording ([`Recorder::resume`]).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use foxglove::Encode as _;
use foxglove::messages::{PointCloud, SceneUpdate};
use mcap::records::{MessageHeader, Metadata};

use crate::error::IoError;
use crate::frame::{
    Frame, FrameRef, STATS_JSON_SCHEMA, StepRecord, encode_point_cloud, time_to_ns,
};
use crate::reader::Recording;
use crate::walls::{Wall, encode_scene_update};

/// Topic of the particle frames (`foxglove.PointCloud`, protobuf).
pub const PARTICLES_TOPIC: &str = "/particles";
/// Topic of the per-step statistics (JSON, schema [`STATS_JSON_SCHEMA`]).
pub const STATS_TOPIC: &str = "/stats";
/// Topic of the wall geometry (`foxglove.SceneUpdate`, protobuf).
pub const WALLS_TOPIC: &str = "/walls";
/// Metadata record naming the recording this one was resumed from.
pub const RESUME_METADATA: &str = "wallsph.resume";

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    /// Zstandard (smaller files; the default).
    #[default]
    Zstd,
    /// LZ4 (faster, larger).
    Lz4,
    /// No compression.
    None,
}

/// How a [`Recorder`] writes. The defaults suit runs of 10³–10⁶ particles.
#[derive(Debug, Clone)]
pub struct RecorderOptions {
    /// Chunk compression. Default [`Compression::Zstd`].
    pub compression: Compression,
    /// A chunk is closed and flushed to the file once it holds this many uncompressed bytes.
    /// Larger chunks compress a little better; smaller ones lose less on a crash. Default 4 MiB.
    pub chunk_size: u64,
    /// A chunk is also closed and flushed when this much wall-clock time has passed since the
    /// last flush, so that a slow run still reaches the disk. Default 2 s.
    pub flush_interval: Duration,
    /// zstd worker threads (0: compress on the calling thread). Default 0, since the solver
    /// already uses every core.
    pub compression_threads: u32,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions {
            compression: Compression::Zstd,
            chunk_size: 4 << 20,
            flush_interval: Duration::from_secs(2),
            compression_threads: 0,
        }
    }
}

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingSummary {
    /// Where it was written.
    pub path: PathBuf,
    /// Number of `/particles` frames.
    pub frames: u64,
    /// Number of `/stats` messages.
    pub stats: u64,
    /// Bytes on disk.
    pub file_size: u64,
}

/// Where a resumed run picks up: the last complete frame of the source recording.
#[derive(Debug, Clone)]
pub struct ResumePoint {
    /// The frame to restore the solver from.
    pub frame: Frame,
    /// The last step record at or before the frame's time, if any.
    pub last_stats: Option<StepRecord>,
    /// Number of frames copied from the source.
    pub frames_copied: usize,
    /// True when the source was cut short (a killed run); the copied prefix is complete.
    pub source_truncated: bool,
}

/// Writes a run to an MCAP file: `/particles`, `/stats`, `/walls` and metadata records.
///
/// Chunks are closed and flushed to the operating system as they fill (see
/// [`RecorderOptions`]), so a process killed mid-run leaves a file whose complete chunks every
/// MCAP reader reads. [`Recorder::finish`] writes the summary and index; dropping a recorder
/// without calling it finishes the file too (ignoring errors).
pub struct Recorder {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    particles: u16,
    stats: u16,
    walls: u16,
    sequence: u32,
    options: RecorderOptions,
    pending_bytes: u64,
    last_flush: Instant,
    frames: u64,
    stats_written: u64,
    buffer: Vec<u8>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("path", &self.path)
            .field("frames", &self.frames)
            .field("stats", &self.stats_written)
            .finish_non_exhaustive()
    }
}

impl Recorder {
    /// Creates (or truncates) the recording at `path` and registers its channels.
    pub fn create(path: &Path, options: RecorderOptions) -> Result<Recorder, IoError> {
        let file = File::create(path).map_err(|source| IoError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        let compression = match options.compression {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::None => None,
        };
        let mut writer = mcap::WriteOptions::new()
            .compression(compression)
            .compression_threads(options.compression_threads)
            .library(concat!("wallsph sph-io/", env!("CARGO_PKG_VERSION")))
            // Chunks are closed by `Recorder` (size and time policy), not by the writer.
            .chunk_size(None)
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(|e| IoError::write(path, e))?;

        let (particles, stats, walls) =
            register_channels(&mut writer).map_err(|e| IoError::write(path, e))?;
        let mut recorder = Recorder {
            path: path.to_path_buf(),
            writer,
            particles,
            stats,
            walls,
            sequence: 0,
            options,
            pending_bytes: 0,
            last_flush: Instant::now(),
            frames: 0,
            stats_written: 0,
            buffer: Vec::new(),
        };
        // The channel definitions reach the disk before any frame.
        recorder.flush()?;
        Ok(recorder)
    }

    /// Continues the recording at `source`: writes a new recording to `destination` holding
    /// every complete frame, stats record up to the last frame, wall update and metadata record
    /// of `source`, then returns the recorder (for the new frames) and the last frame (to
    /// restore the solver from).
    ///
    /// MCAP cannot be appended to once finished, so the old messages are copied (bit-exact:
    /// frames re-encode to the same bytes). When `destination` is `source`, the copy is written
    /// beside it as `NAME.resuming` and renamed over the source once complete and flushed, so
    /// an interruption at any moment leaves either the old file or a complete copy.
    pub fn resume(
        source: &Path,
        destination: &Path,
        options: RecorderOptions,
    ) -> Result<(Recorder, ResumePoint), IoError> {
        let old = Recording::open(source)?;
        let Some(last) = old.frames().last().cloned() else {
            return Err(IoError::NothingToResume {
                path: source.to_path_buf(),
            });
        };
        let in_place = same_file(source, destination);
        let target = if in_place {
            let mut name = destination.as_os_str().to_owned();
            name.push(".resuming");
            PathBuf::from(name)
        } else {
            destination.to_path_buf()
        };
        let mut recorder = Recorder::create(&target, options)?;
        for record in old.metadata() {
            if record.name != RESUME_METADATA {
                recorder.write_metadata(&record.name, record.entries.clone())?;
            }
        }
        // Every wall update up to the last complete frame (moving walls have one per frame).
        let mut wrote_walls = false;
        for (time, walls) in old.walls_history() {
            if time_to_ns(time) <= Some(last.log_time_ns) {
                recorder.write_walls(time, walls)?;
                wrote_walls = true;
            }
        }
        if !wrote_walls && let Some((time, walls)) = old.walls_update() {
            recorder.write_walls(time, walls)?;
        }
        // Interleave frames and stats by log time, as they were written.
        let stats: Vec<&StepRecord> = old
            .stats()
            .iter()
            .filter(|s| time_to_ns(s.time) <= Some(last.log_time_ns))
            .collect();
        let mut next_stat = 0;
        for frame in old.frames() {
            while next_stat < stats.len()
                && time_to_ns(stats[next_stat].time) <= Some(frame.log_time_ns)
            {
                recorder.write_stats(stats[next_stat])?;
                next_stat += 1;
            }
            recorder.write_frame(frame.as_ref())?;
        }
        for record in &stats[next_stat..] {
            recorder.write_stats(record)?;
        }
        let mut entries = BTreeMap::new();
        entries.insert("source".to_string(), source.display().to_string());
        entries.insert("resumed_at_time_s".to_string(), last.time.to_string());
        entries.insert("frames_copied".to_string(), old.frames().len().to_string());
        entries.insert(
            "source_truncated".to_string(),
            old.truncation().is_some().to_string(),
        );
        recorder.write_metadata(RESUME_METADATA, entries)?;
        recorder.flush()?;
        if in_place {
            std::fs::rename(&target, destination).map_err(|source| IoError::Rename {
                from: target.clone(),
                to: destination.to_path_buf(),
                source,
            })?;
            // The open file handle follows the rename (POSIX); later writes land in `destination`.
            recorder.path = destination.to_path_buf();
        }
        let point = ResumePoint {
            last_stats: stats.last().map(|s| (*s).clone()),
            frames_copied: old.frames().len(),
            source_truncated: old.truncation().is_some(),
            frame: last,
        };
        Ok((recorder, point))
    }

    /// The file being written.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Number of frames written so far.
    #[must_use]
    pub fn frames_written(&self) -> u64 {
        self.frames
    }

    /// Writes a metadata record (e.g. `wallsph.scene`, `wallsph.parameters`, `wallsph.build`).
    /// Metadata records sit between chunks, so they survive a crash once written.
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), IoError> {
        self.writer
            .write_metadata(&Metadata {
                name: name.to_string(),
                metadata: entries,
            })
            .map_err(|e| IoError::write(&self.path, e))?;
        self.flush()
    }

    /// Writes the wall geometry on `/walls` at simulated time `time` (s).
    pub fn write_walls(&mut self, time: f64, walls: &[Wall]) -> Result<(), IoError> {
        let log_time = time_to_ns(time).ok_or(IoError::BadTime { time })?;
        let data = encode_scene_update(walls, log_time);
        self.write_message(self.walls, log_time, &data)
    }

    /// Writes one particle frame on `/particles`. All slices must have one entry per particle.
    pub fn write_frame(&mut self, frame: FrameRef<'_>) -> Result<(), IoError> {
        let expected = frame.positions.len();
        for (field, actual) in [
            ("velocities", frame.velocities.len()),
            ("densities", frame.densities.len()),
            ("pressures", frame.pressures.len()),
        ] {
            if actual != expected {
                return Err(IoError::LengthMismatch {
                    field,
                    expected,
                    actual,
                    time: frame.time,
                });
            }
        }
        let log_time = time_to_ns(frame.time).ok_or(IoError::BadTime { time: frame.time })?;
        let mut buffer = std::mem::take(&mut self.buffer);
        encode_point_cloud(&frame, log_time, &mut buffer);
        let result = self.write_message(self.particles, log_time, &buffer);
        self.buffer = buffer;
        result?;
        self.frames += 1;
        Ok(())
    }

    /// Writes one step record on `/stats`, logged at the record's simulated time.
    pub fn write_stats(&mut self, record: &StepRecord) -> Result<(), IoError> {
        let log_time = time_to_ns(record.time).ok_or(IoError::BadTime { time: record.time })?;
        let data = serde_json::to_vec(record).expect("a StepRecord always serializes");
        self.write_message(self.stats, log_time, &data)?;
        self.stats_written += 1;
        Ok(())
    }

    fn write_message(&mut self, channel: u16, log_time: u64, data: &[u8]) -> Result<(), IoError> {
        let header = MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        self.sequence = self.sequence.wrapping_add(1);
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| IoError::write(&self.path, e))?;
        self.pending_bytes += data.len() as u64;
        if self.pending_bytes >= self.options.chunk_size
            || self.last_flush.elapsed() >= self.options.flush_interval
        {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the current chunk and hands everything written so far to the operating system.
    /// After it returns, a kill loses nothing written before the call.
    pub fn flush(&mut self) -> Result<(), IoError> {
        self.writer
            .flush()
            .map_err(|e| IoError::write(&self.path, e))?;
        self.pending_bytes = 0;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Writes the summary section (schemas, channels, statistics, chunk and metadata indexes)
    /// and the footer, and closes the file.
    pub fn finish(mut self) -> Result<RecordingSummary, IoError> {
        self.writer
            .finish()
            .map_err(|e| IoError::write(&self.path, e))?;
        let Recorder {
            path,
            writer,
            frames,
            stats_written,
            ..
        } = self;
        let mut file = writer.into_inner();
        std::io::Write::flush(&mut file).map_err(|e| IoError::write(&path, e.into()))?;
        drop(file);
        let file_size = std::fs::metadata(&path)
            .map_err(|source| IoError::Read {
                path: path.clone(),
                source,
            })?
            .len();
        Ok(RecordingSummary {
            path,
            frames,
            stats: stats_written,
            file_size,
        })
    }
}

/// Adds the three channels with their schemas; returns their ids (particles, stats, walls).
fn register_channels(
    writer: &mut mcap::Writer<BufWriter<File>>,
) -> Result<(u16, u16, u16), mcap::McapError> {
    let no_metadata = BTreeMap::new();
    let point_cloud = PointCloud::get_schema().expect("foxglove.PointCloud has a schema");
    let schema = writer.add_schema(&point_cloud.name, &point_cloud.encoding, &point_cloud.data)?;
    let particles = writer.add_channel(schema, PARTICLES_TOPIC, "protobuf", &no_metadata)?;
    let schema = writer.add_schema(
        "wallsph.StepStats",
        "jsonschema",
        STATS_JSON_SCHEMA.as_bytes(),
    )?;
    let stats = writer.add_channel(schema, STATS_TOPIC, "json", &no_metadata)?;
    let scene_update = SceneUpdate::get_schema().expect("foxglove.SceneUpdate has a schema");
    let schema = writer.add_schema(
        &scene_update.name,
        &scene_update.encoding,
        &scene_update.data,
    )?;
    let walls = writer.add_channel(schema, WALLS_TOPIC, "protobuf", &no_metadata)?;
    Ok((particles, stats, walls))
}

/// True when both paths name the same file (or the same not-yet-existing path).
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}
