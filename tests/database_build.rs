//! `build-db` on a small synthetic corpus with the default models: the pipeline's rules
//! checked on what the database file holds. Skipped when the default text encoder
//! (made by `scripts/setup.sh`) is absent.

mod skip;
use indicatif::ProgressBar;
use qpgesture::corpus::synth::{self, SynthOptions};
use qpgesture::database::{build, info, write, BuildOptions, Database, Settings};
use qpgesture::matching::matcher::NO_SENTENCE;
use qpgesture::models::set::card_path;
use qpgesture::models::{default_dir, ModelSet, Role, SessionConfig};
use qpgesture::ErrorKind;
use std::path::{Path, PathBuf};

fn models() -> Option<ModelSet> {
    let path = card_path(&default_dir(), Role::TextEncoder);
    if !path.is_file() {
        skip::skip(format_args!(
            "{} is absent (scripts/setup.sh exports the text encoder)",
            path.display()
        ));
        return None;
    }
    Some(ModelSet::load(default_dir(), &SessionConfig::default()).expect("default models"))
}

fn corpus(dir: &Path) -> PathBuf {
    let out = dir.join("corpus");
    let o = SynthOptions {
        out: out.clone(),
        minutes: 0.5,
        seed: 3,
        takes: Some(2),
        take_seconds: None,
        jobs: 1,
    };
    synth::generate(&o, &ProgressBar::hidden())
        .unwrap_or_else(|e| panic!("synth-corpus failed (is espeak-ng installed?): {e}"));
    out
}

