//! The text pass: per code, the smallest cosine distance between the test context and the sentences of
//! the eligible positions holding it, and that position (ties: the first position).
//!
//! # The f32 path
//!
//! `f_s = 1 − dot(q, s) / norm(q)` in f32 for every deduplicated sentence, then the per-code
//! minimum over the positions in order with `<` (the first position wins a tie).
//!
//! # The compact path, and why it gives the same result
//!
//! With [`MatchData::with_compact_text`](super::MatchData::with_compact_text) the step first
//! scores every sentence from its i8 codes: the query is quantised once (`q = σ_q c_q + ρ`,
//! `‖ρ‖` in f64), the integer dot `I_s = c_q · c_s` is exact in i32, and
//! `a_s = 1 − σ_q σ_s I_s / ‖q‖`. Since `s = σ_s c_s + r_s`,
//! `q·s = σ_q σ_s I_s + σ_s (ρ·c_s) + q·r_s`, and by Cauchy–Schwarz, with `‖σ_s c_s‖ ≤ N_s + R_s`,
//! the real cosine distance `1 − q·s/‖q‖` lies within `R_s + (‖ρ‖/‖q‖)(N_s + R_s)` of `a_s`.
//! The f32 path's `f_s` lies within `η_s = 8 γ_{d+22} N_s + 2u(1 + 2N_s) + 2⁻⁸⁰` of that real
//! value (u = 2⁻²⁴, γ_k = ku/(1 − ku); every product of the dot passes through at most d + 17
//! roundings, the norm, the division and the subtraction add a few more; Higham, Accuracy and
//! Stability, §3.1; doubled for margin; the last term covers underflow, given
//! 2⁻⁴⁰ ≤ ‖q‖ ≤ 2⁴⁰ and N_s ≤ 2⁴⁰, outside which the f32 path runs). Adding f64 and f32 rounding
//! margins for `a_s` itself gives `e_s` with `|f_s − a_s| ≤ e_s`: `L_s = a_s − e_s ≤ f_s ≤
//! a_s + e_s = U_s`.
//!
//! Per code `c`: `U*_c = min U_s` over its eligible positions bounds `f*_c = min f_s` from above.
//! A position with `L_s > U*_c` has `f_s > f*_c`: it is neither the minimum nor tied with it.
//! Every other position is re-scored exactly in f32 (the same expression as the f32 path), and
//! the per-code minimum over the re-scored positions, in position order with `<`, is the f32
//! path's: removing positions whose distance exceeds the minimum changes neither the minimum nor
//! the first position reaching it. Once a code has an exact distance, positions beyond it
//! (`L_s >` that distance) are skipped on the same grounds. A sentence marked f32-only
//! (NaN scale, or longer than 2⁴⁰) has `L_s = −∞`, `U_s = ∞`: always re-scored, never bounding.
//! With a [`TextIndex`](super::TextIndex) the second part runs per code over its listed
//! positions instead, bounded up front by one exact distance (see `text_index::code_minima`).
//! The bounds `R_s`, `N_s` are re-derived from the f32 embeddings when the compact parts are
//! attached, so none of this rests on the file.

use super::audio::{dot, dot_dispatch, norm};
use super::cpu::{Avx2, Avx512F};
use super::data::{MatchData, NO_SENTENCE};
use super::dot_i8::{dot4_i8_dispatch, dot_i8, DotLevel};
use super::text_index::code_minima;
use super::text_store::{round_up, CompactTextParts, MAX_COMPACT_DIM, MAX_NORM};
use crate::matching::levenshtein::NO_POSITION;
use crate::{Error, Result};

