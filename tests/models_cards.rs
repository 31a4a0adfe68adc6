//! Cards and models that do not fit are refused, with a message naming the difference; a
//! missing ONNX Runtime library gives the message that says what to run.

use qpgesture::models::card::sha256_file;
use qpgesture::models::runtime::{find_library, Lookup};
use qpgesture::models::{
    AudioQuantizer, Model, ModelCard, Requirements, Role, SessionConfig, VqvaeEncoder,
};
use qpgesture::{Error, ErrorKind};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures");

/// A temporary copy of the fixture models (and the mismatching graphs) to edit.
fn workspace() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for sub in ["models", "mismatch"] {
        for entry in std::fs::read_dir(Path::new(FIXTURES).join(sub)).unwrap() {
            let p = entry.unwrap().path();
            std::fs::copy(&p, dir.path().join(p.file_name().unwrap())).unwrap();
        }
    }
    dir
}

fn read(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Write `card` as `NAME.json` in `dir` and return its path.
fn write(dir: &Path, name: &str, card: &Value) -> PathBuf {
    let p = dir.join(format!("{name}.json"));
    std::fs::write(&p, serde_json::to_string(card).unwrap()).unwrap();
    p
}

/// The audio card edited by `edit`, loaded as a model: the error it gives.
fn audio_error(edit: impl FnOnce(&mut Value, &Path)) -> Error {
    let ws = workspace();
    let mut card = read(&ws.path().join("audio_quantizer.json"));
    edit(&mut card, ws.path());
    let p = write(ws.path(), "edited", &card);
    Model::load(&p, &SessionConfig::default()).unwrap_err()
}

fn mismatch_message(e: &Error) -> String {
    assert_eq!(e.kind(), ErrorKind::Mismatch, "{e}");
    e.to_string()
}

/// Point the card at another `.onnx` file, with that file's correct hash.
fn use_file(card: &mut Value, dir: &Path, file: &str) {
    card["file"] = json!(file);
    card["sha256"] = json!(sha256_file(&dir.join(file)).unwrap());
}

#[test]
fn a_wrong_sha256_is_refused_naming_both_hashes() {
    let ws = workspace();
    let actual = sha256_file(&ws.path().join("audio_quantizer.onnx")).unwrap();
    let mut card = read(&ws.path().join("audio_quantizer.json"));
    card["sha256"] = json!("ab".repeat(32));
    let p = write(ws.path(), "edited", &card);
    let m = mismatch_message(&ModelCard::load(&p).unwrap_err());
    assert!(m.contains(&actual), "{m}");
    assert!(m.contains(&"ab".repeat(32)), "{m}");
}

#[test]
fn a_model_whose_input_has_another_name_is_refused() {
    let e = audio_error(|c, d| use_file(c, d, "audio_input_wave.onnx"));
    let m = mismatch_message(&e);
    assert!(
        m.contains("input `waveform` is in the card but not in the model"),
        "{m}"
    );
    assert!(m.contains("\"wave\""), "{m}");
}

#[test]
fn a_model_whose_input_has_another_rank_is_refused() {
    let e = audio_error(|c, d| use_file(c, d, "audio_rank3.onnx"));
    let m = mismatch_message(&e);
    assert!(m.starts_with("edited: "), "{m}");
    assert!(
        m.contains("input `waveform` has rank 3 in the model, card says 2"),
        "{m}"
    );
}

#[test]
fn a_model_whose_output_has_another_dtype_is_refused() {
    let e = audio_error(|c, d| use_file(c, d, "audio_int32.onnx"));
    let m = mismatch_message(&e);
    assert!(
        m.contains("output `tokens` is int32 in the model, card says int64"),
        "{m}"
    );
}

#[test]
fn a_model_input_the_card_does_not_list_is_refused() {
    let ws = workspace();
    let mut card = read(&ws.path().join("text_encoder.json"));
    card["inputs"].as_array_mut().unwrap().pop(); // token_type_ids
    card["probe"]["inputs"]
        .as_object_mut()
        .unwrap()
        .remove("token_type_ids");
    let p = write(ws.path(), "edited", &card);
    let m = mismatch_message(&Model::load(&p, &SessionConfig::default()).unwrap_err());
    assert!(
        m.contains("the model has input `token_type_ids`, which the card does not list"),
        "{m}"
    );
}

#[test]
fn a_card_that_breaks_its_role_contract_is_refused() {
    let m = mismatch_message(&audio_error(|c, _| c["inputs"][0]["name"] = json!("wave")));
    assert!(m.contains("needs input `waveform`"), "{m}");
    let m = mismatch_message(&audio_error(|c, _| {
        c["inputs"][0]["shape"] = json!([1, "N", 1])
    }));
    assert!(
        m.contains("input `waveform` has rank 3 in the card, the role needs 2"),
        "{m}"
    );
    let m = mismatch_message(&audio_error(|c, _| {
        c["outputs"][0]["shape"] = json!([1, "T", 3])
    }));
    assert!(
        m.contains("axis 2 is 3 in the card, the role needs 2"),
        "{m}"
    );
}

#[test]
fn the_wrong_role_is_refused() {
    let audio = Path::new(FIXTURES).join("models/audio_quantizer.json");
    let e = VqvaeEncoder::load(&audio, &SessionConfig::default()).unwrap_err();
    let m = mismatch_message(&e);
    assert!(
        m.contains("role is `audio_quantizer`, expected `vqvae_encoder`"),
        "{m}"
    );
    let m = mismatch_message(&audio_error(|c, _| c["role"] = json!("vocoder")));
    assert!(m.contains("vocoder"), "{m}");
}

#[test]
fn bad_params_are_refused() {
    let m = mismatch_message(&audio_error(|c, _| c["params"]["groups"] = json!([])));
    assert!(m.contains("groups is empty"), "{m}");
    let m = mismatch_message(&audio_error(|c, _| {
        c["params"]["hop"] = json!(800);
        c["params"]["token_rate"] = json!(20.0);
    }));
    assert!(
        m.contains("hop 800 exceeds params.receptive_field 400"),
        "{m}"
    );
    let m = mismatch_message(&audio_error(|c, _| {
        c["params"]
            .as_object_mut()
            .unwrap()
            .remove("receptive_field");
    }));
    assert!(m.contains("receptive_field"), "{m}");

    let ws = workspace();
    let mut card = read(&ws.path().join("vqvae_encoder.json"));
    card["params"]["downsample"] = json!(4);
    let p = write(ws.path(), "edited", &card);
    let m = mismatch_message(&ModelCard::load(&p).unwrap_err());
    assert!(m.contains("downsample is 4, expected 8"), "{m}");
}

#[test]
fn another_card_version_is_refused() {
    let m = mismatch_message(&audio_error(|c, _| c["card_version"] = json!(2)));
    assert!(m.contains("card_version 2"), "{m}");
}

#[test]
fn missing_model_and_tokenizer_files_are_not_found() {
    let e = audio_error(|c, _| c["file"] = json!("nowhere.onnx"));
    assert_eq!(e.kind(), ErrorKind::NotFound);
    assert!(e.to_string().contains("nowhere.onnx"));

    let ws = workspace();
    std::fs::remove_file(ws.path().join("tokenizer.json")).unwrap();
    let e = ModelCard::load(ws.path().join("text_encoder.json")).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NotFound);
    assert!(e.to_string().contains("tokenizer.json"), "{e}");
}

