//! Offline generation: the step engine over the embedded default database
//! with the default models. Skipped with a note when setup has not made them
//! (`scripts/setup.sh` builds `models/default/synthetic.qpgdb` and exports the text encoder).

mod real_data;
mod skip;
mod speech_common;

use qpgesture::corpus::read_wav;
use qpgesture::database::{default_path, Database};
use qpgesture::engine::{self, frames_for, Generation, OfflineConfig, Speech};
use qpgesture::matching::matcher::{Ablation, Controls, Modality};
use qpgesture::models::{default_dir, ModelSet, SessionConfig};
use qpgesture::motion::{bvh, Motion, Quat};
use std::path::{Path, PathBuf};
use std::process::Command;

struct Defaults {
    db: Database,
    models: ModelSet,
}

fn defaults() -> Option<Defaults> {
    if !speech_common::defaults_present() {
        return None;
    }
    Some(Defaults {
        db: Database::open(default_path()).expect("default database"),
        models: ModelSet::load(default_dir(), &SessionConfig::default()).expect("default models"),
    })
}

/// A synthetic take as speech, and its WAV.
fn synthetic_speech(dir: &Path, seed: u64, seconds: f64) -> (Speech, PathBuf) {
    let (wav, words) = speech_common::synthetic_take(dir, seed, seconds);
    let (samples, info) = read_wav(&wav).expect("wav");
    (
        Speech {
            samples,
            seconds: info.duration(),
            words,
        },
        wav,
    )
}

fn run(d: &Defaults, speech: &Speech, config: &OfflineConfig) -> Generation {
    engine::generate(&d.db, &d.models, speech, config).expect("generate")
}

fn codes(g: &Generation) -> Vec<[u32; 4]> {
    g.steps.iter().map(|s| s.choice.codes).collect()
}

#[test]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
fn pieces_give_what_the_whole_gives_and_a_seed_gives_the_same_codes() {
    let Some(d) = defaults() else { return };
    let tmp = tempfile::tempdir().expect("tempdir");
    let (speech, _) = synthetic_speech(tmp.path(), 5, 20.0);
    let whole = run(&d, &speech, &OfflineConfig::default());
    assert_eq!(whole.frames.len() as u64, frames_for(speech.seconds));
    assert_eq!(
        whole.steps.len() as u64,
        frames_for(speech.seconds).div_ceil(32)
    );
    for chunk in [160, 1601, 16_000, 47_999] {
        let pieces = run(
            &d,
            &speech,
            &OfflineConfig {
                chunk_samples: Some(chunk),
                ..OfflineConfig::default()
            },
        );
        assert_eq!(codes(&pieces), codes(&whole), "chunks of {chunk} samples");
        assert_eq!(pieces.frames, whole.frames, "chunks of {chunk} samples");
    }
    let again = run(&d, &speech, &OfflineConfig::default());
    assert_eq!(codes(&again), codes(&whole));
    let other_seed = run(
        &d,
        &speech,
        &OfflineConfig {
            controls: Controls {
                seed: 1,
                ..Controls::default()
            },
            ..OfflineConfig::default()
        },
    );
    assert_ne!(codes(&other_seed), codes(&whole));
}

#[test]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
fn different_speech_gives_different_motion() {
    let Some(d) = defaults() else { return };
    let tmp = tempfile::tempdir().expect("tempdir");
    let (a, _) = synthetic_speech(tmp.path(), 5, 20.0);
    let (b, _) = synthetic_speech(tmp.path(), 6, 20.0);
    let (ga, gb) = (
        run(&d, &a, &OfflineConfig::default()),
        run(&d, &b, &OfflineConfig::default()),
    );
    let n = ga.steps.len().min(gb.steps.len());
    let same = (0..n)
        .filter(|&i| ga.steps[i].choice.codes == gb.steps[i].choice.codes)
        .count();
    assert!(same * 4 < n, "{same} of {n} steps have the same codes");
}

#[test]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
fn each_ablation_chooses_only_from_the_modalities_it_keeps() {
    let Some(d) = defaults() else { return };
    let tmp = tempfile::tempdir().expect("tempdir");
    let (speech, _) = synthetic_speech(tmp.path(), 5, 20.0);
    let with = |ablation: Ablation| {
        run(
            &d,
            &speech,
            &OfflineConfig {
                controls: Controls {
                    ablation,
                    ..Controls::default()
                },
                ..OfflineConfig::default()
            },
        )
    };
    let winners = |g: &Generation| g.steps.iter().map(|s| s.choice.winner).collect::<Vec<_>>();
    use Modality::*;
    let full = winners(&with(Ablation::default()));
    assert!(full.contains(&Audio) && full.contains(&Text), "{full:?}");
    let no_text = winners(&with(Ablation {
        text: false,
        ..Ablation::default()
    }));
    assert!(
        no_text.iter().all(|w| matches!(w, Audio | AudioSecond)),
        "{no_text:?}"
    );
    let no_audio = winners(&with(Ablation {
        audio: false,
        ..Ablation::default()
    }));
    assert!(
        no_audio
            .iter()
            .all(|w| matches!(w, Text | TextSecond | Pose | PoseSecond)),
        "{no_audio:?}"
    );
    let no_phase = with(Ablation {
        phase: false,
        ..Ablation::default()
    });
    assert!(no_phase
        .steps
        .iter()
        .all(|s| s.choice.first.phase_distance.is_none()
            && s.choice.first.velocity_distance.is_some()));
    let mismatched = winners(&with(Ablation {
        mismatched: true,
        ..Ablation::default()
    }));
    assert!(mismatched.iter().all(|w| *w == Random));
}