/// Fills `sentence_dist` (one per deduplicated sentence), then the per-code minimum. Codes with
/// no eligible position that has words get `f32::INFINITY` and [`NO_POSITION`]. Returns whether
/// any code has a text distance. With compact sentences `sentence_dist` holds the first pass's
/// approximations instead; the per-code result is the same (see the module's notes). Only
/// positions where a full step starts count, whatever `eligible` says of the others (a step's
/// eligible positions all start one): the text index lists only those, and `scored` marks the
/// sentences it has scored exactly.
pub(crate) fn text_min(
    data: &MatchData,
    query: &[f32],
    eligible: impl Fn(usize) -> bool,
    sentence_dist: &mut [f32],
    scored: &mut [u64],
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
    if let Some(compact) = data.compact_text() {
        let out = TextOut {
            sentence_dist: &mut *sentence_dist,
            scored: &mut *scored,
            dist: &mut *dist,
            pos: &mut *pos,
        };
        let query = TextQuery {
            embedding: query,
            norm: query_norm,
        };
        if let Some(any) = compact_min(data, compact, query, &eligible, out) {
            return Ok(any);
        }
    }
    // Sentences are L2-normalised, so their norms are left out.
    // One sentence at a time: four per pass over the query measured no faster (the pass is
    // bound by memory, 1.5 KB per sentence).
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
        if sentence == NO_SENTENCE || p.has_step[position] == 0 || !eligible(position) {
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

const U: f64 = 1.0 / 16_777_216.0; // 2⁻²⁴
/// The widest text whose integer dots (query codes ≤ 127, sentence codes ≥ −128) an f32 holds
/// exactly: 1024 · 127 · 128 < 2²⁴. Wider texts take the f32 path.
const MAX_F32_DOT_DIM: usize = 1024;
const TINY: f64 = 8.271806125530277e-25; // 2⁻⁸⁰

/// The query-independent parts of `e_s` (see the module notes) for a sentence of `d` numbers with
/// scale `sigma_s`, residual bound `r` and length bound `n`: `e_s ≤ E₀ + t E₁ + 10⁻¹² |a_s|`, with
/// t = ‖ρ‖/‖q‖ the query's share, for `[E₀, E₁]` (rounded up); E₀ = ∞ for a sentence scored in
/// f32 only.
pub(super) fn error_terms(sigma_s: f32, r: f32, n: f32, d: usize) -> [f32; 2] {
    let (r, n) = (f64::from(r), f64::from(n));
    if sigma_s.is_nan() || !(n <= MAX_NORM && r <= MAX_NORM) {
        return [f32::INFINITY, 0.0];
    }
    let k = (d + 22) as f64;
    let gamma = k * U / (1.0 - k * U);
    // Quantisation of the sentence (Cauchy–Schwarz), the f32 path's rounding, the f64
    // evaluation of a_s; then the query's quantisation, per unit of t.
    let e0 = r + 8.0 * gamma * n + 2.0 * U * (1.0 + 2.0 * n) + TINY + 1e-12 * (1.0 + n + r);
    let e1 = (n + r) * (1.0 + 1e-12);
    [round_up(e0), round_up(e1)]
}

/// `(L_s, e_s)` from the integer dot `i` (an f32 holding an integer), the sentence's scale and
/// error terms, the query's scale σ_q / ‖q‖ and share t; `(−∞, 0)` for an f32-only sentence.
#[inline(always)]
fn lower_bound(scale: f64, t: f64, i: f32, sigma_s: f32, [e0, e1]: [f32; 2]) -> (f32, f64) {
    let a = 1.0 - scale * f64::from(sigma_s) * f64::from(i);
    let e = f64::from(e0) + t * f64::from(e1) + 1e-12 * a.abs();
    let l = if e0.is_finite() {
        below(a - e)
    } else {
        f32::NEG_INFINITY
    };
    (l, if e0.is_finite() { e } else { 0.0 })
}

/// Replaces each integer dot in `out` by its sentence's `L_s` ([`lower_bound`]).
#[inline(always)]
fn lower_bounds(out: &mut [f32], scales: &[f32], terms: &[[f32; 2]], scale: f64, t: f64) {
    for ((o, &sigma_s), &terms) in out.iter_mut().zip(scales).zip(terms) {
        *o = lower_bound(scale, t, *o, sigma_s, terms).0;
    }
}

/// [`lower_bounds`] compiled for AVX-512 (8 f64 a register).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn lower_bounds_avx512(out: &mut [f32], scales: &[f32], terms: &[[f32; 2]], scale: f64, t: f64) {
    lower_bounds(out, scales, terms, scale, t)
}

/// [`lower_bounds`] on AVX-512 where the CPU has it: the same f64 operations, wider.
fn lower_bounds_dispatch(out: &mut [f32], scales: &[f32], terms: &[[f32; 2]], scale: f64, t: f64) {
    #[cfg(target_arch = "x86_64")]
    if Avx512F::detect().is_some() {
        // SAFETY: an `Avx512F` token exists only where run-time detection found AVX-512 F on
        // this CPU (see `cpu.rs`).
        unsafe { lower_bounds_avx512(out, scales, terms, scale, t) };
        return;
    }
    lower_bounds(out, scales, terms, scale, t)
}

/// An f32 not above `x`, without a branch: `x` lowered by more than rounding to the nearest f32
/// can raise it (2⁻²⁴ relative for normal numbers, 2⁻¹⁵⁰ below them), and by less than 2⁻²² |x|
/// in all, which the margin of U*_c below allows for.
fn below(x: f64) -> f32 {
    (x - x.abs() * (1.0 / 8_388_608.0) - 7.174648137343064e-43) as f32
}

/// The test context of a text pass, with its f32 norm.
#[derive(Clone, Copy)]
struct TextQuery<'a> {
    embedding: &'a [f32],
    norm: f32,
}

