//! Shared by the `synth_*` integration tests: small corpora generated once per test binary, and
//! readers for what they hold.
#![allow(dead_code)]

use indicatif::ProgressBar;
use qpgesture::corpus::synth::{self, Manifest, SynthOptions};
use qpgesture::motion::{Motion, Quat};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

pub struct Corpus {
    pub dir: PathBuf,
    pub manifest: Manifest,
    _tmp: tempfile::TempDir,
}

pub fn options(dir: &Path, seed: u64, minutes: f64, takes: usize, jobs: usize) -> SynthOptions {
    SynthOptions {
        out: dir.to_path_buf(),
        minutes,
        seed,
        takes: Some(takes),
        take_seconds: None,
        jobs,
    }
}

pub fn generate(seed: u64, minutes: f64, takes: usize, jobs: usize) -> Corpus {
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path().join("corpus");
    let manifest = synth::generate(
        &options(&dir, seed, minutes, takes, jobs),
        &ProgressBar::hidden(),
    )
    .unwrap_or_else(|e| panic!("synth-corpus failed (is espeak-ng installed?): {e}"));
    Corpus {
        dir,
        manifest,
        _tmp: tmp,
    }
}

/// Seed 3: a right-handed speaker, two takes of 12 s.
pub fn right_handed() -> &'static Corpus {
    static C: OnceLock<Corpus> = OnceLock::new();
    C.get_or_init(|| generate(3, 0.4, 2, 2))
}

/// Seed 2: a left-handed speaker, one take of 12 s.
pub fn left_handed() -> &'static Corpus {
    static C: OnceLock<Corpus> = OnceLock::new();
    C.get_or_init(|| generate(2, 0.2, 1, 1))
}

pub fn both() -> [&'static Corpus; 2] {
    [right_handed(), left_handed()]
}

pub struct Take {
    pub name: String,
    pub words: Vec<(String, f64, f64)>,
    pub rules: Value,
    pub audio: Vec<f32>,
    pub rate: u32,
    pub motion: Motion,
}

pub fn takes(c: &Corpus) -> Vec<Take> {
    c.manifest
        .takes
        .iter()
        .map(|t| read_take(&c.dir, &t.name))
        .collect()
}

pub fn read_json(p: &Path) -> Value {
    let text = std::fs::read_to_string(p).expect("read json");
    serde_json::from_str(&text).expect("parse json")
}

pub fn read_take(dir: &Path, name: &str) -> Take {
    let words = read_json(&dir.join(format!("{name}.json")))["words"]
        .as_array()
        .expect("words array")
        .iter()
        .map(|w| {
            (
                w["text"].as_str().expect("text").to_string(),
                w["start"].as_f64().expect("start"),
                w["end"].as_f64().expect("end"),
            )
        })
        .collect();
    let rules = read_json(&dir.join(format!("{name}.rules.json")));
    let mut wav = hound::WavReader::open(dir.join(format!("{name}.wav"))).expect("wav");
    let spec = wav.spec();
    assert_eq!(
        (spec.channels, spec.bits_per_sample, spec.sample_rate),
        (1, 16, 16000)
    );
    let audio = wav
        .samples::<i16>()
        .map(|s| f32::from(s.expect("sample")) / 32768.0)
        .collect();
    let (motion, warnings) =
        qpgesture::motion::bvh::read(&dir.join(format!("{name}.bvh"))).expect("bvh reads");
    assert!(warnings.is_empty(), "{warnings:?}");
    Take {
        name: name.to_string(),
        words,
        rules,
        audio,
        rate: spec.sample_rate,
        motion,
    }
}

/// World rotations of every joint, per frame.
pub fn world_rotations(m: &Motion) -> Vec<Vec<Quat>> {
    m.frames
        .iter()
        .map(|f| {
            let mut w: Vec<Quat> = Vec::with_capacity(f.rotations.len());
            for (i, j) in m.skeleton.joints.iter().enumerate() {
                let q = match j.parent {
                    Some(p) => w[p] * f.rotations[i],
                    None => f.rotations[i],
                };
                w.push(q);
            }
            w
        })
        .collect()
}

/// World position (cm) of joint `j`'s end site (or of the joint itself without one), per frame.
pub fn end_positions(m: &Motion, world: &[Vec<Quat>], j: usize) -> Vec<[f64; 3]> {
    let tip = m.skeleton.joints[j].end_site.unwrap_or([0.0; 3]);
    joint_positions(m, world, j)
        .into_iter()
        .zip(world)
        .map(|(p, w)| {
            let d = w[j].rotate(tip);
            [p[0] + d[0], p[1] + d[1], p[2] + d[2]]
        })
        .collect()
}

/// World position (cm) of joint `j` itself, per frame.
pub fn joint_positions(m: &Motion, world: &[Vec<Quat>], j: usize) -> Vec<[f64; 3]> {
    let chain: Vec<usize> = {
        let mut c = vec![j];
        while let Some(p) = m.skeleton.joints[*c.last().expect("chain")].parent {
            c.push(p);
        }
        c.reverse();
        c
    };
    m.frames
        .iter()
        .zip(world)
        .map(|(f, w)| {
            let mut pos = [0.0; 3];
            for (n, &k) in chain.iter().enumerate() {
                let off = f.translations[k];
                let r = if n == 0 {
                    Quat::IDENTITY
                } else {
                    w[chain[n - 1]]
                };
                let d = r.rotate(off);
                pos = [pos[0] + d[0], pos[1] + d[1], pos[2] + d[2]];
            }
            pos
        })
        .collect()
}

pub fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

/// Frame RMS over `hop`-sample frames.
pub fn envelope(audio: &[f32], hop: usize) -> Vec<f32> {
    audio
        .chunks(hop)
        .map(|c| (c.iter().map(|v| v * v).sum::<f32>() / c.len() as f32).sqrt())
        .collect()
}

/// RMS of `window`-sample frames every `hop` samples.
pub fn sliding_rms(audio: &[f32], window: usize, hop: usize) -> Vec<f32> {
    (0..audio.len().saturating_sub(window) / hop)
        .map(|k| {
            let c = &audio[k * hop..k * hop + window];
            (c.iter().map(|v| v * v).sum::<f32>() / window as f32).sqrt()
        })
        .collect()
}

pub fn events(t: &Take) -> Vec<Value> {
    t.rules["events"].as_array().expect("events").clone()
}

pub fn span(v: &Value) -> (f64, f64) {
    (
        v[0].as_f64().expect("span start"),
        v[1].as_f64().expect("span end"),
    )
}

/// Liveliness of a take: `qpgesture eval`'s measures (positions at 15 fps; frame steps at the
/// file's own rate).
pub fn liveliness(m: &Motion) -> Liveliness {
    use qpgesture::eval::{liveliness, positions};
    let at_fps = positions(m, liveliness::FPS).expect("eval positions");
    let at_source = positions(m, m.fps).expect("eval positions");
    liveliness::liveliness(&at_fps, &at_source).expect("at least two frames")
}

pub use qpgesture::eval::liveliness::Liveliness;
