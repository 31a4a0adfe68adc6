//! One matching step's audio distances on the paper's 4-hour database (the size the 1 ms step target is set for): one query
//! window against 108,000 windows of 9 symbols over a 102,400-symbol alphabet, keeping the
//! per-code minimum over 512 codes. Bit-parallel against the textbook dynamic programme.
//!
//! With 102,400 uniform symbols almost no window shares a symbol with the query, and such
//! windows skip the bit-vector pass; the `dense` case draws from 64 symbols so that nearly every
//! window runs it: the worst case for skewed real token distributions.
//!
//! Run: `cargo bench --bench levenshtein -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion};
use qpgesture::matching::levenshtein::{levenshtein_dp, min_per_code, QueryMasks};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

const POSITIONS: usize = 108_000;
const WIDTH: usize = 9;
const ALPHABET: u32 = 320 * 320;
const DENSE_ALPHABET: u32 = 64;
const CODES: usize = 512;

struct Database {
    windows: Vec<u32>,
    codes: Vec<u32>,
    query: Vec<u32>,
}

/// Windows slide over one token stream, as in a database where window p holds the symbols at
/// the codes p-4..=p+4; the query is a database window with two symbols changed.
fn database(alphabet: u32) -> Database {
    let mut rng = ChaCha8Rng::seed_from_u64(2023);
    let stream: Vec<u32> = (0..POSITIONS + WIDTH)
        .map(|_| rng.random_range(0..alphabet))
        .collect();
    let windows: Vec<u32> = (0..POSITIONS)
        .flat_map(|p| stream[p..p + WIDTH].iter().copied())
        .collect();
    let codes = (0..POSITIONS)
        .map(|_| rng.random_range(0..CODES as u32))
        .collect();
    let at = rng.random_range(0..POSITIONS);
    let mut query = windows[at * WIDTH..(at + 1) * WIDTH].to_vec();
    query[2] = rng.random_range(0..alphabet);
    query[6] = rng.random_range(0..alphabet);
    Database {
        windows,
        codes,
        query,
    }
}

fn bench(c: &mut Criterion) {
    let db = database(ALPHABET);
    let dense = database(DENSE_ALPHABET);
    let mut masks = QueryMasks::new();
    let mut dist = vec![0u32; CODES];
    let mut pos = vec![0u32; CODES];
    let mut group = c.benchmark_group("levenshtein_108k_windows_w9");
    group.bench_function("bit_parallel_min_per_code_dense_64", |b| {
        b.iter(|| {
            masks.set_query(black_box(&dense.query)).unwrap();
            min_per_code(
                &masks,
                black_box(&dense.windows),
                WIDTH,
                &dense.codes,
                |_| true,
                &mut dist,
                &mut pos,
            )
            .unwrap();
            black_box(&dist);
        })
    });
    group.bench_function("bit_parallel_min_per_code", |b| {
        b.iter(|| {
            masks.set_query(black_box(&db.query)).unwrap();
            min_per_code(
                &masks,
                black_box(&db.windows),
                WIDTH,
                &db.codes,
                |_| true,
                &mut dist,
                &mut pos,
            )
            .unwrap();
            black_box(&dist);
        })
    });
    group.bench_function("dp_min_per_code", |b| {
        b.iter(|| {
            dist.fill(u32::MAX);
            for (p, &code) in db.codes.iter().enumerate() {
                let d = levenshtein_dp(
                    &db.query,
                    black_box(&db.windows[p * WIDTH..(p + 1) * WIDTH]),
                );
                let best = &mut dist[code as usize];
                if d < *best {
                    *best = d;
                    pos[code as usize] = p as u32;
                }
            }
            black_box(&dist);
        })
    });
    group.finish();
    c.bench_function("set_query_w9", |b| {
        b.iter(|| masks.set_query(black_box(&db.query)).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
