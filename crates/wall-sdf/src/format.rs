//! The on-disk layout of a baked field: a 32-byte header and an rkyv 0.8 archive of [`FieldData`].
//!
//! ```text
//! offset  size  what
//!      0     8  magic  b"WALLSDF\0"
//!      8     4  format version (u32, little endian) = FORMAT_VERSION
//!     12     4  header size (u32) = 32
//!     16     8  archive length in bytes (u64)
//!     24     8  checksum of the archive bytes (u64, `checksum64`)
//!     32     …  rkyv archive of FieldData (16-byte aligned when the file is mapped or read
//!               into an AlignedVec)
//! ```
//! The checksum makes any changed byte an error (rkyv's validation alone accepts a flipped bit
//! inside a float); the archive carries the magic and version again so a bare archive is
//! self-describing.

use rkyv::{Archive, Deserialize, Serialize};

/// First eight bytes of every field file.
pub const MAGIC: [u8; 8] = *b"WALLSDF\0";
/// Version of the file layout; bumped on any change to [`FieldData`] or the header.
pub const FORMAT_VERSION: u32 = 1;
/// Header size in bytes; the archive starts here.
pub const HEADER_BYTES: usize = 32;
/// Cells along each edge of a block.
pub const BLOCK_CELLS: usize = 8;
/// Grid nodes along each edge of a block (blocks share their face nodes with neighbours, so
/// every trilinear lookup reads one block).
pub const BLOCK_NODES: usize = BLOCK_CELLS + 1;
/// Grid nodes stored per block, x fastest: `x + 9 (y + 9 z)`.
pub const NODES_PER_BLOCK: usize = BLOCK_NODES * BLOCK_NODES * BLOCK_NODES;
/// Marks an empty (not stored) block in [`FieldData::block_slots`].
pub const EMPTY_SLOT: u32 = u32::MAX;

/// A baked narrow-band signed distance field, as stored (plain data, no SIMD types).
#[derive(Archive, Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct FieldData {
    /// [`MAGIC`].
    pub magic: [u8; 8],
    /// [`FORMAT_VERSION`].
    pub format_version: u32,
    /// World position of grid node (0, 0, 0), m.
    pub origin: [f32; 3],
    /// Grid spacing, m.
    pub cell_size: f32,
    /// Number of blocks along x, y, z; the grid has `8 × block_counts` cells per axis.
    pub block_counts: [u32; 3],
    /// Half-width of the stored band, m: distances are exact-to-interpolation for |φ| ≤ band
    /// and clamped to ±band beyond it.
    pub band: f32,
    /// Per block (x fastest), the index into `blocks`, or [`EMPTY_SLOT`].
    pub block_slots: Vec<u32>,
    /// Per block: signed distance at the block centre (m) and the unit normal there, used for
    /// the sign and direction of empty blocks.
    pub coarse: Vec<[f32; 4]>,
    /// Node values (m) of the stored blocks.
    pub blocks: Vec<[f32; NODES_PER_BLOCK]>,
    /// Where the field came from.
    pub provenance: Provenance,
}

/// What a field was baked from, so that a stale field can be detected.
#[derive(Archive, Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct Provenance {
    /// Version of the baker (`wall-sdf` crate version) that wrote the field.
    pub baker_version: String,
    /// How the sign was decided (`"pseudo-normal"`, `"winding-number"`, `"unsigned"`,
    /// `"analytic"`).
    pub sign_mode: String,
    /// The meshes (empty for a field sampled from an analytic shape).
    pub sources: Vec<SourceMesh>,
}

/// One mesh in a field and the transform applied to it at bake time.
#[derive(Archive, Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct SourceMesh {
    /// The mesh file as given to the baker.
    pub path: String,
    /// `checksum64` of the file's bytes, as 16 hex digits.
    pub content_hash: String,
    /// Uniform-or-not scale applied first (per axis).
    pub scale: [f32; 3],
    /// Rotation applied second, a unit quaternion (x, y, z, w).
    pub rotation: [f32; 4],
    /// Translation applied last, m.
    pub translation: [f32; 3],
    /// Triangles read from the file.
    pub triangle_count: u64,
}

/// A 64-bit checksum of `bytes`: word-wise multiply–rotate mixing, in which each step is a
/// bijection of the running state, so any single changed 8-byte word changes the result.
#[must_use]
pub fn checksum64(bytes: &[u8]) -> u64 {
    const PRIME: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut state: u64 = 0xcbf2_9ce4_8422_2325 ^ (bytes.len() as u64);
    let mut chunks = bytes.chunks_exact(8);
    for chunk in &mut chunks {
        let mut word = [0u8; 8];
        word.copy_from_slice(chunk);
        state = (state ^ u64::from_le_bytes(word))
            .wrapping_mul(PRIME)
            .rotate_left(29);
    }
    let mut tail = [0u8; 8];
    tail[..chunks.remainder().len()].copy_from_slice(chunks.remainder());
    state = (state ^ u64::from_le_bytes(tail))
        .wrapping_mul(PRIME)
        .rotate_left(29);
    state ^ (state >> 32)
}
