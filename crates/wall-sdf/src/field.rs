//! The baked narrow-band field and its lookups: [`BakedField`] (owned), [`FieldView`] (zero-copy
//! over validated bytes) and [`MappedField`] (zero-copy over a memory-mapped file).
//!
//! All three share one lookup: trilinear interpolation of the node values inside one 8³-cell
//! block (blocks store their 9³ nodes, so a lookup never crosses blocks), the normal from the
//! gradient of that interpolant, clamping to ±band beyond the band, and the stored coarse sign
//! and direction for empty blocks. Outside the grid (which covers the meshes plus a margin of at
//! least the band) the field is fluid: `+band`, normal pointing away from the grid centre.

use std::fs::File;
use std::path::{Path, PathBuf};

use glam::{UVec3, Vec3};
use rkyv::rancor;
use rkyv::util::AlignedVec;

use crate::format::{
    ArchivedFieldData, BLOCK_CELLS, BLOCK_NODES, EMPTY_SLOT, FORMAT_VERSION, FieldData,
    HEADER_BYTES, MAGIC, NODES_PER_BLOCK, checksum64,
};
use crate::{Sdf, SdfError};

/// Sizes of a baked field, for reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FieldStats {
    /// Blocks in the grid (stored or not).
    pub total_blocks: usize,
    /// Blocks whose nodes are stored.
    pub stored_blocks: usize,
    /// Node values stored (`stored_blocks × 729`).
    pub stored_nodes: usize,
    /// Bytes of node values, block index and coarse data (≈ the file size).
    pub bytes: usize,
    /// Grid nodes per axis.
    pub grid_nodes: [usize; 3],
}

/// Geometry of the grid, converted to native floats once.
#[derive(Clone, Copy, Debug)]
struct Geometry {
    origin: Vec3,
    inv_cell: f32,
    cells: Vec3,
    max_cell: UVec3,
    counts: UVec3,
    band: f32,
    center: Vec3,
}

impl Geometry {
    fn new(origin: [f32; 3], cell_size: f32, counts: [u32; 3], band: f32) -> Self {
        let counts = UVec3::from_array(counts);
        let cells = counts * BLOCK_CELLS as u32;
        let origin = Vec3::from_array(origin);
        Self {
            origin,
            inv_cell: 1.0 / cell_size,
            cells: cells.as_vec3(),
            max_cell: cells - UVec3::ONE,
            counts,
            band,
            center: origin + cells.as_vec3() * (0.5 * cell_size),
        }
    }
}

/// Read access to the node storage, owned or archived.
trait NodeStore {
    fn slot(&self, block: usize) -> u32;
    fn corners(&self, slot: u32, base: usize) -> [f32; 8];
    fn coarse(&self, block: usize) -> [f32; 4];
}

/// Offsets of a cell's eight corners from its (x0, y0, z0) node in a block.
const CORNER_OFFSETS: [usize; 8] = {
    let n = BLOCK_NODES;
    [0, 1, n, n + 1, n * n, n * n + 1, n * n + n, n * n + n + 1]
};

