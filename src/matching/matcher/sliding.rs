//! The audio pass over an [`AudioIndex`]: the same per-code minima as
//! [`min_per_code`](crate::matching::levenshtein::min_per_code), with each symbol's match mask
//! looked up once per element of the index's sequence instead of once per window holding it.
//!
//! 1. The query's match masks (Myers' `Peq`, bit i: query position i) go into a table indexed by
//!    dense symbol id; `eq[e]` is the mask of sequence element e.
//! 2. Hyyrö's bit-vector distance for the window at every start k (element s·k of the unsplit
//!    sequence, see `audio_index.rs`), with [`SLIDING_LANES`] consecutive starts side by side in
//!    u16 lanes: lane i reads column j from the phase-split `eq` at
//!    `(j mod s)·phase_len + k + i + j div s`, so a column is one contiguous load. Windows
//!    spanning two runs are computed and never read. The distance of the window at k overwrites
//!    `eq[k]` (phase 0), which later chunks no longer read.
//! 3. Per code, the smallest distance over its eligible positions, the first position on ties.
//!
//! The distances are exact for any symbols, so the result equals the window-by-window path.

use super::audio_index::{AudioIndex, MAX_SLIDING_WINDOW, SLIDING_LANES};
use super::cpu::{Avx2, Avx512Bw};
use crate::matching::levenshtein::NO_POSITION;
use crate::{Error, Result};

/// The per-stream scratch of the sliding pass for one index: about 2 bytes per distinct symbol
/// and 2 per sequence element.
#[derive(Debug, Clone, Default)]
pub(super) struct SlidingScratch {
    /// Per dense id (and one for the padding id): the query's match mask; all zero between steps.
    table: Vec<u16>,
    /// Per sequence element: its match mask, then the distance of the window starting there.
    eq: Vec<u16>,
}

impl SlidingScratch {
    pub(super) fn fit(&mut self, index: &AudioIndex) {
        let symbols = index.symbols().len() + 1;
        if self.table.len() != symbols {
            self.table = vec![0; symbols];
        }
        if self.eq.len() != index.sequence().len() {
            self.eq = vec![0; index.sequence().len()];
        }
    }

    pub(super) fn capacity(&self) -> usize {
        self.table.capacity() + self.eq.capacity()
    }
}

/// Per code, the smallest Levenshtein distance between `query` and the windows of the positions
/// where `segment_ok` holds (every position with a full step when `None`), and the first position
/// reaching it; `u32::MAX` and [`NO_POSITION`] for codes without one. `scratch` must have been
/// fitted to `index`; `query` must be as long as the index's windows.
pub(crate) fn sliding_min(
    index: &AudioIndex,
    query: &[u32],
    segment_ok: Option<&[bool]>,
    scratch: &mut SlidingScratch,
    dist: &mut [u32],
    pos: &mut [u32],
) -> Result<()> {
    let w = index.window();
    if query.len() != w || scratch.eq.len() != index.sequence().len() {
        return Err(Error::Internal(format!(
            "sliding pass: query of {} for windows of {w}, or scratch not fitted",
            query.len()
        )));
    }
    let SlidingScratch { table, eq } = scratch;
    let mut ids = [usize::MAX; MAX_SLIDING_WINDOW];
    for ((bit, &symbol), id) in query.iter().enumerate().zip(ids.iter_mut()) {
        if let Ok(k) = index.symbols().binary_search(&symbol) {
            table[k] |= 1 << bit;
            *id = k;
        }
    }
    for (e, &id) in eq.iter_mut().zip(index.sequence()) {
        *e = table[id as usize];
    }
    for &k in ids.iter().filter(|&&k| k != usize::MAX) {
        table[k] = 0;
    }
    distances_dispatch(eq, w, w, index.shift(), index.phase_len());
    for (code, (dist, pos)) in dist.iter_mut().zip(pos.iter_mut()).enumerate() {
        let mut best = (u32::MAX, NO_POSITION);
        for &[p, start] in index.positions_of(code) {
            if segment_ok.is_some_and(|ok| !ok[p as usize]) {
                continue;
            }
            let d = u32::from(eq[start as usize]);
            // Positions ascend: `<` keeps the first of equal distances.
            if d < best.0 {
                best = (d, p);
            }
        }
        (*dist, *pos) = best;
    }
    Ok(())
}

/// [`distances`] compiled for AVX2 (16 u16 lanes a register instead of SSE2's 8).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn distances_avx2(eq: &mut [u16], m: usize, w: usize, shift: usize, phase_len: usize) {
    distances(eq, m, w, shift, phase_len)
}

/// [`distances`] compiled for AVX-512 (32 u16 lanes a register).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw")]
fn distances_avx512(eq: &mut [u16], m: usize, w: usize, shift: usize, phase_len: usize) {
    distances(eq, m, w, shift, phase_len)
}

