//! Building a [`BakedField`] by sampling any exact [`Sdf`] on the narrow band of a regular grid.
//!
//! Two passes, parallel over blocks (rayon):
//! 1. one query at each block centre; a block whose centre is farther than
//!    `band + half block diagonal` from the surface cannot hold a point within the band (φ is
//!    1-Lipschitz) and stays empty, keeping only the centre's sign and normal;
//! 2. the 9³ nodes of every other block are evaluated; a block whose nodes are all farther than
//!    `band + ½ cell diagonal` is dropped as well, for the same reason.
//!
//! So every point with |φ| ≤ band lies in a stored block, and memory grows with the wall's area.

use std::sync::atomic::{AtomicUsize, Ordering};

use glam::{UVec3, Vec3};
use rayon::prelude::*;

use crate::format::{
    BLOCK_CELLS, BLOCK_NODES, EMPTY_SLOT, FORMAT_VERSION, FieldData, MAGIC, NODES_PER_BLOCK,
    Provenance,
};
use crate::{BakedField, Sdf, SdfError};

/// Grid parameters of a baked field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldParams {
    /// Grid spacing, m. The distance error of trilinear interpolation grows with the square of
    /// the cell size over the surface's radius of curvature, and sharp edges are rounded
    /// within about one cell; half the fluid particle spacing is a good default.
    pub cell_size: f32,
    /// Half-width of the stored band, m: distances are stored for |φ| ≤ band and read as ±band
    /// beyond it. Must be at least the kernel support radius for the wall terms.
    pub band: f32,
    /// Padding of the grid around the geometry's bounds, m (at least `band` is used, so the
    /// field outside the grid is beyond the band).
    pub margin: f32,
    /// The most bytes the stored field may take; baking fails beforehand with the size it
    /// would need. Default 4 GiB.
    pub memory_limit_bytes: u64,
}

impl FieldParams {
    /// Parameters with `margin = band` and a 4 GiB memory limit.
    #[must_use]
    pub fn new(cell_size: f32, band: f32) -> Self {
        Self {
            cell_size,
            band,
            margin: band,
            memory_limit_bytes: 4 << 30,
        }
    }

    /// Checks that the lengths are finite and positive.
    ///
    /// # Errors
    /// [`SdfError::InvalidParameter`] naming the parameter.
    pub fn validate(&self) -> Result<(), SdfError> {
        let positive = |name: &'static str, value: f32| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(SdfError::InvalidParameter {
                    name,
                    value: value.to_string(),
                    reason: "must be a finite length > 0 m".into(),
                })
            }
        };
        positive("cell_size", self.cell_size)?;
        positive("band", self.band)?;
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return Err(SdfError::InvalidParameter {
                name: "margin",
                value: self.margin.to_string(),
                reason: "must be a finite length >= 0 m".into(),
            });
        }
        Ok(())
    }
}