#[inline]
fn sample<S: NodeStore>(g: &Geometry, store: &S, p: Vec3) -> (f32, Vec3) {
    let local = (p - g.origin) * g.inv_cell;
    if !(local.cmpge(Vec3::ZERO).all() && local.cmplt(g.cells).all()) {
        // Outside the grid, or a non-finite query: fluid beyond the band.
        let away = (p - g.center).try_normalize().unwrap_or(Vec3::Y);
        return (g.band, away);
    }
    let cell = local.floor();
    let frac = local - cell;
    let cell = cell.as_uvec3().min(g.max_cell);
    let block = cell / BLOCK_CELLS as u32;
    let within = cell % BLOCK_CELLS as u32;
    let block_index = (block.x + g.counts.x * (block.y + g.counts.y * block.z)) as usize;
    let slot = store.slot(block_index);
    if slot == EMPTY_SLOT {
        let c = store.coarse(block_index);
        return (g.band.copysign(c[0]), Vec3::new(c[1], c[2], c[3]));
    }
    let base =
        within.x as usize + BLOCK_NODES * (within.y as usize + BLOCK_NODES * within.z as usize);
    let [c000, c100, c010, c110, c001, c101, c011, c111] = store.corners(slot, base);
    let (fx, fy, fz) = (frac.x, frac.y, frac.z);
    let e00 = c000 + fx * (c100 - c000);
    let e10 = c010 + fx * (c110 - c010);
    let e01 = c001 + fx * (c101 - c001);
    let e11 = c011 + fx * (c111 - c011);
    let f0 = e00 + fy * (e10 - e00);
    let f1 = e01 + fy * (e11 - e01);
    let value = f0 + fz * (f1 - f0);
    let dx0 = (c100 - c000) + fy * ((c110 - c010) - (c100 - c000));
    let dx1 = (c101 - c001) + fy * ((c111 - c011) - (c101 - c001));
    let gradient = Vec3::new(
        dx0 + fz * (dx1 - dx0),
        (e10 - e00) + fz * ((e11 - e01) - (e10 - e00)),
        f1 - f0,
    );
    let normal = match gradient.try_normalize() {
        Some(n) => n,
        None => {
            let c = store.coarse(block_index);
            Vec3::new(c[1], c[2], c[3])
        }
    };
    (value.clamp(-g.band, g.band), normal)
}

struct OwnedStore<'a>(&'a FieldData);

impl NodeStore for OwnedStore<'_> {
    #[inline]
    fn slot(&self, block: usize) -> u32 {
        self.0.block_slots[block]
    }
    #[inline]
    fn corners(&self, slot: u32, base: usize) -> [f32; 8] {
        let values = &self.0.blocks[slot as usize];
        CORNER_OFFSETS.map(|o| values[base + o])
    }
    #[inline]
    fn coarse(&self, block: usize) -> [f32; 4] {
        self.0.coarse[block]
    }
}

struct ArchivedStore<'a>(&'a ArchivedFieldData);

impl NodeStore for ArchivedStore<'_> {
    #[inline]
    fn slot(&self, block: usize) -> u32 {
        self.0.block_slots[block].to_native()
    }
    #[inline]
    fn corners(&self, slot: u32, base: usize) -> [f32; 8] {
        let values = &self.0.blocks[slot as usize];
        CORNER_OFFSETS.map(|o| values[base + o].to_native())
    }
    #[inline]
    fn coarse(&self, block: usize) -> [f32; 4] {
        self.0.coarse[block].map(|v| v.to_native())
    }
}

/// A baked narrow-band signed distance field held in memory (see the module docs for the lookup).
#[derive(Clone, Debug)]
pub struct BakedField {
    data: FieldData,
    geometry: Geometry,
}

impl BakedField {
    /// Wraps field data after checking it (the same checks as loading a file).
    ///
    /// # Errors
    /// [`SdfError::InvalidField`] naming the inconsistency.
    pub fn from_data(data: FieldData) -> Result<Self, SdfError> {
        check_fields(&Plain(&data)).map_err(|reason| SdfError::InvalidField {
            source_name: "<in-memory field>".into(),
            reason,
        })?;
        let geometry = Geometry::new(data.origin, data.cell_size, data.block_counts, data.band);
        Ok(Self { data, geometry })
    }

    /// The stored data.
    #[must_use]
    pub fn data(&self) -> &FieldData {
        &self.data
    }

    /// Block and byte counts.
    #[must_use]
    pub fn stats(&self) -> FieldStats {
        stats(
            self.data.block_counts,
            self.data.blocks.len(),
            self.data.block_slots.len(),
        )
    }

    /// The file image: header plus archive, in a 16-byte aligned buffer.
    ///
    /// # Errors
    /// [`SdfError::InvalidField`] if rkyv cannot serialise (an archive over 2 GiB).
    pub fn to_file_bytes(&self) -> Result<AlignedVec, SdfError> {
        let archive = self.archive()?;
        let mut out = AlignedVec::<16>::with_capacity(HEADER_BYTES + archive.len());
        out.extend_from_slice(&header(&archive));
        out.extend_from_slice(&archive);
        Ok(out)
    }

