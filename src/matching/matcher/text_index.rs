//! The positions a step may take its text from, grouped by code: with the compact first pass
//! (`text.rs`) each code's minimum is then found in one short run over its own positions, bounded
//! up front by one exact distance, instead of two passes over every position.

use super::audio_index::{group_by_code, of_code, valid_starts};
use super::data::{MatchData, NO_SENTENCE};
use super::text::error_terms;
use super::text_store::CompactTextParts;
use crate::matching::levenshtein::NO_POSITION;
use crate::{Error, Result};

/// Per code, (position, sentence) for the positions that have words and where a full step
/// starts, ascending; and per sentence the query-independent terms of its compact bound
/// (`text::error_terms`). Owned; [`MatchData::with_text_index`] checks it against the data.
#[derive(Debug, Clone, PartialEq)]
pub struct TextIndex {
    positions: usize,
    code_starts: Vec<u32>,
    by_code: Vec<[u32; 2]>,
    error_terms: Vec<[f32; 2]>,
}

impl TextIndex {
    /// For `data` and its compact sentences.
    pub fn build(data: &MatchData, compact: &CompactTextParts) -> TextIndex {
        let sentences = data.parts().sentences;
        let items = (0..data.positions())
            .filter(|&p| data.has_step(p) && sentences[p] != NO_SENTENCE)
            .map(|p| (data.code(p), [p as u32, sentences[p]]));
        let (code_starts, by_code) = group_by_code(data.codebook_size(), items);
        TextIndex {
            positions: data.positions(),
            code_starts,
            by_code,
            error_terms: terms(compact, data.parts().text_dim).collect(),
        }
    }

    pub(super) fn error_terms(&self) -> &[[f32; 2]] {
        &self.error_terms
    }

    /// (position, sentence) of the positions holding `code`.
    pub(super) fn positions_of(&self, code: usize) -> &[[u32; 2]] {
        of_code(&self.code_starts, &self.by_code, code)
    }

    /// Whether this lists exactly `data`'s positions with words and a full step, by code, and
    /// holds the error terms of its compact sentences (which must be attached).
    pub(super) fn check(&self, data: &MatchData) -> Result<()> {
        let bad = |m: String| Err(Error::mismatch("text index", m));
        let Some(compact) = data.compact_text() else {
            return bad("the compact sentences must be attached first".into());
        };
        let same_terms = self.error_terms.len() == data.sentence_count()
            && terms(compact, data.parts().text_dim)
                .zip(&self.error_terms)
                .all(|(a, b)| a.map(f32::to_bits) == b.map(f32::to_bits));
        if !same_terms {
            return bad("error terms of other sentences".into());
        }
        let c = data.codebook_size();
        let sentences = data.parts().sentences;
        if self.positions != data.positions()
            || !valid_starts(&self.code_starts, c, self.by_code.len())
        {
            return bad("built for other data".into());
        }
        let listed = (0..data.positions())
            .filter(|&p| data.has_step(p) && sentences[p] != NO_SENTENCE)
            .count();
        if listed != self.by_code.len() {
            return bad(format!(
                "{} listed positions, the data has {listed}",
                self.by_code.len()
            ));
        }
        for code in 0..c {
            let mut last = None;
            for &[p, s] in self.positions_of(code) {
                let p = p as usize;
                let ordered = last.is_none_or(|q| q < p);
                last = Some(p);
                let same = p < data.positions()
                    && data.has_step(p)
                    && data.code(p) as usize == code
                    && sentences[p] == s
                    && s != NO_SENTENCE;
                if !(ordered && same) {
                    return bad(format!("position {p} listed under code {code}"));
                }
            }
        }
        Ok(())
    }
}

fn terms<'a>(compact: &'a CompactTextParts, d: usize) -> impl Iterator<Item = [f32; 2]> + 'a {
    compact
        .scales
        .iter()
        .zip(compact.residual_norms.iter().zip(compact.norms))
        .map(move |(&sigma, (&r, &n))| error_terms(sigma, r, n, d))
}

/// Per code, the smallest exact distance over its eligible listed positions and the first
/// position reaching it (`f32::INFINITY` and [`NO_POSITION`] without one); returns whether any
/// code has one. `bounds[s]` must be a lower bound of sentence s's exact distance
/// `exact(s)` (−∞ will do); it is overwritten with `exact(s)` once that is known, and `scored`
/// (one bit per sentence) marks which.
///
/// Per code, `exact` of the sentence with the smallest bound is an upper bound B of the code's
/// minimum m. A position whose bound exceeds B, or exceeds the best exact distance found so far,
/// has a distance above m: it is neither the minimum nor tied with it, so leaving it out changes
/// neither m nor the first position reaching it. Every other position is scored exactly, in
/// position order with `<`, which is the plain pass's rule.
pub(super) fn code_minima(
    index: &TextIndex,
    exact: impl Fn(usize) -> f32,
    eligible: &impl Fn(usize) -> bool,
    bounds: &mut [f32],
    scored: &mut [u64],
    dist: &mut [f32],
    pos: &mut [u32],
) -> bool {
    scored.fill(0);
    let mut score = |s: usize, bounds: &mut [f32]| -> f32 {
        let (word, bit) = (s / 64, 1u64 << (s % 64));
        if scored[word] & bit == 0 {
            bounds[s] = exact(s);
            scored[word] |= bit;
        }
        bounds[s]
    };
    let mut any = false;
    for (code, (dist, pos)) in dist.iter_mut().zip(pos.iter_mut()).enumerate() {
        let entries = index.positions_of(code);
        let mut seed = None;
        for &[p, s] in entries {
            let s = s as usize;
            if eligible(p as usize) && seed.is_none_or(|t: usize| bounds[s] < bounds[t]) {
                seed = Some(s);
            }
        }
        let mut best = (f32::INFINITY, NO_POSITION);
        if let Some(seed) = seed {
            let bound = score(seed, bounds);
            for &[p, s] in entries {
                let s = s as usize;
                let l = bounds[s];
                if l > bound || l > best.0 || !eligible(p as usize) {
                    continue;
                }
                let x = score(s, bounds);
                if x < best.0 {
                    best = (x, p);
                }
            }
        }
        any |= best.1 != NO_POSITION;
        (*dist, *pos) = best;
    }
    any
}
