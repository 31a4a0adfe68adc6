//! The speech metrics end to end on a small synthetic take (one minute, seed 7): the natural
//! motion's own arm speed must find the rule beats far above the time-shuffled control, and a
//! motion shifted against its speech must lose that.
//!
//! Needs espeak-ng (the synthetic speaker's voice); skips with a message without it.

mod skip;
use indicatif::ProgressBar;
use qpgesture::corpus::synth::{self, SynthOptions};
use qpgesture::eval::speech::{self, SpeechInputs};
use qpgesture::eval::{gesture_speed, read_positions};
use qpgesture::motion::bvh;
use qpgesture::ErrorKind;
use std::path::Path;

/// A synthetic corpus in `dir` (its take names), or `None` (with a message) without espeak-ng.
fn corpus(dir: &Path, seed: u64, minutes: f64, takes: usize) -> Option<Vec<String>> {
    let options = SynthOptions {
        out: dir.to_path_buf(),
        minutes,
        seed,
        takes: Some(takes),
        take_seconds: None,
        jobs: 2,
    };
    match synth::generate(&options, &ProgressBar::hidden()) {
        Ok(manifest) => Some(manifest.takes.iter().map(|t| t.name.clone()).collect()),
        Err(e) if e.kind() == ErrorKind::Unavailable => {
            skip::skip(format_args!("the synthetic speaker needs espeak-ng ({e})"));
            None
        }
        Err(e) => panic!("synth-corpus failed: {e}"),
    }
}

/// The arm speed `qpgesture eval` uses, at the BVH's own rate.
fn arm_speed(path: &Path, fps: f64) -> Vec<f64> {
    gesture_speed(&read_positions(path, fps).expect("eval positions"))
}

#[test]
#[ignore = "needs espeak-ng (scripts/setup.sh installs it)"]
fn natural_synthetic_motion_scores_above_its_shuffled_control() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path().join("corpus");
    let Some(names) = corpus(&dir, 7, 1.0, 1) else {
        return;
    };
    let name = &names[0];
    let bvh_path = dir.join(format!("{name}.bvh"));
    let (motion, _) = bvh::read(&bvh_path).expect("bvh");
    let speed = arm_speed(&bvh_path, motion.fps);
    let rules = dir.join(format!("{name}.rules.json"));
    let wav = dir.join(format!("{name}.wav"));
    let inputs = SpeechInputs {
        speed: &speed,
        fps: motion.fps,
        audio: Some(&wav),
        rules: Some(&rules),
        codes: None,
        database: None,
        corpus: None,
    };
    let report = speech::evaluate(&inputs).expect("speech metrics");
    eprint!("{}", report.describe());
    let a = report.audio_appropriateness.as_ref().expect("audio part");
    assert!(a.beats >= 10, "{} rule beats", a.beats);
    assert!(
        a.share >= 0.8 && a.share >= a.control_share + 0.3,
        "natural motion: {} against control {}",
        a.share,
        a.control_share
    );

    // The same motion 0.8 s late against its speech (circularly): the beats' peaks move away.
    let shift = (0.8 * motion.fps) as usize;
    let mut late = speed.clone();
    late.rotate_right(shift);
    let shifted = speech::evaluate(&SpeechInputs {
        speed: &late,
        ..inputs
    })
    .expect("speech metrics");
    let s = shifted.audio_appropriateness.expect("audio part");
    eprintln!(
        "shifted by 0.8 s: {:.3} (control {:.3})",
        s.share, s.control_share
    );
    assert!(s.share < a.share - 0.3, "{} vs {}", s.share, a.share);

    // Beat alignment runs on the real speech: onsets near the word count, scores in (0, 1].
    let b = report.beat_alignment.as_ref().expect("beat alignment");
    assert!(b.onsets >= 20 && b.motion_beats >= 10, "{b:?}");
    for score in [b.bailando, b.beat, b.bailando_motion_side] {
        assert!(score > 0.0 && score <= 1.0, "{b:?}");
    }
    // BEAT's wider σ can only score higher than Bailando's on the same beats.
    assert!(b.beat >= b.bailando);
    let json = serde_json::to_value(&report).expect("report serialises");
    assert!(json["text_appropriateness"].is_null());

    // Through `qpgesture eval`: the same figures, per file and pooled, for both sides.
    let out = tmp.path().join("eval.json");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_qpgesture"))
        .arg("eval")
        .arg("--natural")
        .arg(&bvh_path)
        .arg("--generated")
        .arg(&bvh_path)
        .arg("--audio")
        .arg(&wav)
        .arg("--rules")
        .arg(&rules)
        .arg("--json")
        .arg(&out)
        .status()
        .expect("qpgesture runs");
    assert!(status.success(), "eval failed: {status}");
    let text = std::fs::read_to_string(&out).expect("eval JSON");
    let json: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    for side in ["generated", "natural"] {
        let pooled = &json["speech"][side]["pooled"]["audio_appropriateness"];
        assert_eq!(
            pooled["hits"].as_u64(),
            Some(a.hits as u64),
            "{side}: {pooled}"
        );
        assert_eq!(pooled["beats"].as_u64(), Some(a.beats as u64), "{side}");
        let above = pooled["above_control"].as_f64().expect("above_control");
        assert!(
            (above - (a.share - a.control_share)).abs() < 1e-9,
            "{side}: {above}"
        );
    }

    // One audio file for two generated files is refused.
    let refused = std::process::Command::new(env!("CARGO_BIN_EXE_qpgesture"))
        .arg("eval")
        .arg("--natural")
        .arg(&bvh_path)
        .arg("--generated")
        .arg(&bvh_path)
        .arg(&bvh_path)
        .arg("--audio")
        .arg(&wav)
        .output()
        .expect("qpgesture runs");
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("one per generated file"));
}

