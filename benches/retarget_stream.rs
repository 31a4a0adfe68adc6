//! What a target rig adds to streaming: a real stream session over the default database and
//! models (an 8 s synthetic take, its words first, then 100 ms chunks, quaternion frames), with
//! no target and with each built-in target; and the retarget of one step's 32 frames alone.
//!
//! Besides criterion's estimates it prints, per target, the retarget of a step's frames against
//! the step's compute (match + text + decode, the session's own timings, median over the
//! stream's steps) and the whole stream's time per step against no target.
//! Needs `scripts/setup.sh` (the default database, the text encoder, espeak-ng); says so and
//! does nothing without them.
//!
//! Run: `cargo bench --bench retarget_stream`.

use criterion::Criterion;
use qpgesture::corpus::synth::{self, SynthOptions};
use qpgesture::corpus::{read_wav, read_words, Word};
use qpgesture::database::default_path;
use qpgesture::engine::{self, OfflineConfig, Speech};
use qpgesture::matching::matcher::Controls;
use qpgesture::models::{default_dir, ModelSet, SessionConfig};
use qpgesture::motion::{apply_features, Pose, Quat};
use qpgesture::retarget::{builtin::BUILTIN_RIGS, Retargeter, Rig, Rigs};
use qpgesture::stream::{
    Encoding, FrameFormat, InputLimits, Output, ServedDatabase, Session, StreamSettings,
};
use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

struct Take {
    bytes: Vec<u8>,
    words: Vec<Word>,
    seconds: f64,
}

fn take(dir: &Path) -> Take {
    let out = dir.join("speech");
    synth::generate(
        &SynthOptions {
            out: out.clone(),
            minutes: 8.0 / 60.0,
            seed: 5,
            takes: Some(1),
            take_seconds: None,
            jobs: 1,
        },
        &indicatif::ProgressBar::hidden(),
    )
    .expect("a synthetic take (espeak-ng)");
    let wav = std::fs::read_dir(&out)
        .expect("dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "wav"))
        .expect("a WAV");
    let words = read_words(&wav.with_extension("TextGrid"))
        .or_else(|_| read_words(&wav.with_extension("json")))
        .expect("words");
    let (samples, info) = read_wav(&wav).expect("wav");
    let bytes = samples
        .iter()
        .flat_map(|x| ((x.clamp(-1.0, 1.0) * 32767.0).round() as i16).to_le_bytes())
        .collect();
    Take {
        bytes,
        words,
        seconds: info.duration(),
    }
}

fn settings(target: Option<Arc<Rig>>) -> StreamSettings {
    StreamSettings {
        sample_rate: 16_000,
        encoding: Encoding::PcmS16le,
        channels: 1,
        frames: FrameFormat::Quaternions,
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
        target,
    }
}

/// One whole stream; per step its compute in µs.
fn stream(served: &Arc<ServedDatabase>, target: Option<Arc<Rig>>, take: &Take) -> Vec<u64> {
    let mut session = Session::new(served.clone(), settings(target)).expect("session");
    let mut computes = Vec::new();
    let mut note = |outputs: Vec<Output>| {
        for o in outputs {
            if let Output::Step(s) = o {
                computes.push(s.timings.compute_us());
            }
        }
    };
    let now = Instant::now();
    for w in &take.words {
        note(session.push_word(w.clone(), now).expect("word"));
    }
    for chunk in take.bytes.chunks(3200) {
        note(session.push_audio(chunk, now).expect("audio"));
    }
    let end = session.end(now).expect("end");
    note(end.outputs);
    computes
}

fn median(mut v: Vec<u64>) -> u64 {
    v.sort_unstable();
    v[v.len() / 2]
}

/// 32 decoded frames of the take on the database skeleton, as the session hands them to the
/// retarget.
fn step_poses(served: &ServedDatabase, take: &Take) -> Vec<Pose> {
    let samples: Vec<f32> = take
        .bytes
        .chunks_exact(2)
        .map(|c| f32::from(i16::from_le_bytes([c[0], c[1]])) / 32767.0)
        .collect();
    let speech = Speech {
        samples,
        seconds: take.seconds,
        words: take.words.clone(),
    };
    let db = served.database();
    let g =
        engine::generate(db, &served.models, &speech, &OfflineConfig::default()).expect("generate");
    let features = engine::destandardize(db, &g.frames[64..96]).expect("features");
    apply_features(&served.skeleton, &served.map, &features, &served.base).expect("poses")
}

fn main() {
    let text = default_dir().join("text_encoder.onnx");
    if !default_path().is_file() || !text.is_file() {
        println!(
            "skipped: the default database or text encoder is absent (made by scripts/setup.sh)"
        );
        return;
    }
    let models = ModelSet::load(default_dir(), &SessionConfig::default()).expect("models");
    let served =
        Arc::new(ServedDatabase::load("default", &default_path(), models).expect("database"));
    let dir = tempfile::tempdir().expect("tempdir");
    let take = take(dir.path());
    let rigs = Rigs::builtin().expect("rigs");
    let mut targets: Vec<(String, Option<Arc<Rig>>)> = vec![("database".into(), None)];
    for name in BUILTIN_RIGS {
        targets.push((name.to_string(), rigs.get(name).expect("rig")));
    }
    let poses = step_poses(&served, &take);

    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(6))
        .configure_from_args();
    for (name, rig) in &targets {
        c.bench_function(&format!("stream 8 s, target {name}"), |b| {
            b.iter(|| black_box(stream(&served, rig.clone(), &take)))
        });
    }
    for (name, rig) in targets.iter().skip(1) {
        let rig = rig.clone().expect("a rig");
        let mut r = Retargeter::new(&served.skeleton, &served.map, rig.clone()).expect("plan");
        let mut out = vec![Quat::IDENTITY; rig.skeleton.joints.len()];
        c.bench_function(&format!("retarget 32 frames, target {name}"), |b| {
            b.iter(|| {
                for p in &poses {
                    black_box(r.retarget(black_box(p), &mut out).expect("retarget"));
                }
            })
        });
    }
    c.final_summary();
    report(&served, &targets, &take, &poses);
}

