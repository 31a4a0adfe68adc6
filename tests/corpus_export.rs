//! `corpus export` on a small synthetic corpus made here (BVH text, sine WAVs, JSON and TSV
//! words): the safetensors file read back with the safetensors crate, and, where the models'
//! virtual environment exists, with the Python reader (models/qpgesture_models/tensors.py).

mod skip;
use qpgesture::corpus::export::{export, ExportOptions, FORMAT};
use qpgesture::motion::CANONICAL_JOINTS;
use safetensors::{Dtype, SafeTensors};
use sha2::{Digest, Sha256};
use std::f64::consts::TAU;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A BVH with the 15 canonical joints under a 6-channel Hips root, `frames` frames at `fps`,
/// every rotation channel a different slow sinusoid.
fn bvh(fps: f64, frames: usize) -> String {
    let mut s = String::from("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 90 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n");
    let chain = |s: &mut String, names: &[&str], offset: &str, depth: usize| {
        for (i, name) in names.iter().enumerate() {
            let tabs = "\t".repeat(depth + i);
            let _ = write!(s, "{tabs}JOINT {name}\n{tabs}{{\n{tabs}\tOFFSET {offset}\n{tabs}\tCHANNELS 3 Zrotation Xrotation Yrotation\n");
        }
        let tabs = "\t".repeat(depth + names.len());
        let _ = write!(
            s,
            "{tabs}End Site\n{tabs}{{\n{tabs}\tOFFSET {offset}\n{tabs}}}\n"
        );
        for i in (0..names.len()).rev() {
            let _ = writeln!(s, "{}}}", "\t".repeat(depth + i));
        }
    };
    // Spine chain with the neck and both arms under Spine3.
    s.push_str(
        "\tJOINT Spine\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n",
    );
    s.push_str("\t\tJOINT Spine1\n\t\t{\n\t\t\tOFFSET 0 10 0\n\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n");
    s.push_str("\t\t\tJOINT Spine2\n\t\t\t{\n\t\t\t\tOFFSET 0 10 0\n\t\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n");
    s.push_str("\t\t\t\tJOINT Spine3\n\t\t\t\t{\n\t\t\t\t\tOFFSET 0 10 0\n\t\t\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n");
    chain(&mut s, &["Neck", "Neck1", "Head"], "0 8 0", 5);
    chain(
        &mut s,
        &["RightShoulder", "RightArm", "RightForeArm", "RightHand"],
        "-10 0 0",
        5,
    );
    chain(
        &mut s,
        &["LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand"],
        "10 0 0",
        5,
    );
    s.push_str("\t\t\t\t}\n\t\t\t}\n\t\t}\n\t}\n}\n");
    let _ = write!(
        s,
        "MOTION\nFrames: {frames}\nFrame Time: {:.7}\n",
        1.0 / fps
    );
    for f in 0..frames {
        let t = f as f64 / fps;
        let mut values = vec![format!("{:.4}", 3.0 * t), "90".into(), "0".into()];
        for c in 0..(3 + 15 * 3) {
            let v = 20.0 * (TAU * (0.3 + 0.07 * c as f64) * t + c as f64).sin();
            values.push(format!("{v:.4}"));
        }
        s.push_str(&values.join(" "));
        s.push('\n');
    }
    s
}

fn wav(path: &Path, rate: u32, seconds: f64) {
    let spec = hound::WavSpec {
        channels: 2,
        sample_rate: rate,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::create(path, spec).unwrap();
    for i in 0..(seconds * rate as f64).round() as usize {
        let x = (0.3 * (TAU * 220.0 * i as f64 / rate as f64).sin() * 32767.0) as i16;
        w.write_sample(x).unwrap();
        w.write_sample(x).unwrap();
    }
    w.finalize().unwrap();
}

/// Take "a": 3 s at 30 fps, 44.1 kHz, JSON words with one gap over 0.5 s (1.2 → 2.0).
/// Take "b": 2 s at 15 fps, 16 kHz, TSV words without a long gap.
fn corpus(dir: &Path) {
    std::fs::write(dir.join("a.bvh"), bvh(30.0, 90)).unwrap();
    wav(&dir.join("a.wav"), 44_100, 3.0);
    std::fs::write(
        dir.join("a.json"),
        r#"[{"word": "hello", "start": 0.2, "end": 0.6}, {"word": "there", "start": 0.7, "end": 1.2},
            {"word": "big", "start": 2.0, "end": 2.4}]"#,
    )
    .unwrap();
    std::fs::write(dir.join("b.bvh"), bvh(15.0, 30)).unwrap();
    wav(&dir.join("b.wav"), 16_000, 2.0);
    std::fs::write(
        dir.join("b.tsv"),
        "start\tend\tword\n0.1\t0.5\tno\n0.6\t1.0\tyou\n",
    )
    .unwrap();
}

struct File {
    bytes: Vec<u8>,
}

