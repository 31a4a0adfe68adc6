//! One take, end to end: speech, 16 kHz audio, the rules' plan, the motion, and its four files.

use super::animate;
use super::idle::Idle;
use super::rules::{RulesFile, TakeFacts, WordsFile};
use super::schedule::{self, Kind, Limb};
use super::secondary::HeadBeats;
use super::speech::Speaker;
use super::style::Style;
use crate::corpus::resample::resample;
use crate::{Error, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

pub const SAMPLE_RATE: u32 = 16_000;
/// Peak of the triangular noise floor added to the 16 kHz audio (about −70 dBFS RMS), so that
/// pauses are not digital silence.
const NOISE_PEAK: f32 = 6e-4;

/// The file suffixes of a take, in hashing order.
pub const SUFFIXES: [&str; 4] = [".bvh", ".wav", ".json", ".rules.json"];

/// ChaCha8 streams: 0 for the style, `2i + 1` for take `i`'s speech, `2i + 2` for its motion.
pub fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

#[derive(Debug, Clone)]
pub struct TakeSpec {
    pub index: usize,
    pub name: String,
    pub seconds: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct TakeFile {
    pub file: String,
    pub sha256: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct TakeSummary {
    pub name: String,
    pub duration: f64,
    pub frames: usize,
    pub words: usize,
    pub beats: usize,
    pub keywords: usize,
    pub skipped_keywords: usize,
    pub files: Vec<TakeFile>,
}

pub fn take_name(seed: u64, index: usize) -> String {
    format!("synth_s{seed}_{index:03}")
}

pub fn generate(
    spec: &TakeSpec,
    seed: u64,
    style: &Style,
    speaker: &Speaker<'_>,
    dir: &Path,
) -> Result<TakeSummary> {
    let i = spec.index as u64;
    let mut speech_rng = rng(seed, 2 * i + 1);
    let mut motion_rng = rng(seed, 2 * i + 2);
    let speech = speaker.speak(spec.seconds, &mut speech_rng)?;
    let mut audio = resample(&speech.samples, speech.rate, SAMPLE_RATE)?;
    for s in audio.iter_mut() {
        let n: f32 = speech_rng.random::<f32>() + speech_rng.random::<f32>() - 1.0;
        *s += n * NOISE_PEAK;
    }
    let duration = audio.len() as f64 / f64::from(SAMPLE_RATE);
    let plan = schedule::schedule(&speech.words, style, duration, &mut motion_rng);
    let idle = Idle::draw(style.breath_hz, style.drift, &mut motion_rng);
    let head_busy: Vec<(f64, f64)> = plan
        .events
        .iter()
        .flat_map(|e| &e.limb_phases)
        .filter(|(limb, _)| *limb == Limb::Head)
        .map(|(_, p)| (p.start(), p.end()))
        .collect();
    let head_beats = HeadBeats::draw(&speech.words, &head_busy, style.amplitude, &mut motion_rng);
    let motion = animate::render(&plan, &idle, &head_beats, duration);

    let path = |suffix: &str| dir.join(format!("{}{suffix}", spec.name));
    crate::motion::bvh::write(&motion, &path(".bvh"))?;
    write_wav(&path(".wav"), &audio)?;
    write_json(&path(".json"), &WordsFile::new(&speech.words))?;
    let facts = TakeFacts {
        seed,
        take: &spec.name,
        sample_rate: SAMPLE_RATE,
        duration,
        style,
        words: &speech.words,
        plan: &plan,
        idle: &idle,
        head_beats: &head_beats,
    };
    write_json(&path(".rules.json"), &RulesFile::new(&facts))?;

    let files = SUFFIXES
        .iter()
        .map(|s| {
            let p = path(s);
            Ok(TakeFile {
                file: format!("{}{s}", spec.name),
                sha256: hex::encode(Sha256::digest(read(&p)?)),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let beats = plan.events.iter().filter(|e| e.kind == Kind::Beat).count();
    Ok(TakeSummary {
        name: spec.name.clone(),
        duration: (duration * 1e6).round() / 1e6,
        frames: motion.frames.len(),
        words: speech.words.len(),
        beats,
        keywords: plan.events.len() - beats,
        skipped_keywords: plan.skipped.len(),
        files,
    })
}

pub fn read(p: &PathBuf) -> Result<Vec<u8>> {
    std::fs::read(p).map_err(|e| Error::io(p, e))
}

fn write_json<T: Serialize>(p: &Path, value: &T) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value)
        .map_err(|e| Error::Internal(format!("{}: {e}", p.display())))?;
    text.push('\n');
    std::fs::write(p, text).map_err(|e| Error::io(p, e))
}

/// 16 kHz mono 16-bit PCM.
fn write_wav(p: &Path, samples: &[f32]) -> Result<()> {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: SAMPLE_RATE,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let io = |e: hound::Error| match e {
        hound::Error::IoError(e) => Error::io(p, e),
        other => Error::Internal(format!("{}: {other}", p.display())),
    };
    let mut w = hound::WavWriter::create(p, spec).map_err(io)?;
    for s in samples {
        let v = (s * 32767.0).round().clamp(-32768.0, 32767.0) as i16;
        w.write_sample(v).map_err(io)?;
    }
    w.finalize().map_err(io)
}
