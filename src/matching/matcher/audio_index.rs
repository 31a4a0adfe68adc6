//! A query-independent layout of the audio windows for the sliding Levenshtein pass
//! (`sliding.rs`): built once per database, shared by every stream.
//!
//! Neighbouring windows in a clip mostly overlap by W − 1 symbols: the window of position p + 1
//! is that of p shifted by one. Each run of such windows is stored once in one symbol sequence,
//! window p being `sequence[start_p..start_p + W]`; a window that does not continue its
//! predecessor (a new clip, a window the builder clamped at a take edge, any other layout)
//! starts a new run, so every layout is covered and the common one costs one symbol per position.
//! Symbols are dense ids into the sorted distinct symbols, so that a step's match-mask table has
//! one entry per symbol the database holds.

use super::data::MatchData;
use crate::{Error, Result};

/// The widest window the sliding pass takes: its match masks and distances are u16 lanes.
pub const MAX_SLIDING_WINDOW: usize = 16;

/// Windows the sliding pass compares at once (u16 lanes: four SSE2 or two AVX2 registers, enough
/// independent chains to hide each column's latency). The sequence is padded to a multiple.
pub(super) const SLIDING_LANES: usize = 32;

/// See the module notes. Owned; [`MatchData::with_audio_index`] checks it against the windows it
/// claims to index.
#[derive(Debug, Clone, PartialEq)]
pub struct AudioIndex {
    window: usize,
    codebook_size: usize,
    positions: usize,
    /// The distinct symbols of all windows, ascending; a symbol's dense id is its index.
    symbols: Vec<u32>,
    /// Dense ids; the runs of windows back to back, then padding with `symbols.len()` (an id no
    /// query symbol maps to) up to a multiple of [`SLIDING_LANES`] plus W − 1.
    sequence: Vec<u32>,
    /// Per code c: `by_code[code_starts[c]..code_starts[c + 1]]`.
    code_starts: Vec<u32>,
    /// (position, start of its window in `sequence`) for the positions where a full step starts,
    /// by code, then ascending position.
    by_code: Vec<[u32; 2]>,
}

impl AudioIndex {
    /// The index of `data`'s windows; fails on windows wider than [`MAX_SLIDING_WINDOW`] or a
    /// sequence longer than `u32::MAX`.
    pub fn build(data: &MatchData) -> Result<AudioIndex> {
        let w = data.window();
        if w > MAX_SLIDING_WINDOW {
            return Err(Error::invalid(format!(
                "audio windows of {w} symbols: the sliding index takes at most {MAX_SLIDING_WINDOW}"
            )));
        }
        let windows = data.parts().audio_windows;
        let mut symbols = windows.to_vec();
        symbols.sort_unstable();
        symbols.dedup();
        let id = |s: u32| match symbols.binary_search(&s) {
            Ok(i) | Err(i) => i as u32,
        };
        let n = data.positions();
        let mut starts = Vec::with_capacity(n);
        let mut sequence: Vec<u32> = Vec::with_capacity(n + windows.len() / 8);
        for p in 0..n {
            let window = &windows[p * w..(p + 1) * w];
            // Each position ends with its window at the sequence's end, so a window that slides
            // on from its predecessor needs one more symbol.
            let slides = p > 0 && window[..w - 1] == windows[(p - 1) * w + 1..p * w];
            if slides {
                sequence.push(id(window[w - 1]));
            } else {
                sequence.extend(window.iter().map(|&s| id(s)));
            }
            starts.push(sequence.len() - w);
        }
        let none = symbols.len() as u32;
        sequence.resize(sequence.len().next_multiple_of(SLIDING_LANES) + w - 1, none);
        if u32::try_from(sequence.len()).is_err() {
            return Err(Error::invalid("audio sequence longer than u32::MAX"));
        }
        let c = data.codebook_size();
        // Positions and starts fit in u32: MatchData::new and the check above.
        let (code_starts, by_code) = group_by_code(
            c,
            (0..n)
                .filter(|&p| data.has_step(p))
                .map(|p| (data.code(p), [p as u32, starts[p] as u32])),
        );
        Ok(AudioIndex {
            window: w,
            codebook_size: c,
            positions: n,
            symbols,
            sequence,
            code_starts,
            by_code,
        })
    }