/// [`distances`] on AVX-512 or AVX2 where the CPU has it; the results are the same integers
/// either way.
fn distances_dispatch(eq: &mut [u16], m: usize, w: usize, shift: usize, phase_len: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        if Avx512Bw::detect().is_some() {
            // SAFETY: an `Avx512Bw` token exists only where run-time detection found AVX-512 F
            // and BW on this CPU (see `cpu.rs`).
            unsafe { distances_avx512(eq, m, w, shift, phase_len) };
            return;
        }
        if Avx2::detect().is_some() {
            // SAFETY: an `Avx2` token exists only where run-time detection found AVX2.
            unsafe { distances_avx2(eq, m, w, shift, phase_len) };
            return;
        }
    }
    distances(eq, m, w, shift, phase_len)
}

/// `eq` holds the match masks of a sequence split into `shift` phases of `phase_len` elements
/// (element `shift·k + r` at `r·phase_len + k`). For every start k in whole chunks of
/// [`SLIDING_LANES`] (those whose last start's window ends inside its phases), replaces `eq[k]`
/// by the distance between a query of `m` (1 to 16) symbols and the `w` symbols from element
/// `shift·k` on (see [`Column`](crate::matching::levenshtein) for the recurrence, here in u16
/// lanes).
#[inline(always)]
pub(super) fn distances(eq: &mut [u16], m: usize, w: usize, shift: usize, phase_len: usize) {
    if m == 0 || m > MAX_SLIDING_WINDOW || shift == 0 || eq.len() < shift * phase_len {
        return;
    }
    let top = (m - 1) as u32;
    let reach = (w.max(1) - 1) / shift;
    let mut start = 0;
    while start + SLIDING_LANES + reach <= phase_len {
        let mut pv = [u16::MAX; SLIDING_LANES];
        let mut mv = [0u16; SLIDING_LANES];
        let mut score = [m as u16; SLIDING_LANES];
        for j in 0..w {
            let at = (j % shift) * phase_len + start + j / shift;
            let column = &eq[at..at + SLIDING_LANES];
            for (((pv, mv), score), &e) in pv.iter_mut().zip(&mut mv).zip(&mut score).zip(column) {
                let xv = e | *mv;
                let xh = ((e & *pv).wrapping_add(*pv) ^ *pv) | e;
                let ph = *mv | !(xh | *pv);
                let mh = *pv & xh;
                *score = score
                    .wrapping_add((ph >> top) & 1)
                    .wrapping_sub((mh >> top) & 1);
                let ph = (ph << 1) | 1;
                let mh = mh << 1;
                *pv = mh | !(xv | ph);
                *mv = ph & xv;
            }
        }
        eq[start..start + SLIDING_LANES].copy_from_slice(&score);
        start += SLIDING_LANES;
    }
}

#[cfg(test)]
mod tests {
    use super::{distances, distances_dispatch, SLIDING_LANES};
    use crate::matching::levenshtein::levenshtein_dp;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The compiled forms (portable, the dispatched one, and AVX2 where the CPU has it) against
    /// the textbook programme, for every start of random sequences over small alphabets, split
    /// into 1 to 3 phases.
    #[test]
    fn lane_distances_equal_the_dynamic_programme() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for round in 0..90 {
            let m = 1 + round % 16;
            let w = if round % 3 == 0 {
                m
            } else {
                rng.random_range(1..=16)
            };
            let shift = 1 + (round / 3) % 3;
            let alphabet = rng.random_range(1..6u32);
            let query: Vec<u32> = (0..m).map(|_| rng.random_range(0..alphabet)).collect();
            let reach = (w - 1) / shift;
            let phase_len = SLIDING_LANES * rng.random_range(1..4) + reach;
            let text: Vec<u32> = (0..shift * phase_len)
                .map(|_| rng.random_range(0..alphabet + 1))
                .collect();
            let mask = |s: u32| {
                (0..m)
                    .filter(|&i| query[i] == s)
                    .fold(0u16, |a, i| a | (1 << i))
            };
            let mut masks = vec![0u16; text.len()];
            for (e, &s) in text.iter().enumerate() {
                masks[(e % shift) * phase_len + e / shift] = mask(s);
            }
            let mut results = Vec::new();
            let mut run = |f: &dyn Fn(&mut [u16])| {
                let mut eq = masks.clone();
                f(&mut eq);
                results.push(eq);
            };
            run(&|eq| distances(eq, m, w, shift, phase_len));
            run(&|eq| distances_dispatch(eq, m, w, shift, phase_len));
            #[cfg(target_arch = "x86_64")]
            if super::Avx2::detect().is_some() {
                // SAFETY: an `Avx2` token exists only where run-time detection found AVX2.
                run(&|eq| unsafe { super::distances_avx2(eq, m, w, shift, phase_len) });
            }
            for k in 0..phase_len - reach {
                let e = shift * k;
                let want = levenshtein_dp(&query, &text[e..e + w]);
                for got in &results {
                    assert_eq!(
                        u32::from(got[k]),
                        want,
                        "m {m} w {w} shift {shift} start {k}"
                    );
                }
            }
        }
    }
}
