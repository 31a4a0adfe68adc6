//! `qpgesture eval` and `qpgesture corpus positions` end to end: on synthetic takes (always),
//! with a linear motion encoder built by the models' venv (skipped without it), and on the two
//! real takes in `../shared/data` (skipped where absent).

mod skip;
use qpgesture::eval::feature::windows;
use qpgesture::eval::frechet::compare;
use qpgesture::eval::read_positions;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_qpgesture");
const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data");

/// A BEAT-named rig (root, four spine joints, neck, head, both arms) whose arms swing
/// sinusoidally: `amplitude` degrees at `hz`, `frames` frames at `fps`.
fn synthetic_bvh(frames: usize, fps: f64, amplitude: f64, hz: f64) -> String {
    let rot = "CHANNELS 3 Zrotation Xrotation Yrotation";
    let mut s = String::from(
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition \
         Zrotation Xrotation Yrotation\n",
    );
    for j in ["Spine", "Spine1", "Spine2", "Spine3"] {
        s += &format!("JOINT {j}\n{{\nOFFSET 0 10 0\n{rot}\n");
    }
    for j in ["Neck", "Neck1", "Head"] {
        s += &format!("JOINT {j}\n{{\nOFFSET 0 8 0\n{rot}\n");
    }
    s += "End Site\n{\nOFFSET 0 5 0\n}\n}\n}\n}\n";
    for (side, x) in [("Right", -1.0), ("Left", 1.0)] {
        s += &format!("JOINT {side}Shoulder\n{{\nOFFSET {} 0 0\n{rot}\n", 5.0 * x);
        for (j, len) in [("Arm", 12.0), ("ForeArm", 28.0), ("Hand", 25.0)] {
            s += &format!("JOINT {side}{j}\n{{\nOFFSET {} 0 0\n{rot}\n", len * x);
        }
        s += "End Site\n{\nOFFSET 8 0 0\n}\n}\n}\n}\n}\n";
    }
    s += &"}\n".repeat(5);
    s += &format!("MOTION\nFrames: {frames}\nFrame Time: {}\n", 1.0 / fps);
    for t in 0..frames {
        let time = t as f64 / fps;
        let w = (2.0 * std::f64::consts::PI * hz * time).sin() * amplitude;
        let v = (2.0 * std::f64::consts::PI * hz * 0.6 * time).cos() * amplitude;
        // Root walks and turns: eval positions must not notice.
        let mut row = vec![time * 3.0, 95.0, 0.0, 0.0, 0.0, time * 10.0];
        row.extend([0.0; 3 * 7]); // spine, neck and head still
        for side in [1.0, -1.0] {
            row.extend([0.0, 0.0, 0.0]); // shoulder
            row.extend([side * (40.0 + w), v, 0.0]); // arm
            row.extend([0.0, w * 0.8, v * 0.5]); // forearm
            row.extend([v * 0.3, 0.0, w * 0.2]); // hand
        }
        let line: Vec<String> = row.iter().map(|x| format!("{x:.5}")).collect();
        s += &line.join(" ");
        s.push('\n');
    }
    s
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn eval_json(args: &[&str], dir: &Path) -> Value {
    let json = dir.join("out.json");
    let mut all: Vec<&str> = args.to_vec();
    let json_arg = json.to_str().unwrap().to_string();
    all.extend(["--json", &json_arg]);
    let out = run(&all);
    assert!(
        out.status.success(),
        "eval failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn identical_sets_give_zero_distances_and_different_ones_do_not() {
    let dir = tempfile::tempdir().unwrap();
    let a = write(dir.path(), "a.bvh", &synthetic_bvh(600, 60.0, 20.0, 1.0));
    let b = write(dir.path(), "b.bvh", &synthetic_bvh(300, 30.0, 35.0, 1.7));
    let (a, b) = (a.to_str().unwrap(), b.to_str().unwrap());
    let none = "/nonexistent/motion_encoder.onnx";
    let same = eval_json(
        &["eval", "--natural", a, "--generated", a, "--encoder", none],
        dir.path(),
    );
    assert!(
        f(&same["hellinger"]["total"]) < 1e-6,
        "{}",
        same["hellinger"]
    );
    for j in same["hellinger"]["per_joint"].as_array().unwrap() {
        assert!(f(&j["distance"]) < 1e-6, "{j}");
    }
    assert!(f(&same["fgd_raw"]["distance"]) < 1e-6);
    assert_eq!(
        same["average_jerk"]["natural"],
        same["average_jerk"]["generated"]
    );
    assert!(f(&same["average_jerk"]["natural"]["mean"]) > 0.0);
    assert_eq!(same["diversity"]["natural"], same["diversity"]["generated"]);
    assert_eq!(same["fgd_feature"]["status"], "skipped");
    assert!(same["fgd_feature"]["reason"]
        .as_str()
        .unwrap()
        .contains("no motion encoder card"));
    // Liveliness at 15 fps for both sides; one file against itself: equal rows, Hellinger 0.
    assert_eq!(f(&same["liveliness"]["fps"]), 15.0);
    assert_eq!(
        same["liveliness"]["natural"],
        same["liveliness"]["generated"]
    );
    assert!(f(&same["liveliness"]["wrist_speed_hellinger"]) < 1e-6);
    assert!(f(&same["liveliness"]["natural"][0]["wrist_speed_mean"]) > 5.0);
    // Smooth sinusoids do not notice the step grid: a ratio near 1.
    let ratio = f(&same["smoothness"]["generated"]["mean_ratio"]);
    assert!((ratio - 1.0).abs() < 0.2, "{ratio}");

    let plots = dir.path().join("plots");
    let plots_arg = plots.to_str().unwrap().to_string();
    let diff = eval_json(
        &[
            "eval",
            "--natural",
            a,
            "--generated",
            b,
            "--encoder",
            none,
            "--plots",
            &plots_arg,
        ],
        dir.path(),
    );
    assert!(
        f(&diff["hellinger"]["total"]) > 0.05,
        "{}",
        diff["hellinger"]
    );
    assert!(f(&diff["fgd_raw"]["distance"]) > 1.0);
    // b at 30 fps is brought to a's 60: said in the notes, in one readable sentence.
    let notes = diff["notes"].to_string();
    assert!(
        notes.contains(
            "upsampled from 30 to 60 fps; interpolated frames bend only at source frames"
        ),
        "{notes}"
    );
    // Larger, faster swings: faster wrists, a speed distribution of their own.
    assert!(
        f(&diff["liveliness"]["generated"][0]["wrist_speed_mean"])
            > f(&diff["liveliness"]["natural"][0]["wrist_speed_mean"])
    );
    assert!(f(&diff["liveliness"]["wrist_speed_hellinger"]) > 0.1);
    // Larger, faster swings: more diverse and jerkier.
    assert!(
        f(&diff["diversity"]["generated"]["pooled"]) > f(&diff["diversity"]["natural"]["pooled"])
    );
    assert!(
        f(&diff["average_jerk"]["generated"]["mean"]) > f(&diff["average_jerk"]["natural"]["mean"])
    );
    let csv = std::fs::read_to_string(plots.join("speed_histograms.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 16 * 201);
    assert!(csv.starts_with("joint,bin_low_cm_s,bin_high_cm_s,natural,generated\n"));
    assert!(plots.join("speed_histograms.json").is_file());
}

#[test]
fn bad_input_exits_2_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let a = write(dir.path(), "a.bvh", &synthetic_bvh(60, 60.0, 20.0, 1.0));
    let a = a.to_str().unwrap();
    let missing = run(&["eval", "--natural", "/no/such.bvh", "--generated", a]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("/no/such.bvh"));

    let no_natural = run(&["eval", "--generated", a]);
    assert_eq!(no_natural.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&no_natural.stderr).contains("--natural"));

    let armless = write(
        dir.path(),
        "armless.bvh",
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
         End Site\n{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0\n0 0 0\n",
    );
    let out = run(&[
        "eval",
        "--natural",
        a,
        "--generated",
        armless.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("armless.bvh") && err.contains("arm joints"),
        "{err}"
    );
}

/// Writes a linear motion encoder (latent = window mean of the 45 numbers · W, W[i][k] =
/// 0.1·sin(7i + 3k)) and its card with the models' venv; `None` without the venv.
fn linear_encoder(dir: &Path) -> Option<PathBuf> {
    let python = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/.venv/bin/python");
    if !python.is_file() {
        skip::skip(format_args!(
            "the encoder test: {} not found (run scripts/setup.sh)",
            python.display()
        ));
        return None;
    }
    let script = r#"
import hashlib, json, sys
import numpy as np, onnx
from onnx import TensorProto, helper, numpy_helper
out = sys.argv[1]
i, k = np.meshgrid(np.arange(45), np.arange(32), indexing="ij")
w = (0.1 * np.sin(7 * i + 3 * k)).astype(np.float32)
nodes = [helper.make_node("ReduceMean", ["positions"], ["m"], axes=[1], keepdims=0),
         helper.make_node("MatMul", ["m", "w"], ["latent"])]
graph = helper.make_graph(nodes, "linear_motion_encoder",
    [helper.make_tensor_value_info("positions", TensorProto.FLOAT, ["B", 64, 45])],
    [helper.make_tensor_value_info("latent", TensorProto.FLOAT, ["B", 32])],
    [numpy_helper.from_array(w, "w")])
model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
model.ir_version = 8
onnx.checker.check_model(model)
onnx.save(model, out + "/motion_encoder.onnx")
x = np.linspace(-50, 50, 64 * 45, dtype=np.float32).reshape(1, 64, 45)
y = x.mean(axis=1) @ w
sha = hashlib.sha256(open(out + "/motion_encoder.onnx", "rb").read()).hexdigest()
joints = ["Spine", "Spine1", "Spine2", "Spine3", "Neck", "Neck1", "Head", "RightShoulder",
          "RightArm", "RightForeArm", "RightHand", "LeftShoulder", "LeftArm", "LeftForeArm",
          "LeftHand"]
card = {"card_version": 1, "name": "linear-test-encoder", "role": "motion_encoder",
  "version": "0.0.1", "file": "motion_encoder.onnx", "sha256": sha,
  "inputs": [{"name": "positions", "dtype": "float32", "shape": ["B", 64, 45]}],
  "outputs": [{"name": "latent", "dtype": "float32", "shape": ["B", 32]}],
  "params": {"window": 64, "fps": 30, "stride": 8, "latent_dim": 32, "joints": joints,
             "units": "cm"},
  "training": {},
  "probe": {"inputs": {"positions": {"dtype": "float32", "shape": [1, 64, 45],
                                     "data": x.ravel().tolist()}},
            "outputs": {"latent": {"dtype": "float32", "shape": [1, 32],
                                   "data": y.ravel().tolist()}},
            "atol": 1e-4, "rtol": 1e-3}}
json.dump(card, open(out + "/motion_encoder.json", "w"))
"#;
    let status = Command::new(&python)
        .args(["-c", script, dir.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(status.success(), "building the test encoder failed");
    Some(dir.join("motion_encoder.onnx"))
}

/// The latents the linear encoder gives, computed here in f64.
fn expected_latents(path: &Path) -> Vec<Vec<f64>> {
    let m = read_positions(path, 30.0).unwrap();
    windows(&m, 64, 8)
        .iter()
        .map(|w| {
            let mean: Vec<f64> = (0..45)
                .map(|i| (0..64).map(|t| f64::from(w[t * 45 + i])).sum::<f64>() / 64.0)
                .collect();
            (0..32)
                .map(|k| {
                    (0..45)
                        .map(|i| mean[i] * 0.1 * ((7 * i + 3 * k) as f64).sin())
                        .sum()
                })
                .collect()
        })
        .collect()
}

#[test]
#[ignore = "needs the Python environment made by scripts/setup.sh"]
fn fgd_feature_with_a_linear_encoder_matches_the_hand_computed_latents() {
    let dir = tempfile::tempdir().unwrap();
    let Some(encoder) = linear_encoder(dir.path()) else {
        return;
    };
    let a = write(dir.path(), "a.bvh", &synthetic_bvh(600, 60.0, 20.0, 1.0));
    let b = write(dir.path(), "b.bvh", &synthetic_bvh(300, 30.0, 35.0, 1.7));
    let short = write(dir.path(), "short.bvh", &synthetic_bvh(60, 60.0, 20.0, 1.0));
    let enc = encoder.to_str().unwrap();
    let (sa, sb) = (a.to_str().unwrap(), b.to_str().unwrap());
    let report = eval_json(
        &[
            "eval",
            "--natural",
            sa,
            "--generated",
            sb,
            short.to_str().unwrap(),
            "--encoder",
            enc,
        ],
        dir.path(),
    );
    let fgd = &report["fgd_feature"];
    assert_eq!(fgd["status"], "computed", "{fgd}");
    // Both takes last 10 s: 300 frames at 30 fps, windows at 0, 8, …, 232: 30 of them each
    // (the 1 s take gives none).
    assert_eq!(
        (
            fgd["natural_windows"].as_u64(),
            fgd["generated_windows"].as_u64()
        ),
        (Some(30), Some(30))
    );
    let want = compare(&expected_latents(&a), &expected_latents(&b))
        .unwrap()
        .distance;
    let got = f(&fgd["distance"]);
    assert!(
        (got - want).abs() <= 1e-3 * want.abs() + 1e-3,
        "FGD-feature {got}, by hand {want}"
    );
    // The 1 s take is shorter than the 64-frame window: noted, not fatal.
    let notes = report["notes"].to_string();
    assert!(
        notes.contains("short.bvh") && notes.contains("64-frame window"),
        "{notes}"
    );

    let same = eval_json(
        &["eval", "--natural", sa, "--generated", sa, "--encoder", enc],
        dir.path(),
    );
    assert!(f(&same["fgd_feature"]["distance"]) < 1e-3);
}

#[test]
fn corpus_positions_writes_each_take_as_its_eval_positions() {
    let dir = tempfile::tempdir().unwrap();
    let corpus = dir.path().join("corpus");
    std::fs::create_dir(&corpus).unwrap();
    let bvh = write(&corpus, "take1.bvh", &synthetic_bvh(300, 60.0, 20.0, 1.0));
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 16_000,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut wav = hound::WavWriter::create(corpus.join("take1.wav"), spec).unwrap();
    for _ in 0..16_000 * 5 {
        wav.write_sample(0i16).unwrap();
    }
    wav.finalize().unwrap();
    let out = dir.path().join("positions.safetensors");
    let status = run(&[
        "corpus",
        "positions",
        corpus.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--fps",
        "30",
    ]);
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let bytes = std::fs::read(&out).unwrap();
    let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let meta = meta.metadata().clone().unwrap();
    assert_eq!(meta["format"], "qpgesture-positions/1");
    assert_eq!(meta["units"], "cm");
    assert_eq!(meta["fps"], "30");
    let joints: Vec<String> = serde_json::from_str(&meta["joints"]).unwrap();
    assert_eq!(joints, qpgesture::motion::CANONICAL_JOINTS);
    let tensors = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let t = tensors.tensor("positions/take1").unwrap();
    assert_eq!(t.shape(), [150, 15, 3]);
    let want = read_positions(&bvh, 30.0).unwrap();
    let got: Vec<f32> = t
        .data()
        .chunks(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    assert_eq!(got, want.flat_f32());
}

#[test]
#[ignore = "needs the licensed takes in ../shared/data"]
fn the_two_real_takes_report_every_motion_metric() {
    let beat = PathBuf::from(DATA).join("beat/2_scott_0_1_1.bvh");
    let zeggs = PathBuf::from(DATA).join("zeggs/067_Speech_2_x_1_0.bvh");
    if !beat.is_file() || !zeggs.is_file() {
        skip::skip(format_args!(
            "the real takes are not in {DATA} (the real data lives in ../shared/data)"
        ));
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let r = eval_json(
        &[
            "eval",
            "--natural",
            beat.to_str().unwrap(),
            "--generated",
            zeggs.to_str().unwrap(),
        ],
        dir.path(),
    );
    // 15 fps and 30 fps takes, both resampled to 60 fps.
    assert_eq!(f(&r["fps"]), 60.0);
    assert_eq!(f(&r["natural"][0]["source_fps"]), 15.0);
    assert_eq!(f(&r["generated"][0]["source_fps"]), 30.0);
    let h = f(&r["hellinger"]["total"]);
    assert!(h > 0.0 && h <= 1.0, "{h}");
    assert_eq!(r["hellinger"]["per_joint"].as_array().unwrap().len(), 15);
    for side in ["natural", "generated"] {
        for m in ["average_jerk", "average_acceleration"] {
            let v = f(&r[m][side]["mean"]);
            assert!(v.is_finite() && v > 0.0, "{m} {side}: {v}");
        }
        let d = f(&r["diversity"][side]["pooled"]);
        assert!(d.is_finite() && d > 0.0, "diversity {side}: {d}");
        let s = f(&r["smoothness"][side]["mean_ratio"]);
        assert!(s.is_finite() && s > 0.0, "smoothness {side}: {s}");
    }
    let fgd = f(&r["fgd_raw"]["distance"]);
    assert!(fgd.is_finite() && fgd > 0.0, "{fgd}");
    match r["fgd_feature"]["status"].as_str() {
        Some("computed") => assert!(f(&r["fgd_feature"]["distance"]).is_finite()),
        Some("skipped") => assert!(r["fgd_feature"]["reason"].is_string()),
        other => panic!("fgd_feature status {other:?}"),
    }
    // The BEAT speaker's liveliness as measured when the measures were defined (rounded), and
    // the two real speakers' wrist speeds near each other.
    let l = &r["liveliness"]["natural"][0];
    let near = |k: &str, want: f64, tol: f64| {
        let v = f(&l[k]);
        assert!(
            (v - want).abs() <= tol,
            "BEAT liveliness {k}: {v}, want {want} ± {tol}"
        );
    };
    near("wrist_speed_mean", 55.7, 0.5);
    near("wrist_speed_p95", 147.0, 2.0);
    near("idle_right", 0.01, 0.01);
    near("idle_left", 0.02, 0.01);
    near("both_hands", 0.97, 0.01);
    near("head_speed_mean", 9.1, 0.2);
    near("wrist_above_head_max", 8.2, 0.3);
    assert_eq!(l["gesture_space_cells"], 543);
    assert_eq!(l["repeated_segments"], 0);
    let h = f(&r["liveliness"]["wrist_speed_hellinger"]);
    assert!(
        (0.2..0.3).contains(&h),
        "wrist-speed Hellinger BEAT vs ZEGGS {h}"
    );
    // The BEAT take is upsampled from 15 fps: said in the notes, in one readable sentence.
    let notes = r["notes"].to_string();
    assert!(notes.contains("upsampled from 15"), "{notes}");
    assert!(notes.contains("only at source frames"), "{notes}");
}