/// Samples `sdf` over the box `min..max` (m, the geometry's bounds; the margin is added) on the
/// narrow band and returns the baked field. `progress(done, total)` is called from worker
/// threads as blocks finish.
///
/// `sdf` should be an exact signed distance (1-Lipschitz) for the band test to be exact.
///
/// # Errors
/// [`SdfError::InvalidParameter`] for bad lengths or bounds, [`SdfError::TooLarge`] when the
/// index or the band would exceed `params.memory_limit_bytes`.
pub fn sample_field<S: Sdf + ?Sized>(
    sdf: &S,
    min: Vec3,
    max: Vec3,
    params: &FieldParams,
    provenance: Provenance,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<BakedField, SdfError> {
    let each_node = |origin: Vec3, spacing: f32, _clamp: f32, out: &mut [f32; NODES_PER_BLOCK]| {
        for z in 0..BLOCK_NODES {
            for y in 0..BLOCK_NODES {
                for x in 0..BLOCK_NODES {
                    let offset = Vec3::new(x as f32, y as f32, z as f32) * spacing;
                    out[x + BLOCK_NODES * (y + BLOCK_NODES * z)] = sdf.distance(origin + offset);
                }
            }
        }
    };
    sample_field_with(sdf, &each_node, min, max, params, provenance, progress)
}

/// Evaluates the 9³ nodes of one block: `(first node position, spacing, clamp, out)`. Values
/// with |φ| > clamp may be written as ±clamp (clamp ≥ band + 2 cells, so every cell that
/// holds a point of the band keeps exact corners).
pub(crate) type BlockEvaluator<'a> =
    dyn Fn(Vec3, f32, f32, &mut [f32; NODES_PER_BLOCK]) + Sync + 'a;

/// [`sample_field`] with a custom block evaluator (the mesh baker's sign propagation).
pub(crate) fn sample_field_with<S: Sdf + ?Sized>(
    sdf: &S,
    evaluate_block: &BlockEvaluator<'_>,
    min: Vec3,
    max: Vec3,
    params: &FieldParams,
    provenance: Provenance,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<BakedField, SdfError> {
    params.validate()?;
    if !(min.is_finite() && max.is_finite() && max.cmpge(min).all()) {
        return Err(SdfError::InvalidParameter {
            name: "bounds",
            value: format!("{min}..{max}"),
            reason: "must be finite with max >= min on every axis".into(),
        });
    }
    let cell = params.cell_size;
    let margin = params.margin.max(params.band);
    let lo = min - Vec3::splat(margin);
    let extent = (max - min) + Vec3::splat(2.0 * margin);
    let block_size = cell * BLOCK_CELLS as f32;
    let counts_f = (extent / block_size).ceil().max(Vec3::ONE);
    let total_f = counts_f.x as f64 * counts_f.y as f64 * counts_f.z as f64;
    // Block index + coarse data: 20 bytes per block.
    let index_bytes = total_f * 20.0;
    if index_bytes > params.memory_limit_bytes as f64 || counts_f.max_element() > 65_536.0 {
        return Err(SdfError::TooLarge {
            needed_bytes: index_bytes as u64,
            limit_bytes: params.memory_limit_bytes,
            detail: format!(
                "a block index of {} × {} × {} blocks of {BLOCK_CELLS}³ cells of {cell} m",
                counts_f.x, counts_f.y, counts_f.z
            ),
        });
    }
    let counts = counts_f.as_uvec3();
    // Centre the grid on the geometry so the padding is even.
    let origin = lo - (counts.as_vec3() * block_size - extent) * 0.5;
    let total = counts.x as usize * counts.y as usize * counts.z as usize;
    let block_origin = |b: usize| {
        let x = b % counts.x as usize;
        let y = (b / counts.x as usize) % counts.y as usize;
        let z = b / (counts.x as usize * counts.y as usize);
        UVec3::new(x as u32, y as u32, z as u32) * BLOCK_CELLS as u32
    };
    let node_position = |node: UVec3| origin + node.as_vec3() * cell;

    let half_diagonal = 0.5 * block_size * 3f32.sqrt();
    let done = AtomicUsize::new(0);
    // Pass 1: coarse values at block centres.
    let coarse: Vec<[f32; 4]> = (0..total)
        .into_par_iter()
        .map(|b| {
            let centre = node_position(block_origin(b)) + Vec3::splat(0.5 * block_size);
            let (d, n) = sdf.distance_and_normal(centre);
            [d, n.x, n.y, n.z]
        })
        .collect();
    let candidates: Vec<usize> = (0..total)
        .filter(|&b| coarse[b][0].abs() <= params.band + half_diagonal)
        .collect();
    let block_bytes = (NODES_PER_BLOCK * 4) as f64;
    let candidate_bytes = candidates.len() as f64 * block_bytes + index_bytes;
    if candidate_bytes > params.memory_limit_bytes as f64 {
        return Err(SdfError::TooLarge {
            needed_bytes: candidate_bytes as u64,
            limit_bytes: params.memory_limit_bytes,
            detail: format!(
                "{} blocks near the surface of {NODES_PER_BLOCK} nodes each",
                candidates.len()
            ),
        });
    }
    let work = candidates.len();
    progress(0, work);
    // Pass 2: all nodes of the candidate blocks.
    let keep_within = params.band + 0.5 * cell * 3f32.sqrt();
    let clamp = params.band + 2.0 * cell;
    let evaluated: Vec<Option<Box<[f32; NODES_PER_BLOCK]>>> = candidates
        .par_iter()
        .map(|&b| {
            let mut values = Box::new([0f32; NODES_PER_BLOCK]);
            evaluate_block(node_position(block_origin(b)), cell, clamp, &mut values);
            let nearest = values.iter().fold(f32::INFINITY, |m, v| m.min(v.abs()));
            let finished = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(finished, work);
            (nearest <= keep_within).then_some(values)
        })
        .collect();

    let mut block_slots = vec![EMPTY_SLOT; total];
    let mut blocks = Vec::with_capacity(evaluated.iter().flatten().count());
    for (&b, values) in candidates.iter().zip(evaluated) {
        if let Some(values) = values {
            block_slots[b] = blocks.len() as u32;
            blocks.push(*values);
        }
    }
    let data = FieldData {
        magic: MAGIC,
        format_version: FORMAT_VERSION,
        origin: origin.to_array(),
        cell_size: cell,
        block_counts: counts.to_array(),
        band: params.band,
        block_slots,
        coarse,
        blocks,
        provenance,
    };
    BakedField::from_data(data).map_err(|e| match e {
        SdfError::InvalidField { reason, .. } => SdfError::InvalidParameter {
            name: "geometry",
            value: "the sampled distances".into(),
            reason: format!("sampling produced an invalid field ({reason}); is the SDF finite?"),
        },
        other => other,
    })
}