    fn archive(&self) -> Result<AlignedVec, SdfError> {
        rkyv::to_bytes::<rancor::Error>(&self.data).map_err(|e| SdfError::InvalidField {
            source_name: "<serialiser>".into(),
            reason: format!("cannot serialise the field: {e}"),
        })
    }

    /// Writes the field to `path` (creating or replacing it).
    ///
    /// # Errors
    /// [`SdfError::Io`] naming the file.
    pub fn write(&self, path: &Path) -> Result<(), SdfError> {
        use std::io::Write;
        let archive = self.archive()?;
        let io = |source| SdfError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut file = std::io::BufWriter::new(File::create(path).map_err(io)?);
        file.write_all(&header(&archive)).map_err(io)?;
        file.write_all(&archive).map_err(io)?;
        file.flush().map_err(io)
    }

    /// Parses and validates a file image (header + archive) and copies it into an owned field.
    ///
    /// `bytes` need not be aligned: it is copied into an aligned buffer first.
    ///
    /// # Errors
    /// [`SdfError::InvalidField`] with the reason (wrong magic or version, truncated, checksum
    /// mismatch, invalid archive, inconsistent sizes, non-finite values).
    pub fn from_file_bytes(bytes: &[u8]) -> Result<Self, SdfError> {
        let mut aligned = AlignedVec::<16>::with_capacity(bytes.len());
        aligned.extend_from_slice(bytes);
        let view = FieldView::from_file_bytes(&aligned)?;
        view.to_owned_field()
    }

    /// Reads and validates the field file at `path` into memory.
    ///
    /// # Errors
    /// [`SdfError::Io`] if it cannot be read, [`SdfError::InvalidField`] naming the file and the
    /// fault otherwise.
    pub fn read(path: &Path) -> Result<Self, SdfError> {
        let bytes = std::fs::read(path).map_err(|source| SdfError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_file_bytes(&bytes).map_err(|e| e.with_source_name(path))
    }
}

impl Sdf for BakedField {
    fn distance(&self, p: Vec3) -> f32 {
        sample(&self.geometry, &OwnedStore(&self.data), p).0
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        sample(&self.geometry, &OwnedStore(&self.data), p).1
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        sample(&self.geometry, &OwnedStore(&self.data), p)
    }
}

/// A zero-copy view of a validated field file image (header + rkyv archive) in memory.
#[derive(Clone, Copy)]
pub struct FieldView<'a> {
    archived: &'a ArchivedFieldData,
    geometry: Geometry,
}

impl std::fmt::Debug for FieldView<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FieldView")
            .field("geometry", &self.geometry)
            .field("stored_blocks", &self.archived.blocks.len())
            .finish()
    }
}

impl<'a> FieldView<'a> {
    /// Validates `bytes` (header, checksum, rkyv/bytecheck structure, then sizes and values)
    /// and views it without copying.
    ///
    /// `bytes` must start 16-byte aligned — a memory map or an [`AlignedVec`] is; a misaligned
    /// buffer is reported as an error, never read.
    ///
    /// # Errors
    /// [`SdfError::InvalidField`] with the reason.
    pub fn from_file_bytes(bytes: &'a [u8]) -> Result<Self, SdfError> {
        let invalid = |reason: String| SdfError::InvalidField {
            source_name: "<bytes>".into(),
            reason,
        };
        let archive = check_header(bytes).map_err(invalid)?;
        if archive.as_ptr().align_offset(16) != 0 {
            return Err(invalid(
                "the archive is not 16-byte aligned in memory; load it through a memory map or \
                 an rkyv AlignedVec (BakedField::from_file_bytes copies for you)"
                    .into(),
            ));
        }
        let archived = rkyv::access::<ArchivedFieldData, rancor::Error>(archive)
            .map_err(|e| invalid(format!("the archive fails validation: {e}")))?;
        check_fields(&Archived(archived)).map_err(invalid)?;
        let geometry = Geometry::new(
            archived.origin.map(|v| v.to_native()),
            archived.cell_size.to_native(),
            archived.block_counts.map(|v| v.to_native()),
            archived.band.to_native(),
        );
        Ok(Self { archived, geometry })
    }

