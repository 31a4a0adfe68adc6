//! The bit-parallel Levenshtein distance equals the textbook dynamic programme on random pairs
//! (the exactness the index promises), and the per-code minimum equals a naive loop.

use qpgesture::matching::levenshtein::{levenshtein_dp, min_per_code, QueryMasks, NO_POSITION};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How symbols are drawn. Small alphabets make matches frequent, which is where bugs show.
#[derive(Debug, Clone, Copy)]
enum Alphabet {
    /// Uniform in `0..n`.
    Range(u32),
    /// Any `u32`.
    Full,
    /// Four fixed large symbols: frequent matches among values near `u32::MAX`.
    SparseHigh,
}

const ALPHABETS: [Alphabet; 9] = [
    Alphabet::Range(2),
    Alphabet::Range(4),
    Alphabet::Range(320),
    Alphabet::Range(65_536),
    Alphabet::Range(65_537),
    Alphabet::Range(102_400),
    Alphabet::Full,
    Alphabet::SparseHigh,
    Alphabet::Range(1),
];

const WIDTHS: [usize; 12] = [1, 2, 3, 5, 8, 9, 16, 31, 32, 33, 63, 64];

fn symbol(rng: &mut ChaCha8Rng, alphabet: Alphabet) -> u32 {
    match alphabet {
        Alphabet::Range(n) => rng.random_range(0..n),
        Alphabet::Full => rng.random(),
        Alphabet::SparseHigh => {
            [u32::MAX, u32::MAX - 1, 0x8000_0000, 65_536][rng.random_range(0..4)]
        }
    }
}

fn string(rng: &mut ChaCha8Rng, alphabet: Alphabet, len: usize) -> Vec<u32> {
    (0..len).map(|_| symbol(rng, alphabet)).collect()
}

/// A copy of `s` with a few random edits, so that near-equal pairs (small distances) are common.
fn mutate(rng: &mut ChaCha8Rng, alphabet: Alphabet, s: &[u32], max_len: usize) -> Vec<u32> {
    let mut out = s.to_vec();
    for _ in 0..rng.random_range(0..4) {
        let at = rng.random_range(0..=out.len());
        match rng.random_range(0..3) {
            0 if out.len() < max_len => out.insert(at, symbol(rng, alphabet)),
            1 if at < out.len() => {
                out.remove(at);
            }
            _ if at < out.len() => out[at] = symbol(rng, alphabet),
            _ => {}
        }
    }
    out
}

#[test]
fn bit_parallel_equals_dp_on_100_000_pairs() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x1e7e_5e7e);
    let mut masks = QueryMasks::new();
    let mut pairs = 0usize;
    let mut nonzero_matches = 0usize;
    while pairs < 100_000 {
        for &alphabet in &ALPHABETS {
            for &width in &WIDTHS {
                let query = {
                    let len = rng.random_range(0..=width);
                    string(&mut rng, alphabet, len)
                };
                let text = if rng.random_bool(0.5) {
                    mutate(&mut rng, alphabet, &query, width)
                } else {
                    {
                        let len = rng.random_range(0..=width);
                        string(&mut rng, alphabet, len)
                    }
                };
                masks.set_query(&query).unwrap();
                let want = levenshtein_dp(&query, &text);
                let got = masks.distance(&text);
                assert_eq!(got, want, "{alphabet:?} query {query:?} text {text:?}");
                let longer = query.len().max(text.len()) as u32;
                if want > 0 && want < longer {
                    nonzero_matches += 1;
                }
                pairs += 1;
            }
        }
    }
    // The generator must really produce partial matches, not only equal or disjoint strings.
    assert!(nonzero_matches > pairs / 4, "{nonzero_matches} of {pairs}");
}

#[test]
fn texts_longer_than_a_word() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut masks = QueryMasks::new();
    for &alphabet in &ALPHABETS {
        for _ in 0..200 {
            let query = {
                let len = rng.random_range(0..=64);
                string(&mut rng, alphabet, len)
            };
            let text = {
                let len = rng.random_range(0..=200);
                string(&mut rng, alphabet, len)
            };
            masks.set_query(&query).unwrap();
            assert_eq!(masks.distance(&text), levenshtein_dp(&query, &text));
        }
    }
}

#[test]
fn min_per_code_equals_naive_loop() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut masks = QueryMasks::new();
    // 300 symbols: windows with and without a common symbol mix, and tie at distance 9.
    for &alphabet in &[
        Alphabet::Range(2),
        Alphabet::Range(4),
        Alphabet::Range(300),
        Alphabet::Range(102_400),
    ] {
        // 70: wider than the cached match masks, compared one window at a time.
        for &width in &[0usize, 1, 9, 64, 70] {
            let positions = 2_000;
            // About five windows per code, so that many minima are ties at max(m, width).
            let codebook = 400;
            let windows = string(&mut rng, alphabet, positions * width);
            // Codes come in runs, as in a clip, with some codes never used.
            let codes: Vec<u32> = (0..positions)
                .map(|p| ((p / 3) as u32 * 7) % (codebook as u32 - 5))
                .collect();
            let eligible: Vec<bool> = (0..positions).map(|_| rng.random_bool(0.8)).collect();
            let query = string(&mut rng, alphabet, width.min(64));
            masks.set_query(&query).unwrap();

            let mut dist = vec![0u32; codebook];
            let mut pos = vec![0u32; codebook];
            min_per_code(
                &masks,
                &windows,
                width,
                &codes,
                |p| eligible[p],
                &mut dist,
                &mut pos,
            )
            .unwrap();

            let mut want_dist = vec![u32::MAX; codebook];
            let mut want_pos = vec![NO_POSITION; codebook];
            for p in 0..positions {
                if !eligible[p] {
                    continue;
                }
                let d = levenshtein_dp(&query, &windows[p * width..(p + 1) * width]);
                let c = codes[p] as usize;
                if d < want_dist[c] {
                    want_dist[c] = d;
                    want_pos[c] = p as u32;
                }
            }
            assert_eq!(dist, want_dist, "{alphabet:?} width {width}");
            assert_eq!(pos, want_pos, "{alphabet:?} width {width}");
            assert!(want_pos.contains(&NO_POSITION));
        }
    }
}
