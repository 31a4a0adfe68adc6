//! The streaming session against offline generation: for the same audio, words
//! and seed, a stream fed in chunks gives `generate`'s codes and frames. Skipped with a note
//! when setup has not made the default database and text encoder.

mod skip;
mod speech_common;

use qpgesture::corpus::{read_wav, Word};
use qpgesture::database::default_path;
use qpgesture::engine::{self, OfflineConfig, Speech};
use qpgesture::matching::matcher::Controls;
use qpgesture::models::{default_dir, ModelSet, SessionConfig};
use qpgesture::stream::{
    Encoding, FrameFormat, InputLimits, Output, ServedDatabase, Session, StreamSettings,
};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn served() -> Option<Arc<ServedDatabase>> {
    if !speech_common::defaults_present() {
        return None;
    }
    let models = ModelSet::load(default_dir(), &SessionConfig::default()).expect("models");
    Some(Arc::new(
        ServedDatabase::load("default", &default_path(), models).expect("default database"),
    ))
}

/// A synthetic take (speaker seed 5): its WAV and words.
fn take(dir: &Path, seconds: f64) -> (PathBuf, Vec<Word>) {
    speech_common::synthetic_take(dir, 5, seconds)
}

/// Writes `samples` as a 16-bit WAV of `channels` identical channels at `rate`; returns the
/// interleaved PCM bytes.
fn write_s16(path: &Path, samples: &[f32], rate: u32, channels: u16) -> Vec<u8> {
    let spec = hound::WavSpec {
        channels,
        sample_rate: rate,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::create(path, spec).expect("wav");
    let mut bytes = Vec::new();
    for &x in samples {
        let v = (x.clamp(-1.0, 1.0) * 32767.0) as i16;
        for _ in 0..channels {
            w.write_sample(v).expect("sample");
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    w.finalize().expect("finalize");
    bytes
}

fn settings(rate: u32, encoding: Encoding, channels: usize, frames: FrameFormat) -> StreamSettings {
    StreamSettings {
        sample_rate: rate,
        encoding,
        channels,
        frames,
        controls: Controls {
            seed: 3,
            ..Controls::default()
        },
        word_wait: Duration::from_secs(3600),
        lookahead_codes: engine::DEFAULT_LOOKAHEAD_CODES,
        max_chunk_seconds: 10.0,
        max_stream_seconds: 3600.0,
        max_word_lead_seconds: 3600.0,
        expect_words: true,
        input: InputLimits::default(),
        target: None,
    }
}

struct Streamed {
    codes: Vec<[u32; 4]>,
    frames: Vec<Vec<f32>>,
}

/// Streams `bytes` in chunks of `chunk` bytes, the words first.
fn stream(
    served: &Arc<ServedDatabase>,
    s: StreamSettings,
    bytes: &[u8],
    words: &[Word],
    chunk: usize,
) -> Streamed {
    let mut session = Session::new(served.clone(), s).expect("session");
    let now = Instant::now();
    let mut outputs = Vec::new();
    for w in words {
        outputs.extend(session.push_word(w.clone(), now).expect("word"));
    }
    for c in bytes.chunks(chunk) {
        outputs.extend(session.push_audio(c, now).expect("audio"));
    }
    let end = session.end(now).expect("end");
    outputs.extend(end.outputs);
    let mut codes = Vec::new();
    let mut frames = Vec::new();
    for o in outputs {
        if let Output::Step(s) = o {
            assert_eq!(
                s.record.planned.index as usize,
                codes.len(),
                "steps in order"
            );
            assert_eq!(s.frames_start as usize, frames.len(), "frames in order");
            codes.push(s.record.choice.codes);
            frames.extend(s.frames);
        }
    }
    assert_eq!(end.frames_start as usize, frames.len());
    frames.extend(end.frames);
    assert_eq!(end.stats.steps as usize, codes.len());
    Streamed { codes, frames }
}

fn offline(served: &ServedDatabase, wav: &Path, words: &[Word]) -> engine::Generation {
    let (samples, info) = read_wav(wav).expect("wav");
    let speech = Speech {
        samples,
        seconds: info.duration(),
        words: words.to_vec(),
    };
    let config = OfflineConfig {
        controls: Controls {
            seed: 3,
            ..Controls::default()
        },
        ..OfflineConfig::default()
    };
    engine::generate(served.database(), &served.models, &speech, &config).expect("generate")
}

#[test]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
fn a_stream_gives_the_codes_and_frames_of_generate() {
    let Some(served) = served() else { return };
    let tmp = tempfile::tempdir().expect("tempdir");
    let (wav, words) = take(tmp.path(), 20.0);
    let (samples, info) = read_wav(&wav).expect("wav");
    assert_eq!(info.sample_rate, 16_000);
    let want = offline(&served, &wav, &words);
    let want_codes: Vec<[u32; 4]> = want.steps.iter().map(|s| s.choice.codes).collect();
    let want_frames = engine::destandardize(served.database(), &want.frames).expect("frames");

    // 16 kHz float, 100 ms chunks, frames as matrices.
    let bytes: Vec<u8> = samples.iter().flat_map(|x| x.to_le_bytes()).collect();
    let s = stream(
        &served,
        settings(16_000, Encoding::PcmF32le, 1, FrameFormat::Matrices),
        &bytes,
        &words,
        6400,
    );
    assert_eq!(s.codes, want_codes);
    assert_eq!(s.frames.len(), want_frames.len());
    for (a, b) in s.frames.iter().zip(&want_frames) {
        assert_eq!(a.as_slice(), b.as_slice());
    }

    // Odd chunk sizes give the same.
    let s = stream(
        &served,
        settings(16_000, Encoding::PcmF32le, 1, FrameFormat::None),
        &bytes,
        &words,
        4 * 777,
    );
    assert_eq!(s.codes, want_codes);
    assert!(s.frames.is_empty());
}

#[test]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
fn a_stream_at_another_rate_in_stereo_gives_the_codes_of_generate_on_the_same_wav() {
    let Some(served) = served() else { return };
    let tmp = tempfile::tempdir().expect("tempdir");
    let (wav, words) = take(tmp.path(), 12.0);
    let (samples, _) = read_wav(&wav).expect("wav");
    let stereo = tmp.path().join("stereo.wav");
    let bytes = write_s16(&stereo, &samples, 22_050, 2);
    let want = offline(&served, &stereo, &words);
    let want_codes: Vec<[u32; 4]> = want.steps.iter().map(|s| s.choice.codes).collect();
    let s = stream(
        &served,
        settings(22_050, Encoding::PcmS16le, 2, FrameFormat::Quaternions),
        &bytes,
        &words,
        2 * 2 * 2205,
    );
    assert_eq!(s.codes, want_codes);
    assert_eq!(s.frames.len(), want.frames.len());
    let joints = served.skeleton.joints.len();
    assert!(s.frames.iter().all(|f| f.len() == 4 * joints));
}

#[test]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
fn late_words_are_waited_for_then_the_step_goes_ahead_with_a_warning() {
    let Some(served) = served() else { return };
    let tmp = tempfile::tempdir().expect("tempdir");
    let (wav, words) = take(tmp.path(), 10.0);
    let (samples, _) = read_wav(&wav).expect("wav");
    let bytes: Vec<u8> = samples.iter().flat_map(|x| x.to_le_bytes()).collect();
    let mut s = settings(16_000, Encoding::PcmF32le, 1, FrameFormat::None);
    s.word_wait = Duration::from_millis(300);
    let mut session = Session::new(served.clone(), s).expect("session");
    let t0 = Instant::now();
    // Two seconds of audio and no words: step 0's audio is there, its words are not.
    let first = session.push_audio(&bytes[..2 * 64_000], t0).expect("audio");
    assert!(
        first.is_empty(),
        "no step may go ahead before the word wait"
    );
    let deadline = session.deadline().expect("a step waits for words");
    assert_eq!(deadline, t0 + Duration::from_millis(300));
    let out = session.on_deadline(deadline).expect("deadline");
    assert!(
        matches!(
            &out[0],
            Output::Warning {
                code: "words_late",
                ..
            }
        ),
        "{out:?}"
    );
    let Output::Step(step) = &out[1] else {
        panic!("{out:?}")
    };
    assert!(step.words_late);
    assert_eq!(step.record.planned.index, 0);
    // A word for a step already matched is dropped with a warning, not an error.
    let early = Word {
        text: "early".into(),
        start: 0.1,
        end: 0.2,
    };
    let out = session.push_word(early, deadline).expect("late word");
    assert!(
        out.iter().any(|o| matches!(
            o,
            Output::Warning {
                code: "word_dropped",
                ..
            }
        )),
        "{out:?}"
    );
    // Words out of order are refused.
    let back = Word {
        text: "back".into(),
        start: 0.05,
        end: 0.1,
    };
    assert!(session.push_word(back, deadline).is_err());
    assert!(!words.is_empty());
}

#[test]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
fn bad_settings_and_bad_audio_are_refused() {
    let Some(served) = served() else { return };
    for (rate, channels) in [(0, 1), (1, 1), (7_999, 1), (192_001, 1), (16_000, 0)] {
        let e = Session::new(
            served.clone(),
            settings(rate, Encoding::PcmS16le, channels, FrameFormat::None),
        )
        .expect_err("bad settings");
        assert_eq!(e.kind(), qpgesture::ErrorKind::InvalidInput, "{e}");
    }
    let mut session = Session::new(
        served.clone(),
        settings(16_000, Encoding::PcmS16le, 1, FrameFormat::None),
    )
    .expect("session");
    let now = Instant::now();
    assert!(
        session.push_audio(&[0, 0, 0], now).is_err(),
        "odd byte count"
    );
    assert!(
        session.push_audio(&vec![0; 2 * 16_000 * 11], now).is_err(),
        "an 11 s chunk"
    );
    session
        .push_audio(&[0; 3200], now)
        .expect("a good chunk still goes");
    let mut far = Word {
        text: "far".into(),
        start: 600.0,
        end: 600.5,
    };
    let mut s = settings(16_000, Encoding::PcmF32le, 1, FrameFormat::None);
    s.max_word_lead_seconds = 30.0;
    let mut session = Session::new(served.clone(), s).expect("session");
    assert!(
        session.push_word(far.clone(), now).is_err(),
        "a word far in the future"
    );
    far.start = f64::NAN;
    assert!(session.push_word(far, now).is_err());
    let nan = f32::NAN.to_le_bytes();
    assert!(session.push_audio(&nan, now).is_err(), "NaN samples");
    assert!(session.end(now).is_err(), "a stream without audio");
}

#[test]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
fn an_audio_only_stream_never_waits_for_words() {
    let Some(served) = served() else { return };
    let tmp = tempfile::tempdir().expect("tempdir");
    let (wav, _) = take(tmp.path(), 10.0);
    let (samples, _) = read_wav(&wav).expect("wav");
    let bytes: Vec<u8> = samples.iter().flat_map(|x| x.to_le_bytes()).collect();
    let mut s = settings(16_000, Encoding::PcmF32le, 1, FrameFormat::None);
    s.word_wait = Duration::from_millis(300);
    s.expect_words = false;
    let mut session = Session::new(served.clone(), s).expect("session");
    let now = Instant::now();
    let out = session
        .push_audio(&bytes[..2 * 64_000], now)
        .expect("audio");
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::Step(s) if !s.words_late)),
        "steps go ahead at once: {out:?}"
    );
    assert!(session.deadline().is_none());
    let word = Word {
        text: "anyway".into(),
        start: 5.0,
        end: 5.3,
    };
    let out = session
        .push_word(word, now)
        .expect("a word is not an error");
    assert!(out.iter().any(|o| matches!(
        o,
        Output::Warning {
            code: "word_dropped",
            ..
        }
    )));
}
