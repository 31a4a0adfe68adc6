//! The compact layout of the deduplicated sentence embeddings: i8 codes with one symmetric scale
//! per sentence, plus two per-sentence bounds that make the fast text pass exact.
//!
//! Sentence `s` (f32, `d` numbers) is stored as `s ≈ σ_s · c_s` with `c_s ∈ [−127, 127]^d`,
//! `σ_s = max|s_i| / 127`, and the residual `r_s = s − σ_s c_s`. Beside the codes the layout keeps
//! `R_s ≥ ‖r_s‖₂` and `N_s ≥ ‖s‖₂` (f32, rounded up). A sentence whose numbers are not all finite,
//! or whose length exceeds [`MAX_NORM`], gets `σ_s = NaN`: the matcher always scores it in f32.
//!
//! A database may store the four arrays ([`CompactTextParts`]); [`MatchData::with_compact_text`]
//! (super::MatchData::with_compact_text) re-derives both bounds from the f32 embeddings once and
//! refuses parts whose bounds fall short, so the step's exactness argument (see `text.rs`) never
//! rests on the file.

use crate::{Error, Result};

/// The widest text embedding the compact pass takes (its query codes live on the stack, and
/// integer dot products of this length cannot overflow an i32).
pub const MAX_COMPACT_DIM: usize = 4096;
/// Sentences longer than this (2^40) are scored in f32 only (the rounding argument assumes
/// neither overflow nor underflow).
pub const MAX_NORM: f64 = 1_099_511_627_776.0;

/// Borrowed compact sentences, S sentences of the database's text width `d`.
#[derive(Debug, Clone, Copy)]
pub struct CompactTextParts<'a> {
    /// S × d codes.
    pub codes: &'a [i8],
    /// Per sentence: its scale σ_s (NaN: score this sentence in f32 only).
    pub scales: &'a [f32],
    /// Per sentence: an upper bound of the residual's length ‖s − σ_s c_s‖₂.
    pub residual_norms: &'a [f32],
    /// Per sentence: an upper bound of its length ‖s‖₂.
    pub norms: &'a [f32],
}

/// Owned compact sentences, as a database builder makes them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CompactText {
    pub codes: Vec<i8>,
    pub scales: Vec<f32>,
    pub residual_norms: Vec<f32>,
    pub norms: Vec<f32>,
}

impl CompactText {
    /// Quantises `embeddings` (S × `dim`, the database's sentence embeddings).
    pub fn build(embeddings: &[f32], dim: usize) -> Result<CompactText> {
        check_shape(embeddings.len(), dim)?;
        let count = embeddings.len() / dim;
        let mut out = CompactText {
            codes: vec![0; embeddings.len()],
            scales: Vec::with_capacity(count),
            residual_norms: Vec::with_capacity(count),
            norms: Vec::with_capacity(count),
        };
        for (s, codes) in embeddings
            .chunks_exact(dim)
            .zip(out.codes.chunks_exact_mut(dim))
        {
            let finite = s.iter().all(|x| x.is_finite());
            let max = s.iter().fold(0f32, |m, x| m.max(x.abs()));
            let mut scale = if finite { max / 127.0 } else { f32::NAN };
            if scale.is_finite() && scale.is_normal() {
                for (c, &x) in codes.iter_mut().zip(s) {
                    *c = (f64::from(x) / f64::from(scale))
                        .round()
                        .clamp(-127.0, 127.0) as i8;
                }
            } else if scale.is_finite() {
                scale = 0.0;
            }
            let (norm, residual) = if scale.is_nan() {
                (f64::INFINITY, f64::INFINITY)
            } else {
                stats(s, scale, codes)
            };
            if norm > MAX_NORM {
                scale = f32::NAN;
                codes.fill(0);
            }
            out.scales.push(scale);
            out.residual_norms.push(round_up(residual));
            out.norms.push(round_up(norm));
        }
        Ok(out)
    }