/// Per frame, the angle (degrees) each arm joint turned since the previous frame.
fn arm_steps(motion: &Motion) -> Vec<f64> {
    let joints: Vec<usize> = ["LeftArm", "RightArm", "LeftForeArm", "RightForeArm"]
        .iter()
        .filter_map(|n| motion.skeleton.find(n))
        .collect();
    assert_eq!(joints.len(), 4, "arm joints of the database skeleton");
    motion
        .frames
        .windows(2)
        .map(|w| {
            joints
                .iter()
                .map(|&j| w[0].rotations[j].angle_between(w[1].rotations[j]))
                .fold(0.0, f64::max)
        })
        .collect()
}

/// Decoded chunk by chunk, each fading in from the previous decode: measured 1.12° a frame at the
/// joins against 1.01° inside with the 512-code default VQ-VAE; without the cross-fade 1.28°.
#[test]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
fn joins_between_steps_are_as_smooth_as_the_steps_inside() {
    let Some(d) = defaults() else { return };
    let tmp = tempfile::tempdir().expect("tempdir");
    let (speech, _) = synthetic_speech(tmp.path(), 5, 30.0);
    let g = run(&d, &speech, &OfflineConfig::default());
    let motion = engine::motion_of(&d.db, &g.frames).expect("motion");
    let steps = arm_steps(&motion);
    // steps[i] is the turn from frame i to i + 1; a join is from frame 32k − 1 to 32k.
    let (mut join, mut inside) = (Vec::new(), Vec::new());
    for (i, &s) in steps.iter().enumerate() {
        if (i + 1) % 32 == 0 {
            join.push(s)
        } else {
            inside.push(s)
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (j, n) = (mean(&join), mean(&inside));
    assert!(n > 0.05, "the arms barely move: {n:.3}° per frame");
    assert!(
        j < 1.2 * n,
        "joins turn {j:.3}° per frame against {n:.3}° inside steps"
    );
}

/// Per frame, the largest distance any of the 15 joints moved since the previous frame (the
/// skeleton's units, centimetres here), in the root's frame.
fn frame_steps(motion: &Motion) -> Vec<f64> {
    let p = qpgesture::eval::positions(motion, motion.fps).expect("positions");
    p.positions
        .windows(2)
        .map(|w| {
            w[0].iter()
                .zip(&w[1])
                .map(|(a, b)| {
                    let d: f64 = (0..3).map(|i| (a[i] - b[i]).powi(2)).sum();
                    d.sqrt()
                })
                .fold(0.0, f64::max)
        })
        .collect()
}

/// The first frame continues into the motion: its step to frame 1 is no larger than the
/// motion's own 99th-percentile frame step, for several seeds (each starts from another code).
/// Decoded without codes before the first one, frame 0 was the decoder's edge and popped (seed
/// 0: 3.67 cm, then 1.47 and 0.22, against a 99th percentile of 3.61); decoded after copies of
/// the first code it moves 0.62, then 0.57 and 0.53 (seeds 1–3: 1.1–1.7 cm against 2.7–2.9).
#[test]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
fn the_first_frame_does_not_pop() {
    let Some(d) = defaults() else { return };
    let tmp = tempfile::tempdir().expect("tempdir");
    let (speech, _) = synthetic_speech(tmp.path(), 6, 20.0);
    for seed in 0..4 {
        let config = OfflineConfig {
            controls: Controls {
                seed,
                ..Controls::default()
            },
            ..OfflineConfig::default()
        };
        let g = run(&d, &speech, &config);
        let motion = engine::motion_of(&d.db, &g.frames).expect("motion");
        let steps = frame_steps(&motion);
        let mut sorted = steps.clone();
        sorted.sort_by(f64::total_cmp);
        let p99 = sorted[(0.99 * (sorted.len() - 1) as f64).round() as usize];
        assert!(
            p99 > 0.1,
            "seed {seed}: the joints barely move ({p99:.3} a frame)"
        );
        assert!(
            steps[0] <= p99,
            "seed {seed}: frame 0 to 1 moves {:.2}, the motion's 99th percentile is {p99:.2} (next steps {:.2}, {:.2})",
            steps[0],
            steps[1],
            steps[2]
        );
    }
}

fn qpgesture() -> Command {
    Command::new(env!("CARGO_BIN_EXE_qpgesture"))
}

#[test]
#[ignore = "needs the licensed takes in ../shared/data and the default models made by scripts/setup.sh"]
fn generate_on_the_beat_take_writes_a_60_fps_bvh_covering_the_audio_whose_arms_move() {
    let Some(_d) = defaults() else { return };
    let Some(data) = real_data::shared_data() else {
        return;
    };
    let tmp = tempfile::tempdir().expect("tempdir");
    let (out, codes) = (tmp.path().join("out.bvh"), tmp.path().join("codes.json"));
    let take = data.join("beat/2_scott_0_1_1");
    let status = qpgesture()
        .arg("generate")
        .arg("--audio")
        .arg(take.with_extension("wav"))
        .arg("--words")
        .arg(take.with_extension("TextGrid"))
        .arg("--out")
        .arg(&out)
        .arg("--codes")
        .arg(&codes)
        .status()
        .expect("run qpgesture");
    assert!(status.success());
    let (motion, _) = bvh::read(&out).expect("the BVH reads back");
    assert!((motion.fps - 60.0).abs() < 1e-9);
    let seconds = motion.frames.len() as f64 / 60.0;
    assert!((seconds - 64.1).abs() <= 1.5 / 60.0, "{seconds} s");
    let steps = arm_steps(&motion);
    let travel: f64 = steps.iter().sum();
    assert!(travel > 360.0, "the arms turned only {travel:.0}° in all");
    // Not one frozen pose: the arm angle away from the first frame varies.
    let j = motion.skeleton.find("RightArm").expect("RightArm");
    let first: Quat = motion.frames[0].rotations[j];
    let far = motion
        .frames
        .iter()
        .map(|f| first.angle_between(f.rotations[j]))
        .fold(0.0, f64::max);
    assert!(
        far > 10.0,
        "the right arm strays at most {far:.1}° from its first pose"
    );

    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&codes).expect("codes")).expect("codes JSON");
    let steps = json["steps"].as_array().expect("steps");
    assert_eq!(steps.len(), motion.frames.len().div_ceil(32));
    for s in steps {
        assert_eq!(s["codes"].as_array().map(Vec::len), Some(4));
        assert!(s["winner"].is_string());
        assert!(!s["candidates"].as_array().expect("candidates").is_empty());
    }
    assert!(
        steps.iter().any(|s| s["winner"] == "text"),
        "no step won by text"
    );
}

