//! The chunked audio quantizer gives exactly the batch tokens, whatever the chunk sizes
//! (FORMATS.md's receptive-field rule), on the toy quantizer of tests/fixtures/models.

mod skip;
use proptest::prelude::*;
use qpgesture::models::{AudioQuantizer, SessionConfig, Token};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashSet;
use std::sync::OnceLock;

fn quantizer() -> &'static AudioQuantizer {
    static Q: OnceLock<AudioQuantizer> = OnceLock::new();
    Q.get_or_init(|| {
        let card = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/models/audio_quantizer.json"
        );
        AudioQuantizer::load(card, &SessionConfig::default()).unwrap()
    })
}

fn signal(seed: u64, n: usize) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| rng.random_range(-2.0f32..2.0)).collect()
}

fn streamed(samples: &[f32], chunks: impl IntoIterator<Item = usize>) -> Vec<Token> {
    let mut stream = quantizer().stream();
    let mut tokens = Vec::new();
    let mut rest = samples;
    for size in chunks {
        if rest.is_empty() {
            break;
        }
        let (chunk, tail) = rest.split_at(size.min(rest.len()));
        tokens.extend(stream.push(chunk).unwrap());
        rest = tail;
    }
    if !rest.is_empty() {
        tokens.extend(stream.push(rest).unwrap());
    }
    assert_eq!(stream.emitted(), tokens.len() as u64);
    assert!(stream.buffered() < quantizer().params().receptive_field + quantizer().params().hop);
    tokens
}

#[test]
fn random_chunk_sizes_give_the_batch_tokens() {
    let q = quantizer();
    for seed in 0..12u64 {
        let n = 6_000 + 1_500 * seed as usize + seed as usize * 37;
        let samples = signal(seed, n);
        let batch = q.quantize(&samples).unwrap();
        assert_eq!(batch.len(), q.token_count(n));
        let distinct: HashSet<u64> = batch.iter().map(|t| q.symbol(t).unwrap()).collect();
        assert!(
            distinct.len() >= 4,
            "seed {seed}: too few symbols for a meaningful test"
        );

        let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
        let max = [7, 160, 401, 2_500][seed as usize % 4];
        let sizes: Vec<usize> = (0..n).map(|_| rng.random_range(1..=max)).collect();
        assert_eq!(
            streamed(&samples, sizes),
            batch,
            "seed {seed}, chunks up to {max}"
        );
    }
}

#[test]
fn sample_by_sample_and_whole_give_the_batch_tokens() {
    let samples = signal(77, 3_000);
    let batch = quantizer().quantize(&samples).unwrap();
    assert_eq!(streamed(&samples, std::iter::repeat(1)), batch);
    assert_eq!(streamed(&samples, [samples.len()]), batch);
}

#[test]
fn reset_starts_a_new_signal() {
    let q = quantizer();
    let a = signal(1, 2_000);
    let b = signal(2, 2_000);
    let mut stream = q.stream();
    stream.push(&a[..1_234]).unwrap();
    stream.reset();
    assert_eq!(stream.buffered(), 0);
    let mut got = stream.push(&b).unwrap();
    got.extend(stream.push(&[]).unwrap());
    assert_eq!(got, q.quantize(&b).unwrap());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn any_chunking_gives_the_batch_tokens(
        seed in 0u64..1000,
        n in 0usize..5_000,
        sizes in proptest::collection::vec(1usize..900, 1..40),
    ) {
        let samples = signal(seed, n);
        let batch = quantizer().quantize(&samples).unwrap();
        prop_assert_eq!(streamed(&samples, sizes.iter().copied().cycle().take(n + 1)), batch);
    }
}

/// The same on the default models' quantizer (`mel-pq` once it is trained and committed; any
/// `QPGESTURE_MODELS` directory), on 8 s of a speech-like synthetic signal.
#[test]
fn the_default_quantizer_streams_exactly() {
    let card = qpgesture::models::set::card_path(
        &qpgesture::models::default_dir(),
        qpgesture::models::Role::AudioQuantizer,
    );
    if !card.is_file() {
        skip::skip(format_args!(
            "{} is absent (the default models are trained and committed in models/default)",
            card.display()
        ));
        return;
    }
    let q = AudioQuantizer::load(&card, &SessionConfig::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let n = 8 * 16_000;
    // Voiced stretches (a gliding harmonic tone under a syllable-rate envelope) and noise.
    let samples: Vec<f32> = (0..n)
        .map(|i| {
            let t = i as f32 / 16_000.0;
            let f0 = 120.0 + 40.0 * (0.7 * t).sin();
            let voiced: f32 = (1..6)
                .map(|h| (std::f32::consts::TAU * f0 * h as f32 * t).sin() / h as f32)
                .sum();
            let env = (std::f32::consts::TAU * 4.0 * t).sin().max(0.0);
            0.3 * env * voiced + 0.02 * rng.random_range(-1.0f32..1.0)
        })
        .collect();
    let batch = q.quantize(&samples).unwrap();
    assert_eq!(batch.len(), q.token_count(n));
    let distinct: HashSet<u64> = batch.iter().map(|t| q.symbol(t).unwrap()).collect();
    assert!(distinct.len() >= 2, "the signal gives a single symbol");
    for (seed, max) in [(1u64, 37usize), (2, 1_000), (3, 20_000)] {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut stream = q.stream();
        let mut tokens = Vec::new();
        let mut at = 0;
        while at < n {
            let size = rng.random_range(1..=max).min(n - at);
            tokens.extend(stream.push(&samples[at..at + size]).unwrap());
            at += size;
        }
        assert_eq!(tokens, batch, "{}: chunks up to {max}", card.display());
    }
}
