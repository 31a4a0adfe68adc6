//! The runtime on the toy models of tests/fixtures/models (made by tests/fixtures/make_fixtures.py):
//! loading, probes, and each typed wrapper. Needs the ONNX Runtime library that
//! `scripts/fetch_onnxruntime.sh` puts in `.runtime/` (found with no environment variable).

mod skip;
use qpgesture::models::check::{check_dir, reference_check};
use qpgesture::models::probe::run_probe;
use qpgesture::models::runtime::{find_library, Lookup};
use qpgesture::models::set::card_path;
use qpgesture::models::{
    cosine, default_dir, AudioQuantizer, Frame, Model, ModelSet, PhaseEncoder, Role, SessionConfig,
    TextEncoder, Velocity, VqvaeDecoder, VqvaeEncoder, FRAME_DIM, PHASE_WINDOW,
};
use qpgesture::ErrorKind;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

fn fixtures() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/models"
    ))
}

fn card(role: Role) -> PathBuf {
    card_path(&fixtures(), role)
}

fn config() -> SessionConfig {
    SessionConfig::default()
}

#[test]
fn the_library_is_found_without_environment_variables() {
    let lookup = Lookup {
        qpgesture_ort_lib: None,
        ort_dylib_path: None,
        ..Lookup::from_env()
    };
    let path = find_library(&lookup).expect("run scripts/fetch_onnxruntime.sh first");
    assert!(path.is_file());
    assert!(
        path.starts_with(env!("CARGO_MANIFEST_DIR")),
        "{}",
        path.display()
    );
}

#[test]
fn every_fixture_loads_and_reproduces_its_probe() {
    for role in Role::ALL {
        let model = Model::load(card(role), &config()).unwrap();
        assert_eq!(model.card().role(), role);
        let report = run_probe(&model).unwrap();
        assert!(!report.outputs.is_empty());
        assert!(report.ok(), "{role}: {report:?}");
    }
}

#[test]
fn check_dir_passes_on_the_fixtures() {
    let report = check_dir(&fixtures(), &config()).unwrap();
    assert_eq!(report.models.len(), 5);
    assert!(report.missing.is_empty());
    assert!(report.ok(), "{report:?}");
}

#[test]
fn model_set_loads_the_default_layout() {
    let set = ModelSet::load(fixtures(), &config()).unwrap();
    assert_eq!(set.audio.params().groups, vec![5, 3]);
    assert_eq!(set.text.dim(), 384);
    assert_eq!(set.vqvae_decoder.params().context_codes, 1);
}

#[test]
fn model_set_names_missing_files_and_their_maker() {
    let dir = tempfile::tempdir().unwrap();
    let err = ModelSet::load(dir.path(), &config()).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::NotFound);
    let m = err.to_string();
    assert!(m.contains("audio_quantizer.json"), "{m}");
    assert!(m.contains("fit-mel-pq"), "{m}");
}

#[test]
fn default_dir_is_the_repository_models_default_unless_overridden() {
    if std::env::var_os("QPGESTURE_MODELS").is_none() {
        assert_eq!(
            default_dir(),
            Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default")
        );
    }
}

#[test]
fn audio_token_count_follows_the_receptive_field_rule() {
    let q = AudioQuantizer::load(card(Role::AudioQuantizer), &config()).unwrap();
    let (hop, rf) = (q.params().hop, q.params().receptive_field);
    for n in [0, rf - 1, rf, rf + hop - 1, rf + hop, 3 * rf + 7] {
        let samples = vec![0.25f32; n];
        let tokens = q.quantize(&samples).unwrap();
        assert_eq!(tokens.len(), q.token_count(n), "n = {n}");
        assert!(tokens.iter().all(|t| t.len() == 2 && t[0] < 5 && t[1] < 3));
    }
    assert_eq!(q.symbol_count(), 15);
    assert_eq!(q.symbol(&[4, 2]).unwrap(), 14);
}

