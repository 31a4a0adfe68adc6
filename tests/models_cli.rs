//! `qpgesture models check`: exit status and report, on the toy models and on broken copies.

use std::path::Path;
use std::process::{Command, Output};

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/models");

fn check(dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qpgesture"))
        .args(["models", "check"])
        .arg(dir)
        .env_remove("QPGESTURE_ORT_LIB")
        .env_remove("ORT_DYLIB_PATH")
        .output()
        .unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn copy_fixtures() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for entry in std::fs::read_dir(FIXTURES).unwrap() {
        let p = entry.unwrap().path();
        std::fs::copy(&p, dir.path().join(p.file_name().unwrap())).unwrap();
    }
    dir
}

#[test]
fn the_fixtures_pass() {
    let o = check(Path::new(FIXTURES));
    let out = stdout(&o);
    assert!(
        o.status.success(),
        "{out}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for role in [
        "audio_quantizer",
        "text_encoder",
        "vqvae_encoder",
        "vqvae_decoder",
        "phase_encoder",
    ] {
        assert!(out.contains(role), "{out}");
    }
    assert!(
        out.contains("6 reference sentences, min cosine 1.0000"),
        "{out}"
    );
    assert!(out.contains("ok: 5 models"), "{out}");
}

#[test]
fn a_changed_probe_output_fails() {
    let dir = copy_fixtures();
    let path = dir.path().join("vqvae_decoder.json");
    let mut card: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let x = card["probe"]["outputs"]["motion"]["data"][5]
        .as_f64()
        .unwrap();
    card["probe"]["outputs"]["motion"]["data"][5] = serde_json::json!(x + 0.5);
    std::fs::write(&path, card.to_string()).unwrap();
    let o = check(dir.path());
    let out = stdout(&o);
    assert!(!o.status.success(), "{out}");
    assert!(out.contains("FAIL  vqvae_decoder.json"), "{out}");
    assert!(out.contains("`motion`: max excess"), "{out}");
    assert!(out.contains("FAIL: 1 of 5 models failed"), "{out}");
}

#[test]
fn missing_models_are_named_with_what_makes_them() {
    let dir = copy_fixtures();
    for f in ["text_encoder.json", "text_encoder.onnx", "tokenizer.json"] {
        std::fs::remove_file(dir.path().join(f)).unwrap();
    }
    let o = check(dir.path());
    let out = stdout(&o);
    assert!(!o.status.success(), "{out}");
    assert!(
        out.contains("missing  text_encoder: text_encoder.json, text_encoder.onnx, tokenizer.json"),
        "{out}"
    );
    assert!(out.contains("scripts/setup.sh"), "{out}");

    let empty = tempfile::tempdir().unwrap();
    let o = check(empty.path());
    let out = stdout(&o);
    assert!(!o.status.success());
    assert!(out.contains("FAIL: no model cards found"), "{out}");
    assert!(out.contains("fit-mel-pq"), "{out}");
}

#[test]
fn a_missing_directory_is_not_found() {
    let o = check(Path::new("/nonexistent/qpgesture-models"));
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no such models directory"), "{err}");
}

#[test]
fn a_missing_onnx_runtime_says_what_to_run() {
    let o = Command::new(env!("CARGO_BIN_EXE_qpgesture"))
        .args(["models", "check", FIXTURES])
        .env("QPGESTURE_ORT_LIB", "/nonexistent/libonnxruntime.so")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("scripts/fetch_onnxruntime.sh"), "{err}");
}