#[test]
#[ignore = "needs the text encoder exported by scripts/setup.sh"]
fn a_synthetic_corpus_builds_into_a_consistent_database() {
    let Some(models) = models() else { return };
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = corpus(tmp.path());
    let options = BuildOptions {
        settings: Settings {
            mirror: true,
            ..Settings::default()
        },
        ..BuildOptions::default()
    };
    let contents = build(&dir, &models, &options, &ProgressBar::hidden()).expect("build");
    let path = tmp.path().join("synth.qpdb");
    write(&contents, &path).expect("write");
    let db = Database::open(&path).expect("open");
    db.check_models(&models).expect("same models");
    let h = db.header();
    let p = db.parts();

    // Takes: two originals, then their mirror images, with the same clips.
    assert_eq!(h.takes.len(), 4);
    assert_eq!(h.takes.iter().filter(|t| t.mirrored).count(), 2);
    for t in &h.takes {
        let twin = h
            .takes
            .iter()
            .find(|u| u.name == t.name && u.mirrored != t.mirrored)
            .expect("mirror twin");
        let ranges = |t: &qpgesture::database::TakeEntry| -> Vec<(usize, usize)> {
            t.clips
                .iter()
                .map(|c| (c.first_frame, c.end_frame))
                .collect()
        };
        assert_eq!(ranges(t), ranges(twin));
        for c in &t.clips {
            assert_eq!(c.end_frame - c.first_frame, 8 * c.positions);
            assert!(c.end_frame <= t.frames);
        }
    }
    // Several clips per take (the synthetic speaker pauses between sentences).
    assert!(h.counts.clips > h.takes.len(), "{} clips", h.counts.clips);
    let n = h.counts.positions;
    assert_eq!(p.codes.len(), n);
    assert_eq!(p.phase.len(), 16 * 8 * n);
    assert_eq!(p.first_frames[n - 1] as usize, 8 * (n - 1));
    // has_step: exactly the positions with 3 more of their clip after them.
    for i in 0..n {
        let full = i + 4 <= n && p.clips[i..i + 4].iter().all(|&k| k == p.clips[i]);
        assert_eq!(p.has_step[i] != 0, full, "position {i}");
    }

    // Audio: the first position's window reaches before the audio and clamps to token 0.
    let first_take = dir.join(format!("{}.wav", h.takes[0].name));
    let (samples, _) = qpgesture::corpus::read_wav(&first_take).expect("wav");
    let tokens = models.audio.quantize(&samples).expect("tokens");
    let sym = |t: usize| models.audio.symbol(&tokens[t]).expect("symbol") as u32;
    let ap = models.audio.params();
    // The default window: 16 tokens half a code apart, ±3.75 codes around the code centre; its
    // 9th is a quarter code after the centre.
    let w = h.counts.window;
    assert_eq!(w, 16);
    let clip0 = &h.takes[0].clips[0];
    let centre = (clip0.first_frame as f64 + 4.0) / 60.0;
    let time = centre + 0.25 * 8.0 / 60.0;
    let token = ((time * 16000.0 - ap.receptive_field as f64 / 2.0) / ap.hop as f64).round();
    assert_eq!(p.audio_windows[8], sym(token.max(0.0) as usize));
    if clip0.first_frame == 0 {
        assert_eq!(p.audio_windows[0], sym(0));
    }

    // Text: deduplicated, normalised, and most positions of speech have a context.
    let s = h.counts.sentences;
    assert!(s > 0 && s < n);
    let with_text = p.sentences.iter().filter(|&&x| x != NO_SENTENCE).count();
    assert!(with_text > n / 2, "{with_text} of {n} positions have words");
    for row in p.sentence_embeddings.chunks_exact(h.counts.text_dim) {
        let norm: f32 = row.iter().map(|x| x * x).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-4);
    }
    // Mirror images share their original's words, so every sentence is used at least twice.
    let mut uses = vec![0usize; s];
    for &x in p.sentences.iter().filter(|&&x| x != NO_SENTENCE) {
        uses[x as usize] += 1;
    }
    assert!(uses.iter().all(|&u| u >= 2));

    // Per frame and per code.
    assert!(p.phase.iter().all(|x| x.is_finite()));
    assert!(p.phase.iter().any(|&x| x != 0.0));
    let total: f32 = p.frequency.iter().sum();
    assert!((total - 1.0).abs() < 1e-4);
    for &c in p.codes {
        assert!(p.frequency[c as usize] > 0.0);
    }
    let vel = p.velocity_first.expect("velocity");
    assert_eq!(vel.len(), 135 * n);
    // Joint heights: the head above the first spine joint in every used code's pose.
    let (spine, head) = (0, 6);
    for (c, _) in p.frequency.iter().enumerate().filter(|(_, &f)| f > 0.0) {
        let row = &p.joint_heights[c * 15..(c + 1) * 15];
        assert!(row[head] > row[spine], "code {c}: {row:?}");
    }
    // Phase: the first frame's manifold is the encoder's over a window of the take's velocity
    // centred on it, the take's first frame replicated before it.
    let t0 = &h.takes[0];
    let (motion, _) =
        qpgesture::motion::bvh::read(&dir.join(format!("{}.bvh", t0.name))).expect("bvh");
    let at60 = qpgesture::motion::resample(&motion, 60.0);
    let map = qpgesture::motion::JointMap::resolve(&at60.skeleton);
    let feats = qpgesture::motion::features(&at60, &map).expect("features");
    let vel = qpgesture::motion::rotational_velocity(&feats, 60.0);
    let f0 = clip0.first_frame;
    let window: Vec<[f32; 135]> = (0..240)
        .map(|i| vel[(f0 + i).saturating_sub(120).min(vel.len() - 1)])
        .collect();
    let expected = models.phase.manifold(&[&window]).expect("phase");
    for (a, b) in expected[0].iter().zip(&p.phase[..16]) {
        assert!((a - b).abs() < 1e-5, "{a} vs {b}");
    }
    assert_eq!(&p.velocity_first.expect("velocity")[..135], &vel[f0][..]);

    // The matcher takes the database as it is: one step on a position's own speech.
    use qpgesture::matching::matcher::{Controls, Matcher, State, StepInput};
    let data = db.match_data().expect("match data");
    let controls = Controls::default();
    let state = State::initial(&data, &controls).expect("state");
    let q = (0..n)
        .find(|&i| p.sentences[i] != NO_SENTENCE)
        .expect("a position with words");
    let t = h.counts.text_dim;
    let sentence = p.sentences[q] as usize;
    let input = StepInput {
        audio_window: &p.audio_windows[q * w..(q + 1) * w],
        audio_features: None,
        text: Some(&p.sentence_embeddings[sentence * t..(sentence + 1) * t]),
        state: &state,
    };
    let choice = Matcher::new(&data)
        .step(&data, &input, &controls)
        .expect("step");
    assert_eq!(choice.codes, data.segment(choice.position as usize));

    let (skeleton, _) = db.skeleton().expect("skeleton");
    assert!(skeleton.joints.len() >= 15);

    let text = info::describe(&db);
    assert!(text.contains("2 original, 2 mirrored"), "{text}");
    assert!(text.contains(&h.models[0].sha256), "{text}");

    // Deterministic: the same corpus and models give the same bytes.
    let again = build(&dir, &models, &options, &ProgressBar::hidden()).expect("build");
    let path2 = tmp.path().join("again.qpdb");
    write(&again, &path2).expect("write");
    assert!(std::fs::read(&path).expect("read") == std::fs::read(&path2).expect("read"));

    // Built with one model set, refused with another, naming the model.
    let mut other = contents;
    other.header.models[2].sha256 = "0".repeat(64);
    let path3 = tmp.path().join("other.qpdb");
    write(&other, &path3).expect("write");
    let e = Database::open(&path3)
        .expect("open")
        .check_models(&models)
        .expect_err("other models");
    assert_eq!(e.kind(), ErrorKind::Mismatch);
    assert!(e.to_string().contains("vqvae_encoder"), "{e}");
}