#[test]
fn a_token_depends_only_on_its_window() {
    let q = AudioQuantizer::load(card(Role::AudioQuantizer), &config()).unwrap();
    let (hop, rf) = (q.params().hop, q.params().receptive_field);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let samples: Vec<f32> = (0..rf + 9 * hop)
        .map(|_| rng.random_range(-2.0..2.0))
        .collect();
    let all = q.quantize(&samples).unwrap();
    for t in 0..all.len() {
        let window = &samples[t * hop..t * hop + rf];
        assert_eq!(
            q.quantize(window).unwrap(),
            vec![all[t].clone()],
            "token {t}"
        );
    }
}

fn frames(rng: &mut ChaCha8Rng, n: usize) -> Vec<Frame> {
    (0..n)
        .map(|_| std::array::from_fn(|_| rng.random_range(-2.0f32..2.0)))
        .collect()
}

#[test]
fn vqvae_encodes_one_code_per_8_frames_and_decodes_8_frames_per_code() {
    let enc = VqvaeEncoder::load(card(Role::VqvaeEncoder), &config()).unwrap();
    let dec = VqvaeDecoder::load(card(Role::VqvaeDecoder), &config()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let codes = enc.encode(&frames(&mut rng, 48)).unwrap();
    assert_eq!(codes.len(), 6);
    assert!(codes.iter().all(|&c| c < enc.params().codebook_size));
    let motion = dec.decode(&codes).unwrap();
    assert_eq!(motion.len(), 48);
    let err = enc.encode(&frames(&mut rng, 12)).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::InvalidInput);
    let err = dec.decode(&[enc.params().codebook_size]).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::InvalidInput);
}

#[test]
fn decode_with_context_gives_the_frames_of_a_longer_decode() {
    let dec = VqvaeDecoder::load(card(Role::VqvaeDecoder), &config()).unwrap();
    let codes = [3u32, 14, 0, 7, 7, 11, 2, 9];
    let whole = dec.decode(&codes).unwrap();
    for k in 1..codes.len() {
        let tail = dec.decode_with_context(&codes[..k], &codes[k..]).unwrap();
        assert_eq!(tail.len(), whole.len() - 8 * k);
        for (a, b) in tail.iter().zip(&whole[8 * k..]) {
            assert!(a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-6));
        }
    }
    // The toy decoder does use its context: without it the first code's frames differ.
    let bare = dec.decode(&codes[4..]).unwrap();
    let differs = bare[..8]
        .iter()
        .zip(&whole[32..40])
        .any(|(a, b)| a.iter().zip(b).any(|(x, y)| (x - y).abs() > 1e-3));
    assert!(differs);
}

#[test]
fn phase_manifold_is_batched_and_is_amplitude_times_sin_and_cos() {
    let ph = PhaseEncoder::load(card(Role::PhaseEncoder), &config()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let windows: Vec<Vec<Velocity>> = (0..3).map(|_| frames(&mut rng, PHASE_WINDOW)).collect();
    let refs: Vec<&[Velocity]> = windows.iter().map(Vec::as_slice).collect();
    let batch = ph.phase(&refs).unwrap();
    assert_eq!(batch.len(), 3);
    for (i, w) in refs.iter().enumerate() {
        let one = ph.manifold(&[w]).unwrap();
        for (a, b) in one[0].iter().zip(&batch[i].manifold) {
            assert!((a - b).abs() <= 1e-5, "window {i}");
        }
        let p = &batch[i];
        for c in 0..8 {
            let angle = std::f32::consts::TAU * p.shift[c];
            assert!((p.manifold[c] - p.amplitude[c] * angle.sin()).abs() <= 1e-4);
            assert!((p.manifold[8 + c] - p.amplitude[c] * angle.cos()).abs() <= 1e-4);
        }
    }
    let short = frames(&mut rng, PHASE_WINDOW - 1);
    assert_eq!(
        ph.manifold(&[&short]).unwrap_err().kind(),
        ErrorKind::InvalidInput
    );
    assert_eq!(FRAME_DIM, 135);
}

#[test]
fn text_embeddings_are_unit_length_and_independent_of_the_batch() {
    let te = TextEncoder::load(card(Role::TextEncoder), &config()).unwrap();
    let sentences = ["i think this is big", "no", "you do not know this hand"];
    let batch = te.embed(&sentences).unwrap();
    assert_eq!(batch.len(), 3);
    for (s, b) in sentences.iter().zip(&batch) {
        assert_eq!(b.len(), 384);
        let norm: f32 = b.iter().map(|x| x * x).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-5);
        let alone = te.embed(&[s]).unwrap();
        assert!(cosine(&alone[0], b) > 0.999_999, "{s}");
    }
    assert!(cosine(&batch[0], &batch[1]) < 0.99);
    assert!(te.embed(&[]).unwrap().is_empty());
}