impl File {
    fn tensors(&self) -> SafeTensors<'_> {
        SafeTensors::deserialize(&self.bytes).unwrap()
    }

    fn metadata(&self) -> std::collections::HashMap<String, String> {
        let (_, meta) = SafeTensors::read_metadata(&self.bytes).unwrap();
        meta.metadata().clone().unwrap()
    }

    fn f32s(&self, name: &str) -> (Vec<usize>, Vec<f32>) {
        let st = self.tensors();
        let t = st.tensor(name).unwrap();
        assert_eq!(t.dtype(), Dtype::F32, "{name}");
        let v = t
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        (t.shape().to_vec(), v)
    }

    fn i64s(&self, name: &str) -> (Vec<usize>, Vec<i64>) {
        let st = self.tensors();
        let t = st.tensor(name).unwrap();
        assert_eq!(t.dtype(), Dtype::I64, "{name}");
        let v = t
            .data()
            .chunks_exact(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        (t.shape().to_vec(), v)
    }
}

fn export_to(dir: &Path, mirror: bool) -> (PathBuf, File) {
    let out = dir.join(if mirror {
        "t.safetensors"
    } else {
        "plain.safetensors"
    });
    let corpus = dir.join("corpus");
    export(&corpus, &out, &ExportOptions { mirror }).unwrap();
    let bytes = std::fs::read(&out).unwrap();
    (out, File { bytes })
}

#[test]
fn export_writes_the_formats_tensors() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::create_dir(tmp.path().join("corpus")).unwrap();
    corpus(&tmp.path().join("corpus"));
    let (_, file) = export_to(tmp.path(), true);

    // a: 3 s → 180 frames at 60 fps; b: 2 s → 120 frames. Originals, then mirrored copies.
    let (shape, take_frames) = file.i64s("take_frames");
    assert_eq!(shape, [5]);
    assert_eq!(take_frames, [0, 180, 300, 480, 600]);
    let (shape, frames) = file.f32s("frames");
    assert_eq!(shape, [600, 135]);
    let (vshape, velocity) = file.f32s("velocity");
    assert_eq!(vshape, [600, 135]);
    let (mshape, mean) = file.f32s("mean");
    let (sshape, std) = file.f32s("std");
    assert_eq!((mshape, sshape), (vec![135], vec![135]));
    assert!(std.iter().all(|&s| s >= 0.01));

    // Standardised over all frames: per dimension mean 0, and std 1 where not clipped.
    for d in 0..135 {
        let col: Vec<f64> = (0..600).map(|i| frames[i * 135 + d] as f64).collect();
        let m = col.iter().sum::<f64>() / 600.0;
        assert!(m.abs() < 1e-3, "dim {d}: mean {m}");
        let sd = (col.iter().map(|x| (x - m).powi(2)).sum::<f64>() / 600.0).sqrt();
        assert!(
            std[d] == 0.01 || (sd - 1.0).abs() < 1e-2,
            "dim {d}: std {sd}"
        );
    }
    // Velocity on the unstandardised numbers, within each take, v[0] = v[1].
    let raw = |i: usize, d: usize| frames[i * 135 + d] as f64 * std[d] as f64 + mean[d] as f64;
    for w in take_frames.windows(2) {
        let (s, e) = (w[0] as usize, w[1] as usize);
        for i in s + 1..e {
            for d in (0..135).step_by(7) {
                let expect = (raw(i, d) - raw(i - 1, d)) * 60.0;
                let got = velocity[i * 135 + d] as f64;
                assert!(
                    (got - expect).abs() < 1e-3 * (1.0 + expect.abs()),
                    "frame {i} dim {d}: {got} vs {expect}"
                );
            }
        }
        assert_eq!(
            velocity[s * 135..s * 135 + 135],
            velocity[(s + 1) * 135..(s + 2) * 135]
        );
    }
    // The mirrored copy differs from its original (left and right swapped).
    assert_ne!(frames[..180 * 135], frames[300 * 135..480 * 135]);

    // Clips: a splits at the middle of its 1.2 → 2.0 gap (1.6 s → frame 96); b is one clip.
    let (shape, clips) = file.i64s("clips");
    assert_eq!(shape, [6, 3]);
    assert_eq!(
        clips,
        [0, 0, 96, 0, 96, 180, 1, 180, 300, 2, 300, 396, 2, 396, 480, 3, 480, 600]
    );

    // Audio: 16 kHz of the originals; mirrored copies point at their original's audio.
    let (shape, audio) = file.f32s("audio");
    assert_eq!(shape, [48_000 + 32_000]);
    assert!((audio.iter().map(|x| x.abs()).fold(0.0, f32::max) - 0.3).abs() < 0.01);
    let (shape, take_audio) = file.i64s("take_audio");
    assert_eq!(shape, [4, 2]);
    assert_eq!(
        take_audio,
        [0, 48_000, 48_000, 80_000, 0, 48_000, 48_000, 80_000]
    );

    let meta = file.metadata();
    assert_eq!(meta["format"], FORMAT);
    assert_eq!(meta["fps"], "60");
    assert_eq!(meta["sample_rate"], "16000");
    let joints: Vec<String> = serde_json::from_str(&meta["joints"]).unwrap();
    assert_eq!(joints, CANONICAL_JOINTS);
    let takes: serde_json::Value = serde_json::from_str(&meta["takes"]).unwrap();
    let takes = takes.as_array().unwrap();
    assert_eq!(takes.len(), 4);
    let summary: Vec<(String, bool, f64, u64, usize)> = takes
        .iter()
        .map(|t| {
            (
                t["name"].as_str().unwrap().to_owned(),
                t["mirrored"].as_bool().unwrap(),
                t["source_fps"].as_f64().unwrap(),
                t["frames"].as_u64().unwrap(),
                t["words"].as_array().unwrap().len(),
            )
        })
        .collect();
    assert_eq!(
        summary,
        [
            ("a".into(), false, 30.0, 180, 3),
            ("b".into(), false, 15.0, 120, 2),
            ("a".into(), true, 30.0, 180, 3),
            ("b".into(), true, 15.0, 120, 2),
        ]
    );
    assert_eq!(
        takes[0]["words"][2],
        serde_json::json!({"text": "big", "start": 2.0, "end": 2.4})
    );

    let mut hasher = Sha256::new();
    for f in ["a.bvh", "a.wav", "a.json", "b.bvh", "b.wav", "b.tsv"] {
        hasher.update(std::fs::read(tmp.path().join("corpus").join(f)).unwrap());
    }
    assert_eq!(meta["corpus_sha256"], hex::encode(hasher.finalize()));
}

