//! The per-code minimum of the audio distance over a whole database, four windows at a time.

use super::{saturate, Column, QueryMasks, MAX_QUERY_LEN};
use crate::{Error, Result};

/// `out_pos` value of a code no eligible window holds; its `out_dist` is `u32::MAX`.
pub const NO_POSITION: u32 = u32::MAX;

/// Per code id, the smallest distance between the query and the windows holding that code, and
/// the position of that window, without allocating.
///
/// A window that shares no symbol with the query is at distance max(m, width) and skips the
/// bit-vector pass; with a large alphabet that is most windows, so the cost depends on the data
/// (see `benches/levenshtein.rs`).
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
    if width > CACHED_WIDTH {
        for p in (0..codes.len()).filter(|&p| eligible(p)) {
            let d = masks.distance(&windows[p * width..(p + 1) * width]);
            keep_min(p, d, codes, out_dist, out_pos);
        }
        return Ok(());
    }
    let disjoint = saturate(masks.query_len().max(width));
    // Windows sharing a symbol with the query are gathered LANES at a time, with the match masks
    // of their symbols (looked up once, for the test and the distance), and compared together.
    let mut batch = [0usize; LANES];
    let mut eqs = [[0u64; CACHED_WIDTH]; LANES];
    let mut filled = 0;
    for p in (0..codes.len()).filter(|&p| eligible(p)) {
        let window = &windows[p * width..(p + 1) * width];
        let mut any = 0;
        for (eq, &symbol) in eqs[filled].iter_mut().zip(window) {
            *eq = masks.mask(symbol);
            any |= *eq;
        }
        if any == 0 {
            keep_min(p, disjoint, codes, out_dist, out_pos);
            continue;
        }
        batch[filled] = p;
        filled += 1;
        if filled == LANES {
            let dists = distances(masks.query_len(), &eqs, width);
            for (&p, &d) in batch.iter().zip(&dists) {
                keep_min(p, d, codes, out_dist, out_pos);
            }
            filled = 0;
        }
    }
    for (&p, eqs) in batch.iter().zip(&eqs).take(filled) {
        keep_min(
            p,
            distance(masks.query_len(), &eqs[..width]),
            codes,
            out_dist,
            out_pos,
        );
    }
    Ok(())
}

/// Windows compared at once. Their bit-vector chains are independent, so the processor overlaps
/// them; one chain alone leaves it waiting on each column's dependencies.
const LANES: usize = 4;

/// The widest window whose match masks are cached; wider ones go through
/// [`QueryMasks::distance`] one by one.
const CACHED_WIDTH: usize = MAX_QUERY_LEN;

/// Records distance `d` of position `p` if it beats its code's best; ties keep the lower
/// position, whatever the order of the calls. The callers have checked the code ids and that
/// positions fit in a `u32`.
#[inline(always)]
fn keep_min(p: usize, d: u32, codes: &[u32], out_dist: &mut [u32], out_pos: &mut [u32]) {
    let code = codes[p] as usize;
    if (d, p as u32) < (out_dist[code], out_pos[code]) {
        out_dist[code] = d;
        out_pos[code] = p as u32;
    }
}

/// The distance between a query of `m` symbols and a window given by its match masks.
fn distance(m: usize, eqs: &[u64]) -> u32 {
    if m == 0 {
        return saturate(eqs.len());
    }
    let mut column = Column::new(m);
    let last = Column::last_row(m);
    for &eq in eqs {
        column.advance(eq, last);
    }
    saturate(column.score)
}

/// The distances between a query of `m` symbols and LANES windows of `width` symbols, given
/// by their match masks.
#[inline(always)]
fn distances(m: usize, eqs: &[[u64; CACHED_WIDTH]; LANES], width: usize) -> [u32; LANES] {
    if m == 0 {
        return [saturate(width); LANES];
    }
    let [e0, e1, e2, e3] = eqs.each_ref().map(|e| &e[..width]);
    let [mut c0, mut c1, mut c2, mut c3] = [Column::new(m); LANES];
    let last = Column::last_row(m);
    for (((&q0, &q1), &q2), &q3) in e0.iter().zip(e1).zip(e2).zip(e3) {
        c0.advance(q0, last);
        c1.advance(q1, last);
        c2.advance(q2, last);
        c3.advance(q3, last);
    }
    [c0, c1, c2, c3].map(|c| saturate(c.score))
}
