//! A query-independent layout of the audio windows for the sliding Levenshtein pass
//! (`sliding.rs`): built once per database, shared by every stream.
//!
//! Neighbouring windows in a clip mostly overlap: with `s` tokens a code, the window of
//! position p + 1 is that of p shifted by s symbols (the index finds s from the data: the shift
//! most windows continue their predecessor by). Each run of such windows is stored once in one
//! symbol sequence, window p being its W symbols from element `s·start_p` on; a window that does not
//! continue its predecessor (a new clip, a window the builder clamped at a take edge, any other
//! layout) starts a new run at the next multiple of s, so every layout is covered and the common
//! one costs s symbols per position. Symbols are dense ids into the sorted distinct symbols, so
//! that a step's match-mask table has one entry per symbol the database holds.
//!
//! The sequence is kept split by phase: element `s·k + r` is stored at `r·phase_len + k`. Then
//! column j of the windows starting at elements `s·k, s·(k + 1), …` is the contiguous run from
//! `(j mod s)·phase_len + k + j div s`, and the sliding pass computes only the starts windows use.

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
    /// Symbols between the starts of neighbouring windows of a run.
    shift: usize,
    /// Elements per phase: a multiple of [`SLIDING_LANES`] starts, plus the reach of the last.
    phase_len: usize,
    /// The distinct symbols of all windows, ascending; a symbol's dense id is its index.
    symbols: Vec<u32>,
    /// Dense ids, split by phase (see the module notes): the runs of windows back to back, then
    /// padding with `symbols.len()` (an id no query symbol maps to).
    sequence: Vec<u32>,
    /// Per code c: `by_code[code_starts[c]..code_starts[c + 1]]`.
    code_starts: Vec<u32>,
    /// (position, start k of its window: element s·k of the unsplit sequence) for the positions
    /// where a full step starts, by code, then ascending position.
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
        let shift = common_shift(windows, w);
        let none = symbols.len() as u32;
        let mut starts = Vec::with_capacity(n);
        let mut flat: Vec<u32> = Vec::with_capacity(shift * n + windows.len() / 8);
        for p in 0..n {
            let window = &windows[p * w..(p + 1) * w];
            // Each position ends with its window at the sequence's end, so a window that slides
            // on from its predecessor needs `shift` more symbols.
            let slides = p > 0 && window[..w - shift] == windows[(p - 1) * w + shift..p * w];
            if slides {
                flat.extend(window[w - shift..].iter().map(|&s| id(s)));
            } else {
                flat.resize(flat.len().next_multiple_of(shift), none);
                flat.extend(window.iter().map(|&s| id(s)));
            }
            starts.push((flat.len() - w) / shift);
        }
        let used = flat.len().div_ceil(shift);
        let phase_len = used.next_multiple_of(SLIDING_LANES) + (w - 1) / shift;
        let mut sequence = vec![none; shift * phase_len];
        for (e, &i) in flat.iter().enumerate() {
            sequence[(e % shift) * phase_len + e / shift] = i;
        }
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
            shift,
            phase_len,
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
    pub(super) fn shift(&self) -> usize {
        self.shift
    }
    pub(super) fn phase_len(&self) -> usize {
        self.phase_len
    }
    /// Where element j of the window starting at k lies in [`Self::sequence`].
    pub(super) fn element(&self, k: usize, j: usize) -> usize {
        (j % self.shift) * self.phase_len + k + j / self.shift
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
        let sorted = self.symbols.windows(2).all(|s| s[0] < s[1]);
        let (shift, phase_len) = (self.shift, self.phase_len);
        if w == 0
            || w > MAX_SLIDING_WINDOW
            || !sorted
            || shift == 0
            || shift > w
            || self.sequence.len() != shift * phase_len
            || phase_len < (w - 1) / shift
            || !(phase_len - (w - 1) / shift).is_multiple_of(SLIDING_LANES)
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
                if start >= phase_len - (w - 1) / shift {
                    return bad(format!("window of position {p} outside the sequence"));
                }
                let same = windows[p * w..(p + 1) * w]
                    .iter()
                    .enumerate()
                    .all(|(j, &s)| {
                        let i = self.sequence[self.element(start, j)];
                        self.symbols.get(i as usize) == Some(&s)
                    });
                if !same {
                    return bad(format!("window of position {p} differs from the data's"));
                }
            }
        }
        Ok(())
    }
}

/// The shift (1 to W − 1, or 1 for W = 1) by which the most windows continue their predecessor;
/// the smallest on ties.
fn common_shift(windows: &[u32], w: usize) -> usize {
    let slides = |k: usize| {
        windows
            .chunks_exact(w)
            .zip(windows.chunks_exact(w).skip(1))
            .filter(|(a, b)| a[k..] == b[..w - k])
            .count()
    };
    (1..w.min(MAX_SHIFT + 1))
        .map(|k| (slides(k), k))
        .fold(
            (0, 1),
            |best, (n, k)| if n > best.0 { (n, k) } else { best },
        )
        .1
}

/// The largest shift [`common_shift`] tries (8 tokens a code).
const MAX_SHIFT: usize = 8;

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