#[test]
#[ignore = "needs the Python environment made by scripts/setup.sh"]
fn the_models_python_reader_accepts_the_export() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::create_dir(tmp.path().join("corpus")).unwrap();
    corpus(&tmp.path().join("corpus"));
    let (out, _) = export_to(tmp.path(), true);
    python_reads(&out);
}

/// The models' Python reader accepts the file (skipped without models/.venv).
fn python_reads(path: &Path) {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let python = models.join(".venv/bin/python");
    if !python.is_file() {
        skip::skip(format_args!(
            "the Python check: {} not found (run scripts/setup.sh)",
            python.display()
        ));
        return;
    }
    let script = "import sys; from qpgesture_models import tensors as T\n\
        t = T.load(sys.argv[1], audio=True)\n\
        assert t.frames.shape == (600, 135), t.frames.shape\n\
        assert t.n_takes == 4 and t.original_of() == [0, 1, 0, 1], t.original_of()\n\
        assert t.audio.shape == (80000,)\n\
        print('python ok', t.clip_ranges())";
    let out = Command::new(&python)
        .current_dir(&models)
        .args(["-c", script])
        .arg(path)
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    if stderr.contains("ModuleNotFoundError") {
        skip::skip(format_args!("the Python check: {stderr}"));
        return;
    }
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("python ok"), "{stdout}");
}

#[test]
fn no_mirror_and_the_binary() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::create_dir(tmp.path().join("corpus")).unwrap();
    corpus(&tmp.path().join("corpus"));
    let out = tmp.path().join("cli.safetensors");
    let run = Command::new(env!("CARGO_BIN_EXE_qpgesture"))
        .args(["corpus", "export"])
        .arg(tmp.path().join("corpus"))
        .arg("--out")
        .arg(&out)
        .arg("--no-mirror")
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let file = File {
        bytes: std::fs::read(&out).unwrap(),
    };
    assert_eq!(file.i64s("take_frames").1, [0, 180, 300]);
    assert_eq!(file.i64s("clips").0, [3, 3]);
    let takes: serde_json::Value = serde_json::from_str(&file.metadata()["takes"]).unwrap();
    assert!(takes
        .as_array()
        .unwrap()
        .iter()
        .all(|t| t["mirrored"] == false));

    // The library gives the same bytes (deterministic).
    let (_, again) = export_to(tmp.path(), false);
    assert!(
        again.bytes == file.bytes,
        "two exports of one corpus differ"
    );
}

#[test]
fn unusable_corpus_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(dir.join("a.bvh"), bvh(30.0, 90)).unwrap();
    wav(&dir.join("a.wav"), 16_000, 1.0); // 2 s apart from the motion's 3 s
    let err = export(dir, &dir.join("x.safetensors"), &ExportOptions::default()).unwrap_err();
    assert!(err.to_string().contains("take a is unusable"), "{err}");
    assert!(err.to_string().contains("differ"), "{err}");
    assert!(!dir.join("x.safetensors").exists());
}

#[test]
#[ignore = "needs the licensed takes in ../shared/data"]
fn real_takes_export() {
    let data = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/beat"));
    if !data.is_dir() {
        skip::skip(format_args!("real data not found at {}", data.display()));
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("beat.safetensors");
    let summary = export(&data, &out, &ExportOptions::default()).unwrap();
    // 957 frames at 15 fps = 63.8 s → 3828 frames at 60 fps, twice (mirrored).
    assert_eq!(summary.frames, 2 * 3828);
    assert!(summary.clips >= 2, "{summary}");
    let file = File {
        bytes: std::fs::read(&out).unwrap(),
    };
    let (_, frames) = file.f32s("frames");
    assert!(frames.iter().all(|x| x.is_finite()));
    assert_eq!(file.f32s("audio").0, [1_025_558]);
}