/// What a text pass fills: per deduplicated sentence its distance (or bound) and whether it was
/// scored exactly, per code the smallest distance and the position reaching it.
struct TextOut<'a> {
    sentence_dist: &'a mut [f32],
    scored: &'a mut [u64],
    dist: &'a mut [f32],
    pos: &'a mut [u32],
}

/// The compact path; `None` when the query is outside the range the argument covers (the caller
/// then runs the f32 path). `sentence_dist` receives each sentence's lower bound `L_s` (rounded
/// down; −∞ for f32-only sentences).
fn compact_min(
    data: &MatchData,
    compact: &CompactTextParts,
    query: TextQuery,
    eligible: &impl Fn(usize) -> bool,
    out: TextOut,
) -> Option<bool> {
    let p = data.parts();
    let d = p.text_dim;
    if d > MAX_COMPACT_DIM.min(MAX_F32_DOT_DIM) {
        return None;
    }
    // The query's codes, on the stack.
    let mut buf = [0i8; MAX_COMPACT_DIM];
    let quantised = quantise(query.embedding, &mut buf[..d])?;
    integer_dots(&buf[..d], compact.codes, out.sentence_dist);
    let QuantisedQuery { scale, t } = quantised;
    if let Some(index) = data.text_index() {
        lower_bounds_dispatch(
            out.sentence_dist,
            compact.scales,
            index.error_terms(),
            scale,
            t,
        );
        // The f32 path's expression (`dot` in another register width gives the same bits).
        let avx2 = Avx2::detect();
        let exact = |s: usize| {
            let row = &p.sentence_embeddings[s * d..(s + 1) * d];
            1.0 - dot_dispatch(avx2, query.embedding, row) / query.norm
        };
        return Some(code_minima(
            index,
            exact,
            eligible,
            out.sentence_dist,
            out.scored,
            out.dist,
            out.pos,
        ));
    }
    let e_max = sentence_lower_bounds(compact, quantised, d, out.sentence_dist);
    code_upper_bounds(data, eligible, out.sentence_dist, e_max, out.dist);
    Some(rescore(data, query, eligible, out))
}

/// The query's share of the bounds: σ_q / ‖q‖, and t = ‖ρ‖ / ‖q‖ rounded up.
#[derive(Clone, Copy)]
struct QuantisedQuery {
    scale: f64,
    t: f64,
}

/// Quantises `query` into `codes` (`q = σ_q c_q + ρ`, σ_q = max |q| / 127); `None` when ‖q‖ is
/// outside the range the bounds cover.
fn quantise(query: &[f32], codes: &mut [i8]) -> Option<QuantisedQuery> {
    let qn = query
        .iter()
        .map(|&x| f64::from(x) * f64::from(x))
        .sum::<f64>()
        .sqrt();
    if !((1.0 / MAX_NORM..=MAX_NORM).contains(&qn)) {
        return None;
    }
    let max = query.iter().fold(0f64, |m, &x| m.max(f64::from(x).abs()));
    let sigma = max / 127.0;
    let mut rr = 0f64;
    for (c, &x) in codes.iter_mut().zip(query) {
        let x = f64::from(x);
        *c = (x / sigma).round().clamp(-127.0, 127.0) as i8;
        let r = x - sigma * f64::from(*c);
        rr += r * r;
    }
    Some(QuantisedQuery {
        // ‖ρ‖ / ‖q‖, rounded up.
        t: rr.sqrt() * (1.0 + 1e-9) / (qn * (1.0 - 1e-9)),
        scale: sigma / qn,
    })
}