#[test]
fn requirements_name_the_difference() {
    let card = ModelCard::load(Path::new(FIXTURES).join("models/vqvae_encoder.json")).unwrap();
    Requirements::role(Role::VqvaeEncoder)
        .frame_dim(135)
        .codebook_size(16)
        .check(&card)
        .unwrap();
    let e = Requirements::role(Role::VqvaeEncoder)
        .codebook_size(512)
        .check(&card)
        .unwrap_err();
    assert!(
        mismatch_message(&e).contains("params.codebook_size is 16, expected 512"),
        "{e}"
    );
    let e = Requirements::role(Role::VqvaeEncoder)
        .groups(&[320, 320])
        .check(&card)
        .unwrap_err();
    assert!(mismatch_message(&e).contains("groups"), "{e}");
    let audio = AudioQuantizer::load(
        Path::new(FIXTURES).join("models/audio_quantizer.json"),
        &SessionConfig::default(),
    )
    .unwrap();
    Requirements::role(Role::AudioQuantizer)
        .groups(&[5, 3])
        .hop(160)
        .check(audio.model().card())
        .unwrap();
}

#[test]
fn a_missing_library_gives_the_unavailable_message() {
    let nowhere = tempfile::tempdir().unwrap();
    let lookup = Lookup {
        qpgesture_ort_lib: None,
        ort_dylib_path: None,
        exe: Some(nowhere.path().join("target/debug/qpgesture")),
        manifest_dir: Some(nowhere.path().join("repo")),
    };
    let e = find_library(&lookup).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Unavailable);
    let m = e.to_string();
    assert!(
        m.starts_with("ONNX Runtime 1.31 shared library not found (looked in "),
        "{m}"
    );
    assert!(
        m.ends_with(
            "); run `scripts/setup.sh` (or `scripts/fetch_onnxruntime.sh`), or set \
             QPGESTURE_ORT_LIB"
        ),
        "{m}"
    );
    let runtime = nowhere.path().join("repo/.runtime/onnxruntime");
    assert!(m.contains(&runtime.display().to_string()), "{m}");
    assert!(
        m.contains(
            &nowhere
                .path()
                .join(".runtime/onnxruntime")
                .display()
                .to_string()
        ),
        "{m}"
    );
}

#[cfg(target_os = "linux")]
#[test]
fn environment_variables_come_first_and_are_taken_at_their_word() {
    let dir = tempfile::tempdir().unwrap();
    let lib = dir.path().join("libonnxruntime.so.1.31.1");
    std::fs::write(&lib, b"not really a library").unwrap();
    let repo = tempfile::tempdir().unwrap();
    let repo_lib = repo.path().join(".runtime/onnxruntime");
    std::fs::create_dir_all(&repo_lib).unwrap();
    std::fs::write(repo_lib.join("libonnxruntime.so.1.31.1"), b"x").unwrap();
    let base = Lookup {
        qpgesture_ort_lib: None,
        ort_dylib_path: None,
        exe: None,
        manifest_dir: Some(repo.path().to_path_buf()),
    };

    let found = find_library(&base).unwrap();
    assert_eq!(found, repo_lib.join("libonnxruntime.so.1.31.1"));

    let by_file = Lookup {
        qpgesture_ort_lib: Some(lib.clone().into()),
        ort_dylib_path: Some("/nonexistent/libonnxruntime.so".into()),
        ..base.clone()
    };
    assert_eq!(find_library(&by_file).unwrap(), lib);

    let by_dir = Lookup {
        ort_dylib_path: Some(dir.path().as_os_str().to_owned()),
        ..base.clone()
    };
    assert_eq!(find_library(&by_dir).unwrap(), lib);

    let wrong = Lookup {
        qpgesture_ort_lib: Some("/nonexistent/libonnxruntime.so.1.31.1".into()),
        ..base
    };
    let e = find_library(&wrong).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Unavailable);
    assert!(
        e.to_string()
            .contains("QPGESTURE_ORT_LIB=/nonexistent/libonnxruntime.so.1.31.1"),
        "{e}"
    );
}