#[test]
#[ignore = "needs the text encoder exported by scripts/setup.sh"]
fn a_folder_without_takes_is_refused() {
    let Some(models) = models() else { return };
    let tmp = tempfile::tempdir().expect("tempdir");
    let e = build(
        tmp.path(),
        &models,
        &BuildOptions::default(),
        &ProgressBar::hidden(),
    )
    .expect_err("empty corpus");
    assert_eq!(e.kind(), ErrorKind::InvalidInput);
}

#[test]
#[ignore = "needs the text encoder exported by scripts/setup.sh"]
fn the_command_line_builds_and_describes_a_database() {
    if models().is_none() {
        return;
    }
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = corpus(tmp.path());
    let out = tmp.path().join("cli.qpdb");
    let exe = env!("CARGO_BIN_EXE_qpgesture");
    let run = |args: &[&std::ffi::OsStr]| {
        std::process::Command::new(exe)
            .args(args)
            .output()
            .expect("run qpgesture")
    };
    let built = run(&[
        "build-db".as_ref(),
        "--corpus".as_ref(),
        dir.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    let stdout = String::from_utf8_lossy(&built.stdout);
    assert!(
        built.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&built.stderr)
    );
    assert!(stdout.contains("2 takes"), "{stdout}");
    let db = Database::open(&out).expect("open");
    assert!(!db.header().settings.mirror);
    assert!(db.header().takes.iter().all(|t| !t.mirrored));

    let shown = run(&["db".as_ref(), "info".as_ref(), out.as_os_str()]);
    let text = String::from_utf8_lossy(&shown.stdout);
    assert!(shown.status.success());
    assert!(text.contains("2 original, 0 mirrored"), "{text}");
    assert!(text.contains("velocity_first"), "{text}");
    assert!(text.contains("no continuous features"), "{text}");

    // A damaged file: one error line and exit code 2, no panic.
    let mut bytes = std::fs::read(&out).expect("read");
    let mid = bytes.len() / 2;
    bytes[mid] ^= 1;
    std::fs::write(&out, &bytes).expect("write");
    let bad = run(&["db".as_ref(), "info".as_ref(), out.as_os_str()]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("checksum"));
}

/// The toy models of tests/fixtures/models (always present, fast).
fn fixture_models() -> ModelSet {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/models");
    ModelSet::load(dir, &SessionConfig::default()).expect("fixture models")
}

#[test]
#[ignore = "needs the text encoder exported by scripts/setup.sh"]
fn audio_features_are_built_on_request_and_match_by_cosine() {
    use qpgesture::audio_features::{
        mel_frames, AudioFeatureSettings, AudioFeatureSpec, MelStream,
    };
    use qpgesture::matching::matcher::{
        Ablation, AudioMetric, Controls, Matcher, State, StepInput,
    };
    let models = fixture_models();
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = corpus(tmp.path());
    let options = BuildOptions {
        settings: Settings {
            mirror: true,
            audio_features: Some(AudioFeatureSettings::default()),
            ..Settings::default()
        },
        ..BuildOptions::default()
    };
    let contents = build(&dir, &models, &options, &ProgressBar::hidden()).expect("build");
    let path = tmp.path().join("features.qpdb");
    write(&contents, &path).expect("write");
    let db = Database::open(&path).expect("open");
    let h = db.header();
    let p = db.parts();
    let spec = AudioFeatureSpec::from_settings(&h.settings).expect("spec");
    let (n, d) = (h.counts.positions, h.counts.audio_feature_dim);
    assert_eq!(d, spec.dim());
    assert_eq!(d, 24 * h.counts.window);
    let features = p.audio_features.expect("the audio_features section");
    assert_eq!(features.len(), n * d);
    assert!(features.iter().all(|x| x.is_finite()));
    assert!(h.sections.iter().any(|s| s.name == "audio_features"));

    // The engine's vector from a take's audio, batch or streamed, is the stored row bit for bit;
    // a mirrored copy's rows are its original's.
    let row = |i: usize| &features[i * d..(i + 1) * d];
    let mut v = vec![0f32; d];
    for t in h.takes.iter().filter(|t| !t.mirrored) {
        let (samples, _) =
            qpgesture::corpus::read_wav(&dir.join(format!("{}.wav", t.name))).expect("wav");
        let frames = mel_frames(spec.mel(), &samples).expect("mel");
        let mut stream = MelStream::new(spec.mel()).expect("stream");
        let mut streamed = Vec::new();
        for chunk in samples.chunks(1234) {
            stream.push(chunk, &mut streamed);
        }
        assert!(streamed == frames);
        let twin = h
            .takes
            .iter()
            .find(|u| u.mirrored && u.name == t.name)
            .expect("mirror twin");
        for (clip, twin_clip) in t.clips.iter().zip(&twin.clips) {
            for i in 0..clip.positions {
                let centre = (clip.first_frame as f64 + 8.0 * i as f64 + 4.0) / 60.0;
                spec.vector(&streamed, centre, &mut v).expect("vector");
                let stored = row(clip.first_position + i);
                assert!(
                    v.iter()
                        .zip(stored)
                        .all(|(a, b)| a.to_bits() == b.to_bits()),
                    "take {} position {i}",
                    t.name
                );
                assert!(row(twin_clip.first_position + i) == stored);
            }
        }
    }
    // Standardised: the rows are not one shared profile (the cosine tells positions apart).
    let mean_row: Vec<f32> = (0..d)
        .map(|j| (0..n).map(|i| row(i)[j]).sum::<f32>() / n as f32)
        .collect();
    assert!(mean_row.iter().all(|m| m.abs() < 1.5), "{mean_row:?}");

    // The cosine ablation runs on it, and one position's own features find a segment.
    let data = db.match_data().expect("match data");
    let controls = Controls {
        ablation: Ablation {
            audio_metric: AudioMetric::Cosine,
            ..Ablation::default()
        },
        ..Controls::default()
    };
    let state = State::initial(&data, &controls).expect("state");
    let w = h.counts.window;
    let q = n / 2;
    let input = StepInput {
        audio_window: &p.audio_windows[q * w..(q + 1) * w],
        audio_features: Some(row(q)),
        text: None,
        state: &state,
    };
    let choice = Matcher::new(&data)
        .step(&data, &input, &controls)
        .expect("cosine step");
    assert_eq!(choice.codes, data.segment(choice.position as usize));

    let text = info::describe(&db);
    assert!(
        text.contains(&format!("continuous features: {d} numbers")),
        "{text}"
    );
    assert!(text.contains("audio_features"), "{text}");

    // Without the flag: no section, and the cosine ablation is refused with the matcher's error.
    let plain = build(
        &dir,
        &models,
        &BuildOptions::default(),
        &ProgressBar::hidden(),
    )
    .expect("build");
    let path = tmp.path().join("plain.qpdb");
    write(&plain, &path).expect("write");
    let db = Database::open(&path).expect("open");
    assert!(db.parts().audio_features.is_none());
    assert_eq!(db.header().counts.audio_feature_dim, 0);
    assert!(info::describe(&db).contains("no continuous features"));
    let e = AudioFeatureSpec::from_settings(&db.header().settings).expect_err("no spec");
    assert_eq!(e.kind(), ErrorKind::Mismatch);
    let data = db.match_data().expect("match data");
    let state = State::initial(&data, &controls).expect("state");
    let p = db.parts();
    let input = StepInput {
        audio_window: &p.audio_windows[..w],
        audio_features: Some(&v),
        text: None,
        state: &state,
    };
    let e = Matcher::new(&data)
        .step(&data, &input, &controls)
        .expect_err("no features");
    assert_eq!(e.kind(), ErrorKind::Mismatch);
    assert!(e.to_string().contains("audio features"), "{e}");
}

#[test]
fn the_command_line_adds_audio_features_on_request() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = corpus(tmp.path());
    let out = tmp.path().join("cli-features.qpdb");
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/models");
    let exe = env!("CARGO_BIN_EXE_qpgesture");
    let built = std::process::Command::new(exe)
        .arg("build-db")
        .arg("--corpus")
        .arg(&dir)
        .arg("--models")
        .arg(&fixtures)
        .arg("--out")
        .arg(&out)
        .arg("--audio-features")
        .output()
        .expect("run qpgesture");
    assert!(
        built.status.success(),
        "{}",
        String::from_utf8_lossy(&built.stderr)
    );
    let db = Database::open(&out).expect("open");
    let h = db.header();
    assert!(h.settings.audio_features.is_some());
    // 24 bands at each of the default window's 16 times.
    assert_eq!(h.counts.audio_feature_dim, 384);
    assert_eq!(
        db.parts().audio_features.map(<[f32]>::len),
        Some(384 * h.counts.positions)
    );
    let help = std::process::Command::new(exe)
        .args(["build-db", "--help"])
        .output()
        .expect("run qpgesture");
    let help = String::from_utf8_lossy(&help.stdout);
    assert!(help.contains("1,536 bytes per position"), "{help}");
}

#[test]
fn any_number_of_jobs_builds_the_same_database() {
    if models().is_none() {
        return;
    }
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = corpus(tmp.path());
    let config = SessionConfig {
        replicas: 3,
        ..SessionConfig::default()
    };
    let models = ModelSet::load(default_dir(), &config).expect("default models");
    let built = |jobs: usize| {
        let options = BuildOptions {
            settings: Settings {
                mirror: true,
                ..Settings::default()
            },
            jobs,
        };
        let contents = build(&dir, &models, &options, &ProgressBar::hidden()).expect("build");
        let path = tmp.path().join(format!("jobs{jobs}.qpgdb"));
        write(&contents, &path).expect("write");
        std::fs::read(&path).expect("read")
    };
    let one = built(1);
    assert!(one.len() > 1000);
    assert!(one == built(3), "3 jobs gave another database than 1");
}