/// Interleaved runs of every variant, so that a busy machine weighs on each alike.
fn report(
    served: &Arc<ServedDatabase>,
    targets: &[(String, Option<Arc<Rig>>)],
    take: &Take,
    poses: &[Pose],
) {
    const RUNS: usize = 15;
    let mut wall = vec![Vec::new(); targets.len()];
    let mut step_compute = Vec::new();
    for _ in 0..RUNS {
        for (k, (_, rig)) in targets.iter().enumerate() {
            let started = Instant::now();
            let computes = stream(served, rig.clone(), take);
            let per_step = started.elapsed().as_micros() as u64 / computes.len().max(1) as u64;
            wall[k].push(per_step);
            if k == 0 {
                step_compute.extend(computes);
            }
        }
    }
    let step = median(step_compute);
    let base = median(wall[0].clone());
    println!("\nper step (median of {RUNS} interleaved streams of the 8 s take; step compute without a target: {step} µs)");
    println!(
        "target    stream/step   vs database   retarget of 32 frames   share of the step's compute"
    );
    for (k, (name, rig)) in targets.iter().enumerate() {
        let per = median(wall[k].clone());
        let change = 100.0 * (per as f64 / base as f64 - 1.0);
        let retarget = match rig {
            None => "-".to_string(),
            Some(rig) => {
                let mut r =
                    Retargeter::new(&served.skeleton, &served.map, rig.clone()).expect("plan");
                let mut out = vec![Quat::IDENTITY; rig.skeleton.joints.len()];
                let mut times = Vec::new();
                for _ in 0..200 {
                    let started = Instant::now();
                    for p in poses {
                        black_box(r.retarget(p, &mut out).expect("retarget"));
                    }
                    times.push(started.elapsed().as_nanos() as u64);
                }
                let ns = median(times);
                format!(
                    "{:>8.1} µs            {:>5.2} %",
                    ns as f64 / 1000.0,
                    100.0 * ns as f64 / 1000.0 / step as f64
                )
            }
        };
        println!("{name:<9} {per:>8} µs   {change:>+8.1} %   {retarget}");
    }
}
