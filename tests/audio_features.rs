//! The log-mel front end and the per-position vector (src/audio_features), without models.

use proptest::prelude::*;
use qpgesture::audio_features::{
    mel_frames, AudioFeatureSettings, AudioFeatureSpec, MelConfig, MelStream,
};
use qpgesture::database::Settings;
use qpgesture::ErrorKind;
use rand::{Rng, SeedableRng};

fn tone(hz: f64, seconds: f64) -> Vec<f32> {
    (0..(seconds * 16000.0) as usize)
        .map(|i| (0.5 * (std::f64::consts::TAU * hz * i as f64 / 16000.0).sin()) as f32)
        .collect()
}

fn noise(n: usize, seed: u64) -> Vec<f32> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect()
}

fn bits(x: &[f32]) -> Vec<u32> {
    x.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn a_pure_tone_lands_in_the_band_centred_on_it() {
    let config = MelConfig::default();
    let centres = config.band_centres();
    let b = config.bands;
    for band in [2, 6, 12, 18, 23] {
        let frames = mel_frames(&config, &tone(centres[band], 0.5)).expect("frames");
        assert_eq!(frames.len(), config.frame_count(8000) * b);
        let mid = &frames[20 * b..21 * b];
        let loudest = (0..b)
            .max_by(|&i, &j| mid[i].total_cmp(&mid[j]))
            .expect("bands");
        assert_eq!(loudest, band, "tone at {:.0} Hz: {mid:?}", centres[band]);
        // Far from the tone, the bands are far quieter (more than 1000 times, e^7).
        for (i, &x) in mid.iter().enumerate() {
            if i.abs_diff(band) >= 4 {
                assert!(mid[band] - x > 7.0, "band {i} of a tone in {band}: {mid:?}");
            }
        }
    }
}

#[test]
fn silence_gives_the_floor() {
    let config = MelConfig::default();
    let frames = mel_frames(&config, &vec![0.0; 16000]).expect("frames");
    assert_eq!(frames.len(), 98 * config.bands);
    assert!(frames.iter().all(|&x| x == config.floor.ln()));
    assert_eq!(config.log_floor(), config.floor.ln());
    // Too short for one frame: no frames.
    assert!(mel_frames(&config, &[0.0; 399]).expect("frames").is_empty());
}

#[test]
fn a_front_end_with_more_bands_than_the_fft_resolves_is_refused() {
    let config = MelConfig {
        n_fft: 64,
        hop: 32,
        bands: 32,
        ..MelConfig::default()
    };
    let e = mel_frames(&config, &[0.0; 1000]).expect_err("empty band");
    assert_eq!(e.kind(), ErrorKind::InvalidInput);
    assert!(e.to_string().contains("covers no FFT bin"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn streaming_gives_the_batch_frames_bit_for_bit(
        len in 0usize..6000,
        seed in 0u64..1000,
        chunks in prop::collection::vec(0usize..1500, 1..40),
        hop in prop::sample::select(vec![160usize, 400, 97]),
    ) {
        let config = MelConfig { hop, ..MelConfig::default() };
        let samples = noise(len, seed);
        let batch = mel_frames(&config, &samples).expect("batch");
        let mut stream = MelStream::new(&config).expect("stream");
        let mut streamed = Vec::new();
        let mut at = 0;
        for size in chunks.iter().cycle() {
            if at >= samples.len() {
                break;
            }
            let end = (at + size.max(&1)).min(samples.len());
            let before = streamed.len();
            let made = stream.push(&samples[at..end], &mut streamed);
            prop_assert_eq!(streamed.len() - before, made * config.bands);
            at = end;
        }
        prop_assert_eq!(stream.frames(), config.frame_count(len));
        prop_assert_eq!(bits(&streamed), bits(&batch));
    }
}

/// A database's settings with audio features and the given statistics.
fn settings(mean: f32, std: f32) -> Settings {
    let features = AudioFeatureSettings::default();
    let bands = features.mel.bands;
    Settings {
        audio_features: Some(AudioFeatureSettings {
            mean: vec![mean; bands],
            std: vec![std; bands],
            ..features
        }),
        ..Settings::default()
    }
}

/// Frames whose value says where they are: frame `t`, band `b` holds `t + b / 100`.
fn ramp(frames: usize, bands: usize) -> Vec<f32> {
    (0..frames * bands)
        .map(|i| (i / bands) as f32 + (i % bands) as f32 / 100.0)
        .collect()
}

#[test]
fn the_vector_averages_the_frames_nearest_each_window_time() {
    let spec = AudioFeatureSpec::from_settings(&settings(1.0, 2.0)).expect("spec");
    let b = spec.bands();
    assert_eq!((b, spec.window(), spec.dim()), (24, 16, 384));
    let frames = ramp(1000, b);
    let mut v = vec![0.0; spec.dim()];
    // Centre 2.0 s: the default window's times 2 + (k − 7.5)/2 · 8/60 s, k = 0..16 (half a code
    // apart); each nearest frame is (time · 16000 − 200) / 160, rounded.
    spec.vector(&frames, 2.0, &mut v).expect("vector");
    for (slot, k) in v.chunks_exact(b).zip(0..16) {
        let time = 2.0 + (f64::from(k) - 7.5) / 2.0 * 8.0 / 60.0;
        let nearest = ((time * 16000.0 - 200.0) / 160.0).round();
        for (band, &x) in slot.iter().enumerate() {
            // The mean of frames nearest−2 ..= nearest+2 is the nearest's value; then (x − 1)/2.
            let expected = (nearest as f32 + band as f32 / 100.0 - 1.0) / 2.0;
            assert!(
                (x - expected).abs() < 1e-4,
                "slot {k} band {band}: {x} vs {expected}"
            );
        }
    }
}

#[test]
fn at_the_edges_the_frames_clamp() {
    let spec = AudioFeatureSpec::from_settings(&settings(0.0, 1.0)).expect("spec");
    let b = spec.bands();
    let frames = ramp(50, b);
    let mut v = vec![0.0; spec.dim()];
    spec.vector(&frames, 0.0, &mut v).expect("vector");
    // Every time before the first frame: frames 0, 0, 0, 1, 2 averaged.
    assert!((v[0] - 0.6).abs() < 1e-6, "{}", v[0]);
    spec.vector(&frames, 100.0, &mut v).expect("vector");
    // Far past the end: the last frame.
    assert!(v.chunks_exact(b).all(|s| (s[0] - 49.0).abs() < 1e-6));
}

#[test]
fn frames_needed_until_is_exactly_enough() {
    let spec = AudioFeatureSpec::from_settings(&settings(0.5, 3.0)).expect("spec");
    let frames = noise(600 * spec.bands(), 7);
    let mut full = vec![0.0; spec.dim()];
    let mut part = vec![0.0; spec.dim()];
    for centre in [0.3, 1.0, 1.2345, 2.5] {
        let need = spec.frames_needed_until(centre);
        assert!(need < 600);
        spec.vector(&frames, centre, &mut full).expect("vector");
        spec.vector(&frames[..need * spec.bands()], centre, &mut part)
            .expect("vector");
        assert_eq!(bits(&part), bits(&full), "centre {centre}");
        spec.vector(&frames[..(need - 1) * spec.bands()], centre, &mut part)
            .expect("vector");
        assert_ne!(bits(&part), bits(&full), "centre {centre}: one frame fewer");
        // A stream's recent frames only: from the first frame needed on, the same vector.
        let first = spec.first_frame_needed(centre);
        let recent = &frames[first * spec.bands()..need * spec.bands()];
        spec.vector_in(recent, first, centre, &mut part)
            .expect("vector");
        assert_eq!(
            bits(&part),
            bits(&full),
            "centre {centre} from frame {first}"
        );
        let e = spec
            .vector_in(&recent[spec.bands()..], first + 1, centre, &mut part)
            .expect_err("a frame too few at the start");
        assert_eq!(e.kind(), ErrorKind::InvalidInput);
    }
}

#[test]
fn bad_inputs_and_a_database_without_features_are_refused() {
    let e = AudioFeatureSpec::from_settings(&Settings::default()).expect_err("no features");
    assert_eq!(e.kind(), ErrorKind::Mismatch);
    assert!(e.to_string().contains("--audio-features"), "{e}");
    let mut s = settings(0.0, 1.0);
    if let Some(f) = &mut s.audio_features {
        f.std.pop();
    }
    assert_eq!(
        AudioFeatureSpec::from_settings(&s)
            .expect_err("short")
            .kind(),
        ErrorKind::Mismatch
    );
    let spec = AudioFeatureSpec::from_settings(&settings(0.0, 1.0)).expect("spec");
    let mut v = vec![0.0; spec.dim()];
    assert!(spec.vector(&[], 1.0, &mut v).is_err());
    assert!(spec.vector(&[0.0; 25], 1.0, &mut v).is_err());
    assert!(spec.vector(&[0.0; 24], 1.0, &mut v[1..]).is_err());
}

#[test]
fn older_settings_without_the_field_still_load() {
    let mut json = serde_json::to_value(Settings::default()).expect("json");
    assert!(json.get("audio_features").is_none());
    json.as_object_mut()
        .expect("object")
        .remove("audio_features");
    let s: Settings = serde_json::from_value(json).expect("settings");
    assert_eq!(s.audio_features, None);
    let with = settings(0.25, 1.5);
    let text = serde_json::to_string(&with).expect("json");
    assert_eq!(serde_json::from_str::<Settings>(&text).expect("back"), with);
}
