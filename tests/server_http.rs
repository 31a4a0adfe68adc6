//! The HTTP API against the release binary on port 0: health, readiness,
//! `/v1/info`, `/metrics`, and `POST /v1/generate` with a WAV body (BVH of the audio's length)
//! or a JSON body with words (offline `generate`'s codes); bad bodies get 400 with a JSON error.
//! Skipped with a note when setup has not made the default models.

mod server_common;
mod skip;
mod speech_common;

use base64::Engine as _;
use serde_json::json;
use server_common::{expected, http, setup_present, Server, Take};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn health_readiness_info_and_metrics() {
    if !setup_present() {
        return;
    }
    let server = Server::start(&["--max-streams", "7"]);
    let a = server.http;
    assert_eq!(http(a, "GET", "/healthz", None, b"").await.status, 200);
    assert_eq!(http(a, "GET", "/readyz", None, b"").await.status, 200);

    let r = http(a, "GET", "/v1/info", None, b"").await;
    assert_eq!(r.status, 200);
    assert!(r
        .header("content-type")
        .is_some_and(|t| t.starts_with("application/json")));
    let info = r.json();
    assert_eq!(info["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(info["defaultDatabase"], "default");
    let db = &info["databases"][0];
    assert_eq!(db["name"], "default");
    assert_eq!(db["isDefault"], true);
    assert!(db["positions"].as_u64().is_some_and(|p| p > 0), "{db}");
    assert!(db["seconds"].as_f64().is_some_and(|s| s > 0.0), "{db}");
    assert!(db["codebookSize"].as_u64().is_some_and(|s| s > 0), "{db}");
    assert!(db["fileBytes"].as_u64().is_some_and(|s| s > 0), "{db}");
    assert!(
        db["audioFeatures"].is_boolean() && db["sentences"].is_u64(),
        "{db}"
    );
    assert_eq!(info["limits"]["maxStreams"], 7);
    assert!(info["limits"]["maxMessageBytes"].is_u64());
    assert_eq!(info["activeStreams"], 0);

    let r = http(a, "GET", "/metrics", None, b"").await;
    assert_eq!(r.status, 200);
    let text = r.text();
    for name in [
        "qpgesture_active_streams 0",
        "qpgesture_steps_total",
        "qpgesture_step_compute_seconds_bucket",
        "qpgesture_step_latency_seconds_bucket",
        "qpgesture_first_step_latency_seconds_bucket",
        "qpgesture_compute_queue_depth",
    ] {
        assert!(text.contains(name), "no {name} in:\n{text}");
    }
    assert_eq!(http(a, "GET", "/nothing", None, b"").await.status, 404);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn generate_answers_a_bvh_or_the_steps_and_400_for_a_bad_body() {
    if !setup_present() {
        return;
    }
    let take = Take::make(8.0);
    let server = Server::start(&[]);
    let a = server.http;
    let wav = take.wav_bytes();

    // A WAV body: the BVH of the audio's length (60 fps).
    let r = http(a, "POST", "/v1/generate?seed=3", Some("audio/wav"), &wav).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let bvh = r.text();
    assert!(
        bvh.starts_with("HIERARCHY"),
        "{}",
        &bvh[..bvh.len().min(200)]
    );
    let frames: usize = bvh
        .lines()
        .find_map(|l| l.strip_prefix("Frames:"))
        .and_then(|n| n.trim().parse().ok())
        .expect("a Frames: line");
    let audio_only = expected(&take, false, 3);
    assert_eq!(frames, audio_only.frames);
    let motion_lines = bvh
        .lines()
        .skip_while(|l| !l.starts_with("Frame Time"))
        .skip(1);
    assert_eq!(
        motion_lines.filter(|l| !l.trim().is_empty()).count(),
        frames
    );

    // The same as JSON steps: audio-only codes.
    let r = http(
        a,
        "POST",
        "/v1/generate?seed=3&format=json",
        Some("audio/wav"),
        &wav,
    )
    .await;
    assert_eq!(r.status, 200, "{}", r.text());
    let v = r.json();
    assert_eq!(v["frames"], frames as u64);
    let codes: Vec<[u32; 4]> = v["steps"]
        .as_array()
        .expect("steps")
        .iter()
        .map(|s| serde_json::from_value(s["codes"].clone()).expect("codes"))
        .collect();
    assert_eq!(codes, audio_only.codes);

    // A JSON body with words: offline generate's codes for the same words and seed, and the
    // frames when asked.
    let body = json!({
        "wav": base64::engine::general_purpose::STANDARD.encode(&wav),
        "words": take.words.iter().map(|w| json!({"text": w.text, "start": w.start, "end": w.end})).collect::<Vec<_>>(),
        "seed": "11",
        "frameFormat": "FRAME_FORMAT_MATRICES",
    });
    let r = http(
        a,
        "POST",
        "/v1/generate?format=json",
        Some("application/json"),
        body.to_string().as_bytes(),
    )
    .await;
    assert_eq!(r.status, 200, "{}", r.text());
    let v = r.json();
    let want = expected(&take, true, 11);
    let steps = v["steps"].as_array().expect("steps");
    let codes: Vec<[u32; 4]> = steps
        .iter()
        .map(|s| serde_json::from_value(s["codes"].clone()).expect("codes"))
        .collect();
    assert_eq!(codes, want.codes);
    let got: usize = steps
        .iter()
        .map(|s| s["frames"].as_array().map_or(0, Vec::len))
        .sum();
    assert_eq!(got, want.frames);

    // Bad bodies and queries: 400 with {"error", "message"}.
    for (what, path, ctype, body) in [
        (
            "a body that is not a WAV",
            "/v1/generate",
            Some("audio/wav"),
            b"not a wav file".to_vec(),
        ),
        (
            "a short body",
            "/v1/generate",
            Some("audio/x-wav"),
            b"RI".to_vec(),
        ),
        (
            "bad JSON",
            "/v1/generate",
            Some("application/json"),
            b"{\"wav\":".to_vec(),
        ),
        (
            "an unknown format",
            "/v1/generate?format=fbx",
            Some("audio/wav"),
            wav.clone(),
        ),
        (
            "an unknown query parameter",
            "/v1/generate?speed=2",
            Some("audio/wav"),
            wav.clone(),
        ),
    ] {
        let r = http(a, "POST", path, ctype, &body).await;
        assert_eq!(r.status, 400, "{what}: {}", r.text());
        let e = r.json();
        assert_eq!(e["error"], "invalid_input", "{what}: {e}");
        assert!(
            e["message"].as_str().is_some_and(|m| !m.is_empty()),
            "{what}: {e}"
        );
    }
    let r = http(
        a,
        "POST",
        "/v1/generate?database=nope",
        Some("audio/wav"),
        &wav,
    )
    .await;
    assert_eq!(r.status, 404, "{}", r.text());
    assert_eq!(r.json()["error"], "not_found");
    // A body that is neither WAV nor JSON (a cross-site form can send text/plain blind).
    for ctype in [
        None,
        Some("text/plain"),
        Some("application/x-www-form-urlencoded"),
    ] {
        let r = http(a, "POST", "/v1/generate", ctype, &wav).await;
        assert_eq!(r.status, 415, "{ctype:?}: {}", r.text());
        assert_eq!(r.json()["error"], "unsupported_media_type");
    }
}
