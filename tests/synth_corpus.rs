//! `synth-corpus` as a whole: determinism, the manifest, the files' formats, the command line.

mod synth_common;

use qpgesture::corpus::synth::{self, MANIFEST};
use sha2::{Digest, Sha256};
use std::path::Path;
use std::process::Command;
use synth_common::*;

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .expect("read dir")
        .map(|e| {
            let p = e.expect("entry").path();
            let name = p.file_name().expect("name").to_string_lossy().into_owned();
            (name, std::fs::read(&p).expect("read"))
        })
        .collect();
    out.sort();
    out
}

/// Same seed: byte-identical files, whatever the number of worker threads. Another seed:
/// different speech and motion.
#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let a = right_handed();
    let again = generate(3, 0.4, 2, 1);
    let (fa, fb) = (files(&a.dir), files(&again.dir));
    assert_eq!(fa.len(), 9, "8 take files and the manifest");
    assert_eq!(
        fa.iter().map(|f| &f.0).collect::<Vec<_>>(),
        fb.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((name, x), (_, y)) in fa.iter().zip(&fb) {
        assert!(x == y, "{name} differs between two runs with the same seed");
    }
    let b = left_handed();
    for suffix in [".bvh", ".wav", ".json"] {
        let x = std::fs::read(a.dir.join(format!("synth_s3_000{suffix}"))).expect("read");
        let y = std::fs::read(b.dir.join(format!("synth_s2_000{suffix}"))).expect("read");
        assert_ne!(x, y, "{suffix} equal for seeds 3 and 2");
    }
    assert_ne!(a.manifest.style, b.manifest.style);
}

/// `corpus.json` lists the takes with their files' hashes, the hash over all of them, and a
/// duration within one take of the minutes asked for.
#[test]
fn manifest_hashes_and_minutes() {
    for c in both() {
        let m = synth_common::read_json(&c.dir.join(MANIFEST));
        assert_eq!(m["format"], "qpgesture-synth/1");
        assert_eq!(m["seed"].as_u64(), Some(c.manifest.seed));
        let mut all = Sha256::new();
        let takes = m["takes"].as_array().expect("takes");
        for t in takes {
            for f in t["files"].as_array().expect("files") {
                let bytes =
                    std::fs::read(c.dir.join(f["file"].as_str().expect("file"))).expect("read");
                assert_eq!(f["sha256"], hex::encode(Sha256::digest(&bytes)));
                all.update(&bytes);
            }
        }
        assert_eq!(m["sha256"], hex::encode(all.finalize()));
        let asked = m["minutes"].as_f64().expect("minutes") * 60.0;
        let got = m["duration_seconds"].as_f64().expect("duration");
        let take = m["take_seconds"].as_f64().expect("take seconds");
        assert!((got - asked).abs() <= take, "{got} s for {asked} s asked");
        for t in takes {
            let name = t["name"].as_str().expect("name");
            let rules = synth_common::read_json(&c.dir.join(format!("{name}.rules.json")));
            assert_eq!(rules["seed"], m["seed"]);
            assert_eq!(rules["style"], m["style"]);
        }
    }
}

/// The BVH is BEAT's upper body at 60 fps (ROOT Hips with 6 channels, X Y Z rotations), and its
/// frames cover the audio to within a frame.
#[test]
fn bvh_is_beat_upper_body_at_60_fps_covering_the_audio() {
    use qpgesture::motion::{Axis, Channel, EulerOrder, CANONICAL_JOINTS};
    let (upper, arms) = CANONICAL_JOINTS.split_at(7);
    let expected: Vec<&str> = ["Hips"]
        .into_iter()
        .chain(upper.iter().copied())
        .chain(["HeadEnd"])
        .chain(arms.iter().copied())
        .collect();
    for c in both() {
        for t in takes(c) {
            let m = &t.motion;
            assert!((m.fps - 60.0).abs() < 1e-9);
            let names: Vec<&str> = m.skeleton.joints.iter().map(|j| j.name.as_str()).collect();
            assert_eq!(names, expected);
            let hips = &m.skeleton.joints[0];
            assert!(hips.parent.is_none() && hips.channels.len() == 6);
            assert_eq!(hips.channels[0], Channel::Position(Axis::X));
            for j in &m.skeleton.joints {
                assert_eq!(j.euler_order(), Some(EulerOrder::XYZ), "{}", j.name);
            }
            let audio_s = t.audio.len() as f64 / f64::from(t.rate);
            assert!(
                (m.duration() - audio_s).abs() <= 1.0 / 60.0,
                "{}: motion {} s, audio {audio_s} s",
                t.name,
                m.duration()
            );
            // Arms hang at rest: the hands start below the shoulders.
            let world = world_rotations(m);
            let arm = m.skeleton.find("RightArm").expect("arm");
            let down = world[0][arm].rotate([-1.0, 0.0, 0.0]);
            assert!(down[1] < -0.8, "right upper arm at rest points {down:?}");
            // Words lie inside the take.
            assert!(t.words.iter().all(|w| w.1 > 0.0 && w.2 < audio_s));
        }
    }
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_qpgesture"))
}

#[test]
fn cli_writes_a_corpus_and_reports_bad_input() {
    let tmp = tempfile::tempdir().expect("tmp");
    let out = tmp.path().join("c");
    let run = bin()
        .args(["synth-corpus", "--out"])
        .arg(&out)
        .args(["--minutes", "0.15", "--seed", "5", "--take-seconds", "9"])
        .output()
        .expect("runs");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let m = read_json(&out.join(MANIFEST));
    assert_eq!(m["takes"].as_array().map(Vec::len), Some(1));
    // A second run into the same corpus directory replaces it.
    let again = bin()
        .args(["synth-corpus", "--out"])
        .arg(&out)
        .args(["--minutes", "0.15", "--seed", "5", "--take-seconds", "9"])
        .output()
        .expect("runs");
    assert!(again.status.success());
    // Bad numbers and a foreign non-empty directory are input errors (exit 2).
    let bad = bin()
        .args(["synth-corpus", "--out"])
        .arg(tmp.path().join("d"))
        .args(["--minutes", "0.01"])
        .output()
        .expect("runs");
    assert_eq!(bad.status.code(), Some(2));
    let foreign = tmp.path().join("foreign");
    std::fs::create_dir_all(&foreign).expect("mkdir");
    std::fs::write(foreign.join("keep.txt"), "x").expect("write");
    let refused = bin()
        .args(["synth-corpus", "--out"])
        .arg(&foreign)
        .args(["--minutes", "0.15"])
        .output()
        .expect("runs");
    assert_eq!(refused.status.code(), Some(2));
    assert!(foreign.join("keep.txt").exists());
}

/// Without espeak-ng the command says what to install and exits 3 (a missing runtime part).
#[test]
fn missing_espeak_is_unavailable_with_the_install_command() {
    let tmp = tempfile::tempdir().expect("tmp");
    let run = bin()
        .env("QPGESTURE_ESPEAK_NG", tmp.path().join("no-such-espeak"))
        .args(["synth-corpus", "--out"])
        .arg(tmp.path().join("c"))
        .args(["--minutes", "0.15"])
        .output()
        .expect("runs");
    assert_eq!(run.status.code(), Some(3));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains(synth::espeak::INSTALL), "{err}");
}