    pub fn parts(&self) -> CompactTextParts<'_> {
        CompactTextParts {
            codes: &self.codes,
            scales: &self.scales,
            residual_norms: &self.residual_norms,
            norms: &self.norms,
        }
    }
}

fn check_shape(len: usize, dim: usize) -> Result<()> {
    if dim == 0 || dim > MAX_COMPACT_DIM || !len.is_multiple_of(dim) {
        return Err(Error::mismatch(
            "compact text",
            format!("{len} sentence numbers in rows of {dim} (1 to {MAX_COMPACT_DIM})"),
        ));
    }
    Ok(())
}

/// `‖s‖₂` and `‖s − σ c‖₂` in f64, each inflated by 10⁻⁹ (far above f64's rounding of a sum of
/// at most 4096 squares), so that both are upper bounds of the true lengths.
fn stats(s: &[f32], scale: f32, codes: &[i8]) -> (f64, f64) {
    let (mut ss, mut rr) = (0f64, 0f64);
    for (&x, &c) in s.iter().zip(codes) {
        let x = f64::from(x);
        // σ c is exact in f64 (24 + 8 bits); so is x − σ c up to one rounding.
        let r = x - f64::from(scale) * f64::from(c);
        ss += x * x;
        rr += r * r;
    }
    (ss.sqrt() * (1.0 + 1e-9), rr.sqrt() * (1.0 + 1e-9))
}

/// The smallest f32 not below `x` (NaN stays NaN).
pub(super) fn round_up(x: f64) -> f32 {
    let y = x as f32;
    if f64::from(y) < x {
        y.next_up()
    } else {
        y
    }
}