/// Runs `qpgesture generate` on the default database; the generated motion's arm speed.
fn generate(audio: &Path, words: &Path, out: &Path, codes: &Path, extra: &[&str]) -> Vec<f64> {
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_qpgesture"))
        .arg("generate")
        .arg("--audio")
        .arg(audio)
        .arg("--words")
        .arg(words)
        .arg("--out")
        .arg(out)
        .arg("--codes")
        .arg(codes)
        .args(extra)
        .status()
        .expect("qpgesture runs");
    assert!(status.success(), "generate failed: {status}");
    let (motion, _) = bvh::read(out).expect("generated bvh");
    arm_speed(out, motion.fps)
}

/// Text and audio appropriateness of the full system against the mismatched baseline, on the
/// default database (the synthetic speaker, seed 1, 24 one-minute takes, as `scripts/setup.sh`
/// builds it) with a held-out speech (seed 7). Slow (a 24-minute corpus is regenerated for its
/// rules files): `cargo test --release --test eval_speech -- --ignored --nocapture`.
#[test]
#[ignore = "regenerates the default database's 24-minute source corpus (about 20 s)"]
fn appropriateness_of_full_and_mismatched_on_the_default_database() {
    let db = qpgesture::database::default_path();
    if !db.exists() {
        skip::skip(format_args!("no default database at {}", db.display()));
        return;
    }
    let tmp = tempfile::tempdir().expect("temp dir");
    let sources = tmp.path().join("sources");
    let speech_dir = tmp.path().join("speech");
    if corpus(&sources, 1, 24.0, 24).is_none() {
        return;
    }
    let Some(names) = corpus(&speech_dir, 7, 1.0, 1) else {
        return;
    };
    let name = &names[0];
    let wav = speech_dir.join(format!("{name}.wav"));
    let words = speech_dir.join(format!("{name}.json"));
    let rules = speech_dir.join(format!("{name}.rules.json"));
    let mut reports = Vec::new();
    for (label, extra) in [("full", vec![]), ("mismatched", vec!["--mismatched"])] {
        let out = tmp.path().join(format!("{label}.bvh"));
        let codes = tmp.path().join(format!("{label}.codes.json"));
        let speed = generate(&wav, &words, &out, &codes, &extra);
        let report = speech::evaluate(&SpeechInputs {
            speed: &speed,
            fps: 60.0,
            audio: None,
            rules: Some(&rules),
            codes: Some(&codes),
            database: Some(&db),
            corpus: Some(&sources),
        })
        .expect("speech metrics");
        eprintln!("{label}:\n{}", report.describe());
        reports.push(report);
    }
    let text = |i: usize| reports[i].text_appropriateness.clone().expect("text part");
    let (full, mismatched) = (text(0), text(1));
    // The same speech's keywords and database: the same events and chance level.
    assert!(full.keywords >= 10, "{full:?}");
    assert_eq!(
        (full.keywords, full.chance_share),
        (mismatched.keywords, mismatched.chance_share)
    );
    // Measured (seed 7 against the default database): full 3 of 20, mismatched 1 of 20, chance
    // 0.043. The step that text matching picks starts up to 0.4 s (3 codes) from its word, so
    // the segment it plays can end before its source gesture's stroke; this records the
    // ordering, not a margin.
    assert!(
        full.gesture_share >= mismatched.gesture_share,
        "text: full {} vs mismatched {}",
        full.gesture_share,
        mismatched.gesture_share
    );
}