    /// The archived data (provenance, sizes), read in place.
    #[must_use]
    pub fn archived(&self) -> &'a ArchivedFieldData {
        self.archived
    }

    /// Block and byte counts.
    #[must_use]
    pub fn stats(&self) -> FieldStats {
        stats(
            self.archived.block_counts.map(|v| v.to_native()),
            self.archived.blocks.len(),
            self.archived.block_slots.len(),
        )
    }

    /// Copies the view into an owned field.
    ///
    /// # Errors
    /// [`SdfError::InvalidField`] if deserialisation fails (it does not for a validated view).
    pub fn to_owned_field(&self) -> Result<BakedField, SdfError> {
        let data = rkyv::deserialize::<FieldData, rancor::Error>(self.archived).map_err(|e| {
            SdfError::InvalidField {
                source_name: "<bytes>".into(),
                reason: format!("cannot deserialise: {e}"),
            }
        })?;
        BakedField::from_data(data)
    }
}

impl Sdf for FieldView<'_> {
    fn distance(&self, p: Vec3) -> f32 {
        sample(&self.geometry, &ArchivedStore(self.archived), p).0
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        sample(&self.geometry, &ArchivedStore(self.archived), p).1
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        sample(&self.geometry, &ArchivedStore(self.archived), p)
    }
}

/// A field file mapped into memory and validated once; lookups read the mapped pages in place.
pub struct MappedField {
    // Field order matters: `view` borrows `map` and is dropped first.
    view: FieldView<'static>,
    map: memmap2::Mmap,
    path: PathBuf,
}

impl std::fmt::Debug for MappedField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MappedField")
            .field("path", &self.path)
            .field("bytes", &self.map.len())
            .field("view", &self.view)
            .finish()
    }
}

impl MappedField {
    /// Maps `path` read-only and validates it (header, checksum, archive, sizes, values).
    ///
    /// The file must not be modified while mapped (as for any memory map): replace field files
    /// by writing a new file and renaming it over the old one.
    ///
    /// # Errors
    /// [`SdfError::Io`] if it cannot be opened or mapped; [`SdfError::InvalidField`] naming the
    /// file and the fault.
    pub fn open(path: &Path) -> Result<Self, SdfError> {
        let io = |source| SdfError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = File::open(path).map_err(io)?;
        // SAFETY: the map is read-only and private to this struct. The remaining hazard of any
        // file mapping — another process truncating or rewriting the file while it is mapped —
        // is documented above as a precondition; the bytes are validated here before any use.
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(io)?;
        let bytes: &[u8] = &map;
        // SAFETY: the mapping's address range stays valid and unchanged until `map` is dropped,
        // however `MappedField` moves (moving an `Mmap` does not move the mapping). The
        // 'static view is stored next to `map`, dropped before it (field order), and only ever
        // handed out re-borrowed for the lifetime of `&self`.
        let bytes: &'static [u8] =
            unsafe { std::slice::from_raw_parts(bytes.as_ptr(), bytes.len()) };
        let view = FieldView::from_file_bytes(bytes).map_err(|e| e.with_source_name(path))?;
        Ok(Self {
            view,
            map,
            path: path.to_path_buf(),
        })
    }

    /// The zero-copy view, borrowed from this mapping.
    #[must_use]
    pub fn view(&self) -> FieldView<'_> {
        self.view
    }

    /// The mapped file.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Sdf for MappedField {
    fn distance(&self, p: Vec3) -> f32 {
        self.view.distance(p)
    }
    fn normal(&self, p: Vec3) -> Vec3 {
        self.view.normal(p)
    }
    fn distance_and_normal(&self, p: Vec3) -> (f32, Vec3) {
        self.view.distance_and_normal(p)
    }
}

