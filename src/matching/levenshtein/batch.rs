//! The per-code minimum of the audio distance over a whole database, four windows at a time.

use super::{saturate, Column, QueryMasks};
use crate::{Error, Result};

/// `out_pos` value of a code no eligible window holds; its `out_dist` is `u32::MAX`.
pub const NO_POSITION: u32 = u32::MAX;

/// Per code id, the smallest distance between the query and the windows holding that code, and
/// the position of that window (DESIGN.md §6, step 2), without allocating.
///
/// `windows` is a structure-of-arrays buffer of P windows of `width` symbols each, window p at
/// `windows[p*width..(p+1)*width]`; `codes[p]` is the code id at position p. Only positions for
/// which `eligible(p)` holds are compared (for example: a full step of codes follows p in its
/// clip). `out_dist` and `out_pos` are indexed by code id, so they must be as long as the
/// codebook; they are overwritten: codes no eligible window holds get `u32::MAX` and
/// [`NO_POSITION`]. Ties keep the first (lowest) position.
///
/// Fails, leaving the outputs untouched, when the buffer sizes disagree or a code id is outside
/// `out_dist`.
pub fn min_per_code(
    masks: &QueryMasks,
    windows: &[u32],
    width: usize,
    codes: &[u32],
    eligible: impl Fn(usize) -> bool,
    out_dist: &mut [u32],
    out_pos: &mut [u32],
) -> Result<()> {
    if windows.len() != codes.len().saturating_mul(width) {
        return Err(Error::invalid(format!(
            "{} window symbols for {} positions of width {}",
            windows.len(),
            codes.len(),
            width
        )));
    }
    if out_dist.len() != out_pos.len() {
        return Err(Error::invalid(format!(
            "per-code outputs of different lengths: {} distances, {} positions",
            out_dist.len(),
            out_pos.len()
        )));
    }
    if u32::try_from(codes.len()).is_err() {
        return Err(Error::invalid("more than u32::MAX positions"));
    }
    if let Some(p) = codes.iter().position(|&c| c as usize >= out_dist.len()) {
        return Err(Error::invalid(format!(
            "code {} at position {p} is outside a codebook of {}",
            codes[p],
            out_dist.len()
        )));
    }
    out_dist.fill(u32::MAX);
    out_pos.fill(NO_POSITION);
    // Eligible positions are gathered LANES at a time and compared together, in position order.
    let mut batch = [0usize; LANES];
    let mut filled = 0;
    for p in (0..codes.len()).filter(|&p| eligible(p)) {
        batch[filled] = p;
        filled += 1;
        if filled == LANES {
            let dists = distances(masks, windows, width, &batch);
            for (&p, &d) in batch.iter().zip(&dists) {
                keep_min(p, d, codes, out_dist, out_pos);
            }
            filled = 0;
        }
    }
    for &p in &batch[..filled] {
        let d = masks.distance(&windows[p * width..(p + 1) * width]);
        keep_min(p, d, codes, out_dist, out_pos);
    }
    Ok(())
}

/// Windows compared at once. Their bit-vector chains are independent, so the processor overlaps
/// them; one chain alone leaves it waiting on each column's dependencies.
const LANES: usize = 4;

/// Records distance `d` of position `p` if it beats its code's best; ties keep the earlier one.
/// The callers have checked the code ids and that positions fit in a `u32`.
#[inline(always)]
fn keep_min(p: usize, d: u32, codes: &[u32], out_dist: &mut [u32], out_pos: &mut [u32]) {
    let code = codes[p] as usize;
    if d < out_dist[code] {
        out_dist[code] = d;
        out_pos[code] = p as u32;
    }
}

/// The distances between the query and the windows at `starts`, all of `width` symbols.
#[inline(always)]
fn distances(
    masks: &QueryMasks,
    windows: &[u32],
    width: usize,
    starts: &[usize; LANES],
) -> [u32; LANES] {
    let m = masks.query_len();
    if m == 0 {
        return [saturate(width); LANES];
    }
    let texts = starts.map(|p| &windows[p * width..(p + 1) * width]);
    let mut columns = [Column::new(m); LANES];
    for j in 0..width {
        for (column, text) in columns.iter_mut().zip(&texts) {
            column.advance(masks.mask(text[j]));
        }
    }
    columns.map(|c| saturate(c.score))
}
