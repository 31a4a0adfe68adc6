//! The audio pass: per code, the smallest audio distance over the eligible positions holding it,
//! and that position (ties: the first position).

use super::cpu::Avx2;
use super::data::MatchData;
use crate::matching::levenshtein::{min_per_code, QueryMasks, NO_POSITION};
use crate::{Error, Result};

/// Levenshtein distances between the query (already in `masks`) and every eligible window.
/// Codes never seen get `u32::MAX` and [`NO_POSITION`].
pub(crate) fn levenshtein_min(
    data: &MatchData,
    masks: &QueryMasks,
    eligible: impl Fn(usize) -> bool,
    dist: &mut [u32],
    pos: &mut [u32],
) -> Result<()> {
    let p = data.parts();
    min_per_code(
        masks,
        p.audio_windows,
        p.window,
        p.codes,
        eligible,
        dist,
        pos,
    )
}

/// Cosine distances between continuous features (the "w/o wavvq" ablation). Codes never seen
/// get `f32::INFINITY` and [`NO_POSITION`].
pub(crate) fn cosine_min(
    data: &MatchData,
    query: &[f32],
    eligible: impl Fn(usize) -> bool,
    dist: &mut [f32],
    pos: &mut [u32],
) -> Result<()> {
    let p = data.parts();
    let features = p.audio_features.ok_or_else(|| {
        Error::mismatch(
            "match data",
            "the cosine audio ablation needs per-position audio features, which this database lacks",
        )
    })?;
    let d = p.audio_feature_dim;
    if query.len() != d {
        return Err(Error::invalid(format!(
            "audio features of {} numbers, the database has {d}",
            query.len()
        )));
    }
    let query_norm = norm(query);
    dist.fill(f32::INFINITY);
    pos.fill(NO_POSITION);
    for (position, &code) in p.codes.iter().enumerate() {
        if !eligible(position) {
            continue;
        }
        let row = &features[position * d..(position + 1) * d];
        let x = cosine_distance(query, query_norm, row);
        let code = code as usize;
        if x < dist[code] {
            dist[code] = x;
            pos[code] = position as u32;
        }
    }
    Ok(())
}

pub(crate) fn norm(x: &[f32]) -> f32 {
    dot(x, x).sqrt()
}

/// [`dot`] compiled for AVX2 where the CPU has it (`avx2`, detected once per step): the same
/// operations in the same order (Rust never fuses a multiply and an add), hence the same bits,
/// with the 8 partial sums in one register instead of two.
#[inline]
pub(crate) fn dot_dispatch(avx2: Option<Avx2>, a: &[f32], b: &[f32]) -> f32 {
    #[cfg(target_arch = "x86_64")]
    if avx2.is_some() {
        // SAFETY: an `Avx2` token exists only where run-time detection found AVX2 on this CPU
        // (see `cpu.rs`), so the AVX2 instructions of `dot_avx2` can run.
        return unsafe { dot_avx2(a, b) };
    }
    let _ = avx2;
    dot(a, b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn dot_avx2(a: &[f32], b: &[f32]) -> f32 {
    dot(a, b)
}

/// The dot product over 8 independent partial sums, which the compiler turns into SIMD (a single
/// running sum must stay sequential under IEEE rounding).
#[inline]
pub(crate) fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for ((s, x), y) in acc.iter_mut().zip(x).zip(y) {
            *s += x * y;
        }
    }
    acc.iter().sum::<f32>() + tail
}

/// `1 − a·b / (|a| |b|)`; a zero vector has similarity 0 (as scikit-learn's paired cosine).
pub(crate) fn cosine_distance(a: &[f32], a_norm: f32, b: &[f32]) -> f32 {
    let denom = a_norm * norm(b);
    if denom > 0.0 {
        1.0 - dot(a, b) / denom
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::{dot, dot_dispatch, Avx2};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The dispatched dot gives the portable one's bits (the text pass relies on it).
    #[test]
    fn dispatched_dot_has_the_same_bits() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let avx2 = Avx2::detect();
        for d in [1, 7, 8, 9, 31, 384, 385, 1000] {
            for _ in 0..50 {
                let scale = [1e-6f32, 1.0, 1e6][rng.random_range(0..3)];
                let a: Vec<f32> = (0..d)
                    .map(|_| scale * rng.random_range(-1.0f32..1.0))
                    .collect();
                let b: Vec<f32> = (0..d).map(|_| rng.random_range(-1.0f32..1.0)).collect();
                assert_eq!(dot(&a, &b).to_bits(), dot_dispatch(avx2, &a, &b).to_bits());
            }
        }
    }
}