fn stats(counts: [u32; 3], stored_blocks: usize, total_blocks: usize) -> FieldStats {
    let stored_nodes = stored_blocks * NODES_PER_BLOCK;
    FieldStats {
        total_blocks,
        stored_blocks,
        stored_nodes,
        bytes: stored_nodes * 4 + total_blocks * (4 + 16),
        grid_nodes: counts.map(|c| c as usize * BLOCK_CELLS + 1),
    }
}

/// The 32-byte header for `archive` (see `format.rs`).
fn header(archive: &[u8]) -> [u8; HEADER_BYTES] {
    let mut h = [0u8; HEADER_BYTES];
    h[..8].copy_from_slice(&MAGIC);
    h[8..12].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
    h[12..16].copy_from_slice(&(HEADER_BYTES as u32).to_le_bytes());
    h[16..24].copy_from_slice(&(archive.len() as u64).to_le_bytes());
    h[24..32].copy_from_slice(&checksum64(archive).to_le_bytes());
    h
}

/// Checks the 32-byte header and returns the archive bytes after it.
fn check_header(bytes: &[u8]) -> Result<&[u8], String> {
    if bytes.len() < HEADER_BYTES {
        return Err(format!(
            "truncated: {} bytes, shorter than the {HEADER_BYTES}-byte header",
            bytes.len()
        ));
    }
    if bytes[..8] != MAGIC {
        return Err(format!(
            "not a wall-sdf field: magic is {:?}, expected {:?}",
            String::from_utf8_lossy(&bytes[..8]),
            String::from_utf8_lossy(&MAGIC)
        ));
    }
    let word32 =
        |at: usize| u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    let word64 = |at: usize| {
        let mut w = [0u8; 8];
        w.copy_from_slice(&bytes[at..at + 8]);
        u64::from_le_bytes(w)
    };
    let version = word32(8);
    if version != FORMAT_VERSION {
        return Err(format!(
            "format version {version}, but this build reads version {FORMAT_VERSION}; re-bake the \
             field with this version's `cargo xtask bake`"
        ));
    }
    let header = word32(12);
    if header as usize != HEADER_BYTES {
        return Err(format!("header size {header}, expected {HEADER_BYTES}"));
    }
    let length = word64(16);
    let available = (bytes.len() - HEADER_BYTES) as u64;
    if length != available {
        return Err(format!(
            "{} the header announces a {length}-byte archive but {available} bytes follow it",
            if length > available {
                "truncated:"
            } else {
                "trailing bytes:"
            }
        ));
    }
    let archive = &bytes[HEADER_BYTES..];
    let stored = word64(24);
    let actual = checksum64(archive);
    if stored != actual {
        return Err(format!(
            "corrupted: checksum {actual:016x} of the archive differs from the stored {stored:016x}"
        ));
    }
    Ok(archive)
}

/// The field values the consistency checks need, from owned or archived data.
trait FieldParts {
    fn magic(&self) -> [u8; 8];
    fn version(&self) -> u32;
    fn origin(&self) -> [f32; 3];
    fn cell_size(&self) -> f32;
    fn band(&self) -> f32;
    fn counts(&self) -> [u32; 3];
    fn slots(&self) -> Box<dyn Iterator<Item = u32> + '_>;
    fn slot_count(&self) -> usize;
    fn coarse_count(&self) -> usize;
    fn block_count(&self) -> usize;
    fn values_finite(&self) -> bool;
    fn coarse_finite(&self) -> bool;
}

struct Plain<'a>(&'a FieldData);
struct Archived<'a>(&'a ArchivedFieldData);

impl FieldParts for Plain<'_> {
    fn magic(&self) -> [u8; 8] {
        self.0.magic
    }
    fn version(&self) -> u32 {
        self.0.format_version
    }
    fn origin(&self) -> [f32; 3] {
        self.0.origin
    }
    fn cell_size(&self) -> f32 {
        self.0.cell_size
    }
    fn band(&self) -> f32 {
        self.0.band
    }
    fn counts(&self) -> [u32; 3] {
        self.0.block_counts
    }
    fn slots(&self) -> Box<dyn Iterator<Item = u32> + '_> {
        Box::new(self.0.block_slots.iter().copied())
    }
    fn slot_count(&self) -> usize {
        self.0.block_slots.len()
    }
    fn coarse_count(&self) -> usize {
        self.0.coarse.len()
    }
    fn block_count(&self) -> usize {
        self.0.blocks.len()
    }
    fn values_finite(&self) -> bool {
        self.0.blocks.iter().flatten().all(|v| v.is_finite())
    }
    fn coarse_finite(&self) -> bool {
        self.0.coarse.iter().flatten().all(|v| v.is_finite())
    }
}

