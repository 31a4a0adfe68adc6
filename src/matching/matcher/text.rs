//! Step 3: per code, the smallest cosine distance between the test context and the sentences of
//! the eligible positions holding it, and that position (ties: the first position).

use super::audio::{dot, norm};
use super::data::{MatchData, NO_SENTENCE};
use crate::matching::levenshtein::NO_POSITION;
use crate::{Error, Result};

/// Fills `sentence_dist` (one per deduplicated sentence), then the per-code minimum. Codes with
/// no eligible position that has words get `f32::INFINITY` and [`NO_POSITION`]. Returns whether
/// any code has a text distance.
pub(crate) fn text_min(
    data: &MatchData,
    query: &[f32],
    eligible: impl Fn(usize) -> bool,
    sentence_dist: &mut [f32],
    dist: &mut [f32],
    pos: &mut [u32],
) -> Result<bool> {
    let p = data.parts();
    let d = p.text_dim;
    if query.len() != d {
        return Err(Error::invalid(format!(
            "text context of {} numbers, the database has {d}",
            query.len()
        )));
    }
    let query_norm = norm(query);
    if !(query_norm.is_finite() && query_norm > 0.0) {
        return Err(Error::invalid("text context of zero or non-finite length"));
    }
    // Sentences are L2-normalised, so their norms are left out.
    for (s, out) in p
        .sentence_embeddings
        .chunks_exact(d)
        .zip(sentence_dist.iter_mut())
    {
        *out = 1.0 - dot(query, s) / query_norm;
    }
    dist.fill(f32::INFINITY);
    pos.fill(NO_POSITION);
    let mut any = false;
    for (position, (&code, &sentence)) in p.codes.iter().zip(p.sentences).enumerate() {
        if sentence == NO_SENTENCE || !eligible(position) {
            continue;
        }
        let x = sentence_dist[sentence as usize];
        let code = code as usize;
        if x < dist[code] {
            dist[code] = x;
            pos[code] = position as u32;
            any = true;
        }
    }
    Ok(any)
}