#[test]
fn text_longer_than_max_tokens_is_truncated() {
    let te = TextEncoder::load(card(Role::TextEncoder), &config()).unwrap();
    let max = te.params().max_tokens; // 12: [CLS] + 10 words + [SEP]
    let words: Vec<&str> = "i you we they think big small no yes here there everything is are"
        .split(' ')
        .collect();
    assert!(words.len() > max);
    let long = te.embed(&[&words.join(" ")]).unwrap();
    let head = te.embed(&[&words[..max - 2].join(" ")]).unwrap();
    let shorter = te.embed(&[&words[..max - 3].join(" ")]).unwrap();
    assert!(cosine(&long[0], &head[0]) > 0.999_999);
    assert!(cosine(&long[0], &shorter[0]) < 0.9999);
}

#[test]
fn toy_text_encoder_matches_its_stored_reference() {
    let te = TextEncoder::load(card(Role::TextEncoder), &config()).unwrap();
    let r = reference_check(&te).unwrap();
    assert_eq!(r.sentences, 6);
    assert!(r.ok(), "{r:?}");
}

/// The real all-MiniLM-L6-v2 export (`scripts/setup.sh` makes it; not committed), or `None`
/// with a message.
fn real_text_encoder() -> Option<TextEncoder> {
    let path = card_path(&default_dir(), Role::TextEncoder);
    if !path.is_file() {
        skip::skip(format_args!(
            "{} is absent (scripts/setup.sh exports the text encoder)",
            path.display()
        ));
        return None;
    }
    Some(TextEncoder::load(&path, &config()).unwrap())
}

#[test]
#[ignore = "needs the text encoder exported by scripts/setup.sh"]
fn real_text_encoder_matches_sentence_transformers() {
    let Some(te) = real_text_encoder() else {
        return;
    };
    assert_eq!(te.dim(), 384);
    let r = reference_check(&te).unwrap();
    assert_eq!(r.sentences, 20);
    assert!(
        r.min_cosine > 0.9999,
        "min cosine {} ({:?})",
        r.min_cosine,
        r.worst
    );
}

/// The property cross-stream text batching rests on: with the real encoder in its batch-invariant
/// mode, a sentence's embedding is the same bit for bit alone and in any batch, whatever the
/// other sentences, their number, their lengths and its place among them; and it stays within
/// the last bits of the plain mode's.
#[test]
#[ignore = "needs the text encoder exported by scripts/setup.sh"]
fn real_batch_invariant_text_encoder_gives_a_sentence_the_same_bits_in_every_batch() {
    let Some(te) = real_text_encoder() else {
        return;
    };
    let te = te.batch_invariant();
    let vocabulary: Vec<&str> = "i you we they think big small no yes here there is are the a \
        market house went home show me other way round please what about it really very red left \
        side over and then all after long day at work hand know this that right so do"
        .split_whitespace()
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let sentences: Vec<String> = (0..48)
        .map(|_| {
            let n = rng.random_range(1..=24);
            (0..n)
                .map(|_| vocabulary[rng.random_range(0..vocabulary.len())])
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect();
    let alone: Vec<Vec<f32>> = sentences
        .iter()
        .map(|s| te.embed(&[s.as_str()]).unwrap().remove(0))
        .collect();
    for trial in 0..40 {
        let n = rng.random_range(2..=16);
        let picks: Vec<usize> = (0..n)
            .map(|_| rng.random_range(0..sentences.len()))
            .collect();
        let batch: Vec<&str> = picks.iter().map(|&i| sentences[i].as_str()).collect();
        let rows = te.embed(&batch).unwrap();
        for (row, &i) in rows.iter().zip(&picks) {
            assert_eq!(
                row, &alone[i],
                "trial {trial}: {:?} in a batch of {n}",
                sentences[i]
            );
        }
    }
}
