//! Exact integer dot products of i8 codes, for the compact text pass (`text.rs`).

use super::cpu::{Avx2, Avx512Vnni};

/// [`dot4_i8`] with AVX2, where the CPU has it: bytes widened to i16 and multiplied pairwise into
/// i32 (`vpmaddwd`), 16 a register; the compiler does not find this from the portable form, and
/// the integer sums are the same either way.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn dot4_i8_avx2(q: &[i8], s: [&[i8]; 4]) -> [i32; 4] {
    use std::arch::x86_64::{
        _mm256_add_epi32, _mm256_castsi256_si128, _mm256_cvtepi8_epi16, _mm256_extracti128_si256,
        _mm256_hadd_epi32, _mm256_madd_epi16, _mm256_setzero_si256, _mm_add_epi32,
        _mm_extract_epi32, _mm_loadu_si128,
    };
    if s.iter().any(|x| x.len() < q.len()) {
        return dot4_i8(q, s);
    }
    let n = q.len() / 16 * 16;
    let mut acc = [_mm256_setzero_si256(); 4];
    for i in (0..n).step_by(16) {
        // SAFETY: i + 16 ≤ n ≤ the length of q and of every s[k] (checked above); the load has
        // no alignment requirement.
        let x = _mm256_cvtepi8_epi16(unsafe { _mm_loadu_si128(q.as_ptr().add(i).cast()) });
        for (acc, s) in acc.iter_mut().zip(s) {
            // SAFETY: as above.
            let y = _mm256_cvtepi8_epi16(unsafe { _mm_loadu_si128(s.as_ptr().add(i).cast()) });
            *acc = _mm256_add_epi32(*acc, _mm256_madd_epi16(x, y));
        }
    }
    // Per 128-bit half: [Σ acc0, Σ acc1, Σ acc2, Σ acc3] over its four lanes; then both halves.
    let h = _mm256_hadd_epi32(
        _mm256_hadd_epi32(acc[0], acc[1]),
        _mm256_hadd_epi32(acc[2], acc[3]),
    );
    let sums = _mm_add_epi32(_mm256_castsi256_si128(h), _mm256_extracti128_si256::<1>(h));
    let sums = [
        _mm_extract_epi32::<0>(sums),
        _mm_extract_epi32::<1>(sums),
        _mm_extract_epi32::<2>(sums),
        _mm_extract_epi32::<3>(sums),
    ];
    std::array::from_fn(|k| sums[k] + dot_i8(&q[n..], &s[k][n..]))
}

/// The widest integer dot the CPU runs, detected once per step; each SIMD level carries the token
/// that proves the CPU has its instructions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum DotLevel {
    Portable,
    Avx2(Avx2),
    /// AVX-512 with VNNI: 64 byte products summed into i32 in one instruction.
    Vnni(Avx512Vnni),
}

impl DotLevel {
    pub(super) fn detect() -> DotLevel {
        if let Some(vnni) = Avx512Vnni::detect() {
            return DotLevel::Vnni(vnni);
        }
        Avx2::detect().map_or(DotLevel::Portable, DotLevel::Avx2)
    }
}

/// [`dot4_i8`] at `level`.
#[inline]
pub(super) fn dot4_i8_dispatch(level: DotLevel, q: &[i8], s: [&[i8]; 4]) -> [i32; 4] {
    #[cfg(target_arch = "x86_64")]
    match level {
        // SAFETY: an `Avx512Vnni` token exists only where run-time detection found AVX-512 F,
        // BW and VNNI on this CPU (see `cpu.rs`).
        DotLevel::Vnni(_) => return unsafe { dot4_i8_vnni(q, s) },
        // SAFETY: an `Avx2` token exists only where run-time detection found AVX2 on this CPU.
        DotLevel::Avx2(_) => return unsafe { dot4_i8_avx2(q, s) },
        DotLevel::Portable => {}
    }
    let _ = level;
    dot4_i8(q, s)
}

