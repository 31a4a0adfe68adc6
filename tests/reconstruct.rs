//! `qpgesture models reconstruct`: a synthetic take through the default VQ-VAE and back, decoded
//! chunk by chunk as a stream is, then measured with `qpgesture eval`.

mod synth_common;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_qpgesture");

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("run qpgesture")
}

/// The first take of the shared synthetic corpus.
fn first_take() -> PathBuf {
    let corpus = synth_common::right_handed();
    corpus
        .dir
        .join(format!("{}.bvh", corpus.manifest.takes[0].name))
}

fn arg(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

#[test]
fn a_reconstructed_take_has_its_length_in_codes_and_joins_as_smooth_as_its_steps() {
    let take = first_take();
    let out = tempfile::tempdir().expect("temp dir");
    let rec_dir = out.path().join("rec");
    let r = run(&["models", "reconstruct", arg(&take), "--out", arg(&rec_dir)]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));

    let stem = take.file_stem().and_then(|s| s.to_str()).expect("stem");
    let codes: Value = serde_json::from_str(
        &std::fs::read_to_string(rec_dir.join(format!("{stem}.codes.json"))).expect("codes"),
    )
    .expect("codes JSON");
    let codes = codes["codes"].as_array().expect("codes array").len();
    let (natural, _) = qpgesture::motion::bvh::read(&take).expect("take");
    let rec = rec_dir.join(format!("{stem}.bvh"));
    let (decoded, _) = qpgesture::motion::bvh::read(&rec).expect("reconstruction");
    let at60 = (natural.frames.len() as f64 * 60.0 / natural.fps).round() as usize;
    assert_eq!(codes, at60 / 8);
    assert_eq!(decoded.frames.len(), codes * 8);
    assert_eq!(decoded.fps, 60.0);

    let json = out.path().join("eval.json");
    let e = run(&[
        "eval",
        "--natural",
        arg(&take),
        "--generated",
        arg(&rec),
        "--json",
        arg(&json),
    ]);
    assert!(e.status.success(), "{}", String::from_utf8_lossy(&e.stderr));
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("eval JSON")).expect("JSON");
    // Without the cross-fade of the chunk joins this ratio is 6.5 here (measured).
    let ratio = report["smoothness"]["generated"]["mean_ratio"]
        .as_f64()
        .expect("smoothness");
    assert!(ratio < 1.5, "join smoothness of a reconstruction: {ratio}");
    let hellinger = report["hellinger"]["total"].as_f64().expect("hellinger");
    assert!(hellinger < 0.5, "speed histograms far apart: {hellinger}");
}

#[test]
fn a_missing_take_is_refused_with_its_name() {
    let out = tempfile::tempdir().expect("temp dir");
    let r = run(&[
        "models",
        "reconstruct",
        "no/such/take.bvh",
        "--out",
        arg(out.path()),
    ]);
    assert_eq!(r.status.code(), Some(2), "{:?}", r);
    assert!(String::from_utf8_lossy(&r.stderr).contains("no/such/take.bvh"));
}

#[test]
fn two_takes_of_one_name_are_refused_before_anything_is_written() {
    let take = first_take();
    let other = tempfile::tempdir().expect("temp dir");
    let copy = other.path().join(take.file_name().expect("file name"));
    std::fs::copy(&take, &copy).expect("copy");
    let out = tempfile::tempdir().expect("temp dir");
    let rec_dir = out.path().join("rec");
    let r = run(&[
        "models",
        "reconstruct",
        arg(&take),
        arg(&copy),
        "--out",
        arg(&rec_dir),
    ]);
    assert_eq!(r.status.code(), Some(2), "{:?}", r);
    assert!(String::from_utf8_lossy(&r.stderr).contains("a second take named"));
    assert!(!rec_dir.exists());
}