/// Checks `parts` against the f32 embeddings they claim to approximate: sizes, and for every
/// sentence not marked f32-only a finite scale ≥ 0 and bounds no smaller than the re-derived ones.
pub(super) fn check(parts: &CompactTextParts, embeddings: &[f32], dim: usize) -> Result<()> {
    check_shape(embeddings.len(), dim)?;
    let count = embeddings.len() / dim;
    let bad = |m: String| Err(Error::mismatch("compact text", m));
    if parts.codes.len() != embeddings.len()
        || parts.scales.len() != count
        || parts.residual_norms.len() != count
        || parts.norms.len() != count
    {
        return bad(format!(
            "{} codes, {} scales, {} residual bounds, {} norm bounds for {count} sentences of {dim}",
            parts.codes.len(),
            parts.scales.len(),
            parts.residual_norms.len(),
            parts.norms.len()
        ));
    }
    for (i, (s, codes)) in embeddings
        .chunks_exact(dim)
        .zip(parts.codes.chunks_exact(dim))
        .enumerate()
    {
        let scale = parts.scales[i];
        if scale.is_nan() {
            continue;
        }
        if !scale.is_finite() || scale < 0.0 || !s.iter().all(|x| x.is_finite()) {
            return bad(format!(
                "sentence {i}: scale {scale} or its numbers not finite"
            ));
        }
        let (norm, residual) = stats(s, scale, codes);
        let (n, r) = (parts.norms[i], parts.residual_norms[i]);
        if !(f64::from(n) >= norm && f64::from(r) >= residual) {
            return bad(format!(
                "sentence {i}: bounds {n}, {r} below its length {norm} and residual {residual}"
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::audio::dot;
    use super::super::data::{MatchData, MatchParts, NO_SENTENCE};
    use super::super::pose::pose_order_table;
    use super::super::text::text_min;
    use super::super::text_index::TextIndex;
    use super::super::PHASE_DIM;
    use super::CompactText;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    struct Db {
        c: usize,
        codes: Vec<u32>,
        clips: Vec<u32>,
        has_step: Vec<u8>,
        windows: Vec<u32>,
        sentences: Vec<u32>,
        embeddings: Vec<f32>,
        d: usize,
        first_frames: Vec<u32>,
        phase: Vec<f32>,
        signatures: Vec<f32>,
        pose_order: Vec<u16>,
        frequency: Vec<f32>,
    }

    fn unit(rng: &mut ChaCha8Rng, d: usize) -> Vec<f32> {
        let v: Vec<f32> = (0..d).map(|_| rng.random_range(-1.0f32..1.0)).collect();
        let n = dot(&v, &v).sqrt();
        v.iter().map(|x| x / n).collect()
    }

    /// Sentences clustered around a few directions at spreads from 0 (exact duplicates) to 10⁻²,
    /// so that many per-code minima are near ties.
    fn db(seed: u64, c: usize, positions: usize, sentences: usize, d: usize) -> Db {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let bases: Vec<Vec<f32>> = (0..4).map(|_| unit(&mut rng, d)).collect();
        let mut embeddings = Vec::new();
        for _ in 0..sentences {
            let base = &bases[rng.random_range(0..bases.len())];
            let spread = [0.0f32, 1e-7, 1e-5, 1e-3, 1e-2, 1.0][rng.random_range(0..6)];
            let v: Vec<f32> = base
                .iter()
                .map(|x| x + spread * rng.random_range(-1.0f32..1.0))
                .collect();
            let n = dot(&v, &v).sqrt();
            embeddings.extend(v.iter().map(|x| x / n));
        }
        let mut db = Db {
            c,
            codes: vec![],
            clips: vec![],
            has_step: vec![],
            windows: vec![],
            sentences: vec![],
            embeddings,
            d,
            first_frames: vec![],
            phase: vec![],
            signatures: (0..c).map(|k| k as f32).collect(),
            pose_order: vec![],
            frequency: vec![1.0 / c as f32; c],
        };
        db.pose_order = pose_order_table(&db.signatures, 1).unwrap();
        for p in 0..positions {
            let in_clip = p % 20;
            db.codes.push(rng.random_range(0..c as u32));
            db.clips.push((p / 20) as u32);
            db.has_step
                .push(u8::from(in_clip + 4 <= 20.min(positions - p + in_clip)));
            db.windows.push(0);
            db.sentences.push(if rng.random_bool(0.1) {
                NO_SENTENCE
            } else {
                rng.random_range(0..sentences as u32)
            });
            db.first_frames.push((p * 8) as u32);
        }
        db.phase = vec![0.0; (positions * 8 + 24) * PHASE_DIM];
        db
    }

    impl Db {
        fn data(&self) -> MatchData<'_> {
            MatchData::new(MatchParts {
                codebook_size: self.c,
                window: 1,
                codes: &self.codes,
                clips: &self.clips,
                has_step: &self.has_step,
                audio_windows: &self.windows,
                audio_features: None,
                audio_feature_dim: 0,
                sentences: &self.sentences,
                sentence_embeddings: &self.embeddings,
                text_dim: self.d,
                first_frames: &self.first_frames,
                phase: &self.phase,
                velocity_first: None,
                velocity_last: None,
                velocity_dim: 0,
                signatures: &self.signatures,
                signature_dim: 1,
                pose_order: &self.pose_order,
                frequency: &self.frequency,
                joint_heights: &[],
                joints: 0,
            })
            .unwrap()
        }
    }

    /// A query: a stored sentence, one nudged by 1 ulp-ish to 10⁻², or a fresh direction, at
    /// lengths from 10⁻⁶ to 10⁶.
    fn query(rng: &mut ChaCha8Rng, db: &Db) -> Vec<f32> {
        let d = db.d;
        let s = rng.random_range(0..db.embeddings.len() / d);
        let mut q: Vec<f32> = match rng.random_range(0..3) {
            0 => db.embeddings[s * d..(s + 1) * d].to_vec(),
            1 => {
                let spread = [1e-7f32, 1e-4, 1e-2][rng.random_range(0..3)];
                db.embeddings[s * d..(s + 1) * d]
                    .iter()
                    .map(|x| x + spread * rng.random_range(-1.0f32..1.0))
                    .collect()
            }
            _ => unit(rng, d),
        };
        let length = [1.0f32, 1e-6, 1e6, 3.7][rng.random_range(0..4)];
        q.iter_mut().for_each(|x| *x *= length);
        q
    }

    /// Per-code minima of the f32 path and of the compact path, bit for bit, on many queries and
    /// random eligibility masks.
    fn same_minima(db: &Db, seed: u64, queries: usize) {
        let data = db.data();
        let compact = CompactText::build(&db.embeddings, db.d).unwrap();
        let fast = data.with_compact_text(compact.parts()).unwrap();
        let positions = TextIndex::build(&data, &compact.parts());
        let listed = fast.with_text_index(&positions).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (c, s) = (db.c, data.sentence_count());
        let (mut sd, mut d1, mut p1) = (vec![0.0; s], vec![0.0; c], vec![0; c]);
        let mut sc = vec![0u64; s.div_ceil(64)];
        let (mut d2, mut p2) = (vec![0.0; c], vec![0; c]);
        let mut found = 0;
        for _ in 0..queries {
            let q = query(&mut rng, db);
            let qq = dot(&q, &q);
            if !q.iter().all(|x| x.is_finite()) || !qq.is_finite() || qq <= 0.0 {
                continue;
            }
            let keep = [1.0, 0.5, 0.05][rng.random_range(0..3)];
            let mask: Vec<bool> = (0..data.positions())
                .map(|p| data.has_step(p) && rng.random_bool(keep))
                .collect();
            let eligible = |p: usize| mask[p];
            let a = text_min(&data, &q, eligible, &mut sd, &mut sc, &mut d1, &mut p1).unwrap();
            let b = text_min(&fast, &q, eligible, &mut sd, &mut sc, &mut d2, &mut p2).unwrap();
            assert_eq!(a, b);
            assert_eq!(p1, p2);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&d1), bits(&d2));
            let b = text_min(&listed, &q, eligible, &mut sd, &mut sc, &mut d2, &mut p2).unwrap();
            assert_eq!((a, &p1, bits(&d1)), (b, &p2, bits(&d2)));
            found += p1.iter().filter(|&&p| p != u32::MAX).count();
        }
        assert!(found > queries, "too few codes with a text distance");
    }

    #[test]
    fn compact_minima_equal_f32_minima_at_384() {
        let db = db(1, 32, 2000, 403, 384);
        same_minima(&db, 2, 3000);
    }

    #[test]
    fn compact_minima_equal_f32_minima_with_tails_and_odd_widths() {
        for (seed, d) in [(3, 37), (4, 1), (5, 16), (6, 23)] {
            let db = db(seed, 8, 400, 61, d);
            same_minima(&db, seed + 100, 1500);
        }
    }

    #[test]
    fn sentences_that_are_not_finite_are_scored_in_f32() {
        let mut db = db(7, 8, 400, 41, 40);
        db.embeddings[3 * 40 + 5] = f32::NAN;
        db.embeddings[9 * 40] = f32::INFINITY;
        db.embeddings[11 * 40 + 2] = 1e30;
        let compact = CompactText::build(&db.embeddings, 40).unwrap();
        assert!(compact.scales[3].is_nan() && compact.scales[9].is_nan());
        assert!(compact.scales[11].is_nan());
        same_minima(&db, 8, 500);
    }

    #[test]
    fn bounds_that_fall_short_are_refused() {
        let db = db(9, 8, 100, 10, 24);
        let data = db.data();
        let good = CompactText::build(&db.embeddings, 24).unwrap();
        assert!(data.with_compact_text(good.parts()).is_ok());
        let mut short = good.clone();
        short.residual_norms[4] *= 0.5;
        assert!(data.with_compact_text(short.parts()).is_err());
        let mut wrong = good.clone();
        wrong.codes[30] = wrong.codes[30].wrapping_add(40);
        assert!(data.with_compact_text(wrong.parts()).is_err());
        let mut short_list = good.clone();
        short_list.scales.pop();
        assert!(data.with_compact_text(short_list.parts()).is_err());
        let mut nan = db;
        nan.embeddings[5] = f32::NAN;
        assert!(nan.data().with_compact_text(good.parts()).is_err());
    }
}