/// [`dot4_i8`] with AVX-512 VNNI: `vpdpbusd` multiplies unsigned by signed bytes, so the query's
/// codes are moved to 0..=255 (`q + 128`, a flip of the sign bit) and 128 · Σ s taken off again,
/// Σ s coming from the same instruction with a vector of ones. Exact: |Σ (q + 128) s| ≤
/// 4096 · 255 · 128 < 2³¹.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vnni")]
fn dot4_i8_vnni(q: &[i8], s: [&[i8]; 4]) -> [i32; 4] {
    use std::arch::x86_64::{
        _mm512_dpbusd_epi32, _mm512_loadu_si512, _mm512_reduce_add_epi32, _mm512_set1_epi8,
        _mm512_setzero_si512, _mm512_xor_si512,
    };
    if s.iter().any(|x| x.len() < q.len()) {
        return dot4_i8(q, s);
    }
    let n = q.len() / 64 * 64;
    let (flip, ones) = (_mm512_set1_epi8(-128), _mm512_set1_epi8(1));
    let mut acc = [_mm512_setzero_si512(); 4];
    let mut sums = [_mm512_setzero_si512(); 4];
    for i in (0..n).step_by(64) {
        // SAFETY: i + 64 ≤ n ≤ the length of q and of every s[k] (checked above); the load has
        // no alignment requirement.
        let x = unsafe { _mm512_loadu_si512(q.as_ptr().add(i).cast()) };
        let x = _mm512_xor_si512(x, flip);
        for ((acc, sum), s) in acc.iter_mut().zip(sums.iter_mut()).zip(s) {
            // SAFETY: as above.
            let y = unsafe { _mm512_loadu_si512(s.as_ptr().add(i).cast()) };
            *acc = _mm512_dpbusd_epi32(*acc, x, y);
            *sum = _mm512_dpbusd_epi32(*sum, ones, y);
        }
    }
    let mut out = [0i32; 4];
    for (k, out) in out.iter_mut().enumerate() {
        *out = _mm512_reduce_add_epi32(acc[k]) - 128 * _mm512_reduce_add_epi32(sums[k])
            + dot_i8(&q[n..], &s[k][n..]);
    }
    out
}

/// Four exact integer dot products in one pass over `q` (|codes| ≤ 128, d ≤ 4096: no overflow).
#[inline(always)]
fn dot4_i8(q: &[i8], s: [&[i8]; 4]) -> [i32; 4] {
    let mut acc = [[0i32; 16]; 4];
    let n = q.len() / 16 * 16;
    let lanes = q[..n]
        .chunks_exact(16)
        .zip(s[0][..n].chunks_exact(16))
        .zip(s[1][..n].chunks_exact(16))
        .zip(s[2][..n].chunks_exact(16))
        .zip(s[3][..n].chunks_exact(16));
    for ((((x, y0), y1), y2), y3) in lanes {
        for j in 0..16 {
            let x = i32::from(x[j]);
            acc[0][j] += x * i32::from(y0[j]);
            acc[1][j] += x * i32::from(y1[j]);
            acc[2][j] += x * i32::from(y2[j]);
            acc[3][j] += x * i32::from(y3[j]);
        }
    }
    std::array::from_fn(|k| acc[k].iter().sum::<i32>() + dot_i8(&q[n..], &s[k][n..]))
}

pub(super) fn dot_i8(q: &[i8], s: &[i8]) -> i32 {
    q.iter()
        .zip(s)
        .map(|(&x, &y)| i32::from(x) * i32::from(y))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::{dot4_i8, dot4_i8_dispatch, dot_i8, Avx2, Avx512Vnni, DotLevel};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The portable and the dispatched (AVX2 where the CPU has it) integer dots, against one
    /// product at a time, at lengths with and without a tail.
    #[test]
    fn four_integer_dots_equal_the_plain_sums() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for d in [1, 15, 16, 17, 40, 63, 64, 65, 130, 384, 385] {
            // The extremes too: a query code of ±127 against ±127 (or −128) everywhere.
            let v = |rng: &mut ChaCha8Rng| -> Vec<i8> {
                (0..d)
                    .map(|_| match rng.random_range(0..4) {
                        0 => 127,
                        1 => -127,
                        _ => rng.random_range(-127..=127),
                    })
                    .collect()
            };
            let q = v(&mut rng);
            let s: Vec<Vec<i8>> = (0..4).map(|_| v(&mut rng)).collect();
            let rows = [&s[0][..], &s[1], &s[2], &s[3]];
            let want: [i32; 4] = std::array::from_fn(|k| dot_i8(&q, rows[k]));
            assert_eq!(dot4_i8(&q, rows), want, "d {d}");
            // Every level this CPU runs (the tokens exist only for those).
            let levels = [
                Some(DotLevel::Portable),
                Avx2::detect().map(DotLevel::Avx2),
                Avx512Vnni::detect().map(DotLevel::Vnni),
            ];
            for level in levels.into_iter().flatten() {
                assert_eq!(dot4_i8_dispatch(level, &q, rows), want, "d {d} {level:?}");
            }
        }
    }
}