/// The first pass: the integer dots I_s of the query's codes `qc` with every sentence's, four
/// sentences at a time, into `out` as f32 (exact: |I_s| ≤ d · 127 · 128 < 2²⁴ for d ≤
/// MAX_F32_DOT_DIM).
fn integer_dots(qc: &[i8], codes: &[i8], out: &mut [f32]) {
    let d = qc.len();
    let level = DotLevel::detect();
    let mut rows = codes.chunks_exact(4 * d);
    let mut outs = out.chunks_exact_mut(4);
    for (block, o) in (&mut rows).zip(&mut outs) {
        let (s0, rest) = block.split_at(d);
        let (s1, rest) = rest.split_at(d);
        let (s2, s3) = rest.split_at(d);
        let x = dot4_i8_dispatch(level, qc, [s0, s1, s2, s3]);
        for (o, x) in o.iter_mut().zip(x) {
            *o = x as f32;
        }
    }
    for (s, o) in rows.remainder().chunks_exact(d).zip(outs.into_remainder()) {
        *o = dot_i8(qc, s) as f32;
    }
}

/// Replaces each integer dot in `sentence_dist` by L_s = a_s − e_s, rounded down, without
/// branches (so that the compiler vectorises the loop), from error terms computed here; returns
/// the largest e_s.
fn sentence_lower_bounds(
    compact: &CompactTextParts,
    query: QuantisedQuery,
    d: usize,
    sentence_dist: &mut [f32],
) -> f64 {
    let mut e_max = 0f64;
    let sentences = sentence_dist
        .iter_mut()
        .zip(compact.scales)
        .zip(compact.residual_norms.iter().zip(compact.norms));
    for ((o, &sigma_s), (&r, &n)) in sentences {
        let terms = error_terms(sigma_s, r, n, d);
        let (l, e) = lower_bound(query.scale, query.t, *o, sigma_s, terms);
        *o = l;
        e_max = e_max.max(e);
    }
    e_max
}

/// Per code the smallest finite L_s over its eligible positions, then U*_c = that + 2 e_max
/// (≥ U_s of that sentence, hence ≥ f*_c), rounded up, into `dist` (∞ for codes without one).
fn code_upper_bounds(
    data: &MatchData,
    eligible: &impl Fn(usize) -> bool,
    sentence_dist: &[f32],
    e_max: f64,
    dist: &mut [f32],
) {
    let p = data.parts();
    dist.fill(f32::INFINITY);
    for (position, (&code, &sentence)) in p.codes.iter().zip(p.sentences).enumerate() {
        if sentence == NO_SENTENCE || p.has_step[position] == 0 || !eligible(position) {
            continue;
        }
        let l = sentence_dist[sentence as usize];
        let slot = &mut dist[code as usize];
        if l < *slot && l > f32::NEG_INFINITY {
            *slot = l;
        }
    }
    for x in dist.iter_mut() {
        if x.is_finite() {
            let l = f64::from(*x);
            *x = round_up(l + 2.0 * e_max + 4.0 * U * (1.0 + l.abs()));
        }
    }
}

/// Exact re-scoring of the positions that may still reach the minimum. `dist[c]` holds U*_c
/// until the code has an exact distance (`pos[c]` set), then the smallest exact distance.
/// Returns whether any code has one.
fn rescore(
    data: &MatchData,
    query: TextQuery,
    eligible: &impl Fn(usize) -> bool,
    out: TextOut,
) -> bool {
    let p = data.parts();
    let d = p.text_dim;
    let TextOut {
        sentence_dist,
        dist,
        pos,
        ..
    } = out;
    pos.fill(NO_POSITION);
    let mut any = false;
    let mut last = (usize::MAX, 0f32);
    for (position, (&code, &sentence)) in p.codes.iter().zip(p.sentences).enumerate() {
        if sentence == NO_SENTENCE || p.has_step[position] == 0 || !eligible(position) {
            continue;
        }
        let s = sentence as usize;
        let code = code as usize;
        // Neither is NaN: L_s is −∞ or finite, `dist` holds U*_c, ∞ or a distance that won `<`.
        if sentence_dist[s] > dist[code] {
            continue;
        }
        // Neighbouring positions mostly share their sentence: score it once for the run.
        let x = if s == last.0 {
            last.1
        } else {
            let row = &p.sentence_embeddings[s * d..(s + 1) * d];
            let x = 1.0 - dot(query.embedding, row) / query.norm;
            last = (s, x);
            x
        };
        let best = if pos[code] == NO_POSITION {
            f32::INFINITY
        } else {
            dist[code]
        };
        if x < best {
            dist[code] = x;
            pos[code] = position as u32;
            any = true;
        }
    }
    for (x, &p) in dist.iter_mut().zip(pos.iter()) {
        if p == NO_POSITION {
            *x = f32::INFINITY;
        }
    }
    any
}