impl FieldParts for Archived<'_> {
    fn magic(&self) -> [u8; 8] {
        self.0.magic
    }
    fn version(&self) -> u32 {
        self.0.format_version.to_native()
    }
    fn origin(&self) -> [f32; 3] {
        self.0.origin.map(|v| v.to_native())
    }
    fn cell_size(&self) -> f32 {
        self.0.cell_size.to_native()
    }
    fn band(&self) -> f32 {
        self.0.band.to_native()
    }
    fn counts(&self) -> [u32; 3] {
        self.0.block_counts.map(|v| v.to_native())
    }
    fn slots(&self) -> Box<dyn Iterator<Item = u32> + '_> {
        Box::new(self.0.block_slots.iter().map(|v| v.to_native()))
    }
    fn slot_count(&self) -> usize {
        self.0.block_slots.len()
    }
    fn coarse_count(&self) -> usize {
        self.0.coarse.len()
    }
    fn block_count(&self) -> usize {
        self.0.blocks.len()
    }
    fn values_finite(&self) -> bool {
        self.0
            .blocks
            .iter()
            .flatten()
            .all(|v| v.to_native().is_finite())
    }
    fn coarse_finite(&self) -> bool {
        self.0
            .coarse
            .iter()
            .flatten()
            .all(|v| v.to_native().is_finite())
    }
}

/// The semantic checks every loaded field passes, so that lookups never index out of bounds.
fn check_fields(f: &dyn FieldParts) -> Result<(), String> {
    if f.magic() != MAGIC {
        return Err("archive magic is wrong".into());
    }
    if f.version() != FORMAT_VERSION {
        return Err(format!(
            "archive format version {} differs from {FORMAT_VERSION}",
            f.version()
        ));
    }
    let cell = f.cell_size();
    if !(cell.is_finite() && cell > 0.0) {
        return Err(format!("cell size {cell} m is not a finite length > 0"));
    }
    let band = f.band();
    if !(band.is_finite() && band > 0.0) {
        return Err(format!("band {band} m is not a finite length > 0"));
    }
    if !f.origin().iter().all(|v| v.is_finite()) {
        return Err(format!("origin {:?} is not finite", f.origin()));
    }
    let counts = f.counts();
    // Cell indices must stay exact in f32 and in u32 arithmetic.
    const MAX_BLOCKS_PER_AXIS: u32 = 1 << 16;
    if counts.iter().any(|&c| c == 0 || c > MAX_BLOCKS_PER_AXIS) {
        return Err(format!(
            "block counts {counts:?} must each be in 1..={MAX_BLOCKS_PER_AXIS}"
        ));
    }
    let total = counts.iter().map(|&c| c as u64).product::<u64>();
    if total > u32::MAX as u64 {
        return Err(format!("{total} blocks exceed the u32 index range"));
    }
    if f.slot_count() as u64 != total || f.coarse_count() as u64 != total {
        return Err(format!(
            "block counts {counts:?} give {total} blocks, but the index has {} slots and {} \
             coarse entries",
            f.slot_count(),
            f.coarse_count()
        ));
    }
    let stored = f.block_count();
    if let Some((i, s)) = f
        .slots()
        .enumerate()
        .find(|&(_, s)| s != EMPTY_SLOT && s as usize >= stored)
    {
        return Err(format!(
            "block {i} points at stored block {s}, but only {stored} are stored"
        ));
    }
    if !f.values_finite() {
        return Err("a stored distance value is NaN or infinite".into());
    }
    if !f.coarse_finite() {
        return Err("a coarse block value is NaN or infinite".into());
    }
    Ok(())
}