#[test]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
fn generate_refuses_bad_input_with_a_clear_message() {
    let Some(_d) = defaults() else { return };
    let tmp = tempfile::tempdir().expect("tempdir");
    let (_, wav) = synthetic_speech(tmp.path(), 5, 10.0);
    let out = tmp.path().join("out.bvh");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "--audio".into(),
                tmp.path().join("none.wav").display().to_string(),
            ],
            "none.wav",
        ),
        (
            vec![
                "--audio".into(),
                wav.display().to_string(),
                "--db".into(),
                tmp.path().join("none.qpgdb").display().to_string(),
            ],
            "no such database",
        ),
        (
            vec![
                "--audio".into(),
                wav.display().to_string(),
                "--height".into(),
                "Nose>1".into(),
            ],
            "does not have",
        ),
        (
            vec![
                "--audio".into(),
                wav.display().to_string(),
                "--allow".into(),
                "99999".into(),
            ],
            "99999",
        ),
    ];
    for (args, needle) in cases {
        let o = qpgesture()
            .arg("generate")
            .args(&args)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("run qpgesture");
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
    assert!(!out.exists());
}

#[test]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
fn the_cosine_ablation_matches_continuous_features_and_pieces_still_give_the_whole() {
    let Some(d) = defaults() else { return };
    assert!(
        d.db.header().settings.audio_features.is_some(),
        "the default database is built with --audio-features (scripts/setup.sh)"
    );
    let tmp = tempfile::tempdir().expect("tempdir");
    let (speech, _) = synthetic_speech(tmp.path(), 5, 20.0);
    let cosine = |chunk: Option<usize>| OfflineConfig {
        controls: Controls {
            ablation: Ablation {
                audio_metric: qpgesture::matching::matcher::AudioMetric::Cosine,
                ..Ablation::default()
            },
            ..Controls::default()
        },
        chunk_samples: chunk,
        ..OfflineConfig::default()
    };
    let whole = run(&d, &speech, &cosine(None));
    assert!(whole
        .steps
        .iter()
        .all(|s| s.planned.audio_features.as_ref().map(Vec::len)
            == Some(d.db.header().counts.audio_feature_dim)));
    for chunk in [1601, 16_000] {
        assert_eq!(
            codes(&run(&d, &speech, &cosine(Some(chunk)))),
            codes(&whole)
        );
    }
    assert_ne!(
        codes(&whole),
        codes(&run(&d, &speech, &OfflineConfig::default()))
    );
}