    pub fn window(&self) -> usize {
        self.window
    }
    pub(super) fn symbols(&self) -> &[u32] {
        &self.symbols
    }
    pub(super) fn sequence(&self) -> &[u32] {
        &self.sequence
    }
    /// The positions holding `code` where a full step starts, with their windows' starts.
    pub(super) fn positions_of(&self, code: usize) -> &[[u32; 2]] {
        of_code(&self.code_starts, &self.by_code, code)
    }

    /// Whether this indexes exactly `data`'s windows, codes and full steps (one pass over the
    /// windows), so that the sliding pass rests on the data, not on how the index was made.
    pub(super) fn check(&self, data: &MatchData) -> Result<()> {
        let bad = |m: String| Err(Error::mismatch("audio index", m));
        let (w, c, n) = (self.window, self.codebook_size, self.positions);
        if (w, c, n) != (data.window(), data.codebook_size(), data.positions()) {
            return bad(format!(
                "built for windows of {w}, {c} codes, {n} positions; the data has {}, {}, {}",
                data.window(),
                data.codebook_size(),
                data.positions()
            ));
        }
        let padded = self.sequence.len();
        let sorted = self.symbols.windows(2).all(|s| s[0] < s[1]);
        if w == 0
            || w > MAX_SLIDING_WINDOW
            || !sorted
            || padded < w - 1
            || !(padded - (w - 1)).is_multiple_of(SLIDING_LANES)
            || !valid_starts(&self.code_starts, c, self.by_code.len())
            || self
                .sequence
                .iter()
                .any(|&i| i as usize > self.symbols.len())
        {
            return bad("inconsistent layout".into());
        }
        let steps = (0..n).filter(|&p| data.has_step(p)).count();
        if steps != self.by_code.len() {
            return bad(format!(
                "{} indexed positions, the data has {steps} with a full step",
                self.by_code.len()
            ));
        }
        let windows = data.parts().audio_windows;
        for code in 0..c {
            let mut last = None;
            for &[p, start] in self.positions_of(code) {
                let (p, start) = (p as usize, start as usize);
                let ordered = last.is_none_or(|q| q < p);
                last = Some(p);
                if !(ordered && p < n && data.has_step(p) && data.code(p) as usize == code) {
                    return bad(format!("position {p} listed under code {code}"));
                }
                let Some(ids) = self.sequence.get(start..start + w) else {
                    return bad(format!("window of position {p} outside the sequence"));
                };
                let same = ids
                    .iter()
                    .zip(&windows[p * w..(p + 1) * w])
                    .all(|(&i, &s)| self.symbols.get(i as usize) == Some(&s));
                if !same {
                    return bad(format!("window of position {p} differs from the data's"));
                }
            }
        }
        Ok(())
    }
}

/// Groups `(code, entry)` pairs by code (codes below `c`), keeping their order within a code:
/// the entries of code k are `entries[starts[k]..starts[k + 1]]`.
pub(super) fn group_by_code(
    c: usize,
    items: impl Iterator<Item = (u32, [u32; 2])> + Clone,
) -> (Vec<u32>, Vec<[u32; 2]>) {
    let mut starts = vec![0u32; c + 1];
    for (code, _) in items.clone() {
        starts[code as usize + 1] += 1;
    }
    for i in 0..c {
        starts[i + 1] += starts[i];
    }
    let mut fill: Vec<u32> = starts[..c].to_vec();
    let mut entries = vec![[0u32; 2]; starts[c] as usize];
    for (code, entry) in items {
        let slot = &mut fill[code as usize];
        entries[*slot as usize] = entry;
        *slot += 1;
    }
    (starts, entries)
}

/// The entries of `code` in a [`group_by_code`] layout.
pub(super) fn of_code<'a>(starts: &[u32], entries: &'a [[u32; 2]], code: usize) -> &'a [[u32; 2]] {
    &entries[starts[code] as usize..starts[code + 1] as usize]
}

/// Whether `starts` is a valid [`group_by_code`] layout of `len` entries over `c` codes.
pub(super) fn valid_starts(starts: &[u32], c: usize, len: usize) -> bool {
    starts.len() == c + 1
        && starts[0] == 0
        && starts.windows(2).all(|s| s[0] <= s[1])
        && starts[c] as usize == len
}
