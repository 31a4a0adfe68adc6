//! The HTTP front end (axum): health, readiness, metrics, `/v1/info`, `POST /v1/generate`,
//! the WebSocket stream at `/v1/stream` (see `ws`) and the browser page at `/` (see `page`).

use super::auth::Access;
use super::convert;
use super::errors::http_status;
use super::generate::{generate, GenerateJob};
use super::http_bodies::{DatabaseBody, ErrorBody, InfoBody, LimitsBody};
use super::state::AppState;
use super::ws::messages::{self, ControlsJson, EnumValue, StepJson, WordJson};
use crate::retarget::OutputKind;
use crate::{Error, Result};
use axum::body::Body;
use axum::extract::rejection::QueryRejection;
use axum::extract::{Extension, Query, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use futures::StreamExt;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Duration;

pub fn router(state: Arc<AppState>) -> Router {
    Router::new()
        .route("/healthz", get(healthz))
        .route("/readyz", get(readyz))
        .route("/metrics", get(metrics))
        .route("/v1/info", get(info))
        .route("/v1/stream", get(super::ws::stream))
        // The handler reads the body itself, against the size limit and the body timeout.
        .route("/v1/generate", post(generate_handler))
        .merge(super::page::routes())
        .with_state(state)
}

/// An error as HTTP: its kind's status and `{"error": KIND, "message": ...}`.
pub fn error_response(e: &Error) -> Response {
    (http_status(e.kind()), Json(ErrorBody::of(e))).into_response()
}

/// Alive: the process answers.
async fn healthz() -> &'static str {
    "ok\n"
}

/// Ready: databases loaded and warmed, not shutting down.
async fn readyz(State(state): State<Arc<AppState>>) -> impl IntoResponse {
    if state.is_ready() {
        (StatusCode::OK, "ready\n")
    } else {
        (StatusCode::SERVICE_UNAVAILABLE, "not ready\n")
    }
}

async fn metrics(State(state): State<Arc<AppState>>) -> impl IntoResponse {
    state
        .metrics
        .compute_queue_depth
        .set(state.pool.queued() as i64);
    (
        [(
            header::CONTENT_TYPE,
            "application/openmetrics-text; version=1.0.0; charset=utf-8",
        )],
        state.metrics.encode(),
    )
}

/// The server's version, databases (as gRPC `ListDatabases` gives them), limits and load.
async fn info(State(state): State<Arc<AppState>>) -> Json<InfoBody> {
    Json(InfoBody {
        version: env!("CARGO_PKG_VERSION"),
        default_database: state.default_database.clone(),
        databases: convert::database_infos(&state)
            .into_iter()
            .map(DatabaseBody::from)
            .collect(),
        limits: LimitsBody::from(&state.limits),
        active_streams: state.active_streams(),
        ready: state.is_ready(),
        targets: state.rigs.names(),
    })
}

/// `POST /v1/generate` query parameters. `database`, `seed`, `frameFormat` and `target` are
/// for a WAV body; a JSON body carries them itself.
#[derive(Debug, Default, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
struct GenerateQuery {
    format: Option<String>,
    database: Option<String>,
    seed: Option<u64>,
    frame_format: Option<String>,
    target: Option<String>,
}

/// A JSON body: `GenerateRequest` in proto3 JSON, `wav` the WAV file in base64.
#[derive(Debug, Default, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields, default)]
struct GenerateBody {
    database: String,
    wav: String,
    words: Vec<WordJson>,
    #[serde(deserialize_with = "messages::uint64")]
    seed: u64,
    controls: Option<ControlsJson>,
    frame_format: Option<EnumValue>,
    target: String,
}

#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
struct GenerateJsonResponse {
    database: String,
    /// Only with a target rig: its name and skeleton (the frames' joint order).
    #[serde(skip_serializing_if = "String::is_empty")]
    target: String,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    joints: Vec<messages::JointJson>,
    fps: f64,
    frames: u64,
    steps: Vec<StepJson>,
}

/// A whole utterance at once. The body is either
/// - a WAV file (`audio/wav`, `audio/x-wav` or `audio/wave`), with the query parameters
///   `database`, `seed`, `frameFormat` and `target` (no words: a WAV body gives audio-only
///   matching), or
/// - `application/json`: `{"wav": BASE64, "words": [{"text","start","end"}], "database",
///   "seed", "controls", "frameFormat", "target"}`, gesture.proto's `GenerateRequest` in proto3
///   JSON.
///
/// `?format=bvh` (the default) answers the motion as a BVH file, `glb` as a binary glTF,
/// `npz` (target `smplx`) as AMASS-style arrays, all on the target rig when one is named;
/// `?format=json` answers `{"database", "fps", "frames", "steps": [...]}` (and with a target
/// `"target"` and `"joints"`), the steps as the WebSocket's step messages (with frames when
/// `frameFormat` asks). The body may be at most the message-size limit (else 413) and must
/// arrive within the body timeout (else 408); another content type gets 415.
async fn generate_handler(
    State(state): State<Arc<AppState>>,
    Extension(access): Extension<Access>,
    query: std::result::Result<Query<GenerateQuery>, QueryRejection>,
    headers: HeaderMap,
    body: Body,
) -> Response {
    let Some(kind) = body_kind(&headers) else {
        let body = ErrorBody {
            error: "unsupported_media_type",
            message: "the body must be a WAV file (content type audio/wav, audio/x-wav or \
                      audio/wave) or JSON (application/json)"
                .into(),
        };
        return (StatusCode::UNSUPPORTED_MEDIA_TYPE, Json(body)).into_response();
    };
    match generate_response(&state, &access, query, kind, &headers, body).await {
        Ok(r) => r,
        Err(e) => error_response(&e),
    }
}

/// What a `POST /v1/generate` body is, by its content type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BodyKind {
    Wav,
    Json,
}

fn body_kind(headers: &HeaderMap) -> Option<BodyKind> {
    let media = headers
        .get(header::CONTENT_TYPE)?
        .to_str()
        .ok()?
        .split(';')
        .next()?
        .trim()
        .to_ascii_lowercase();
    match media.as_str() {
        "audio/wav" | "audio/x-wav" | "audio/wave" | "audio/vnd.wave" => Some(BodyKind::Wav),
        "application/json" => Some(BodyKind::Json),
        _ => None,
    }
}

/// The whole body: at most `limit` bytes (a longer one, declared or sent, is refused before
/// the rest is read), within `timeout`.
async fn read_body(
    headers: &HeaderMap,
    body: Body,
    limit: usize,
    timeout: Duration,
) -> Result<Vec<u8>> {
    let too_large = |n: &dyn std::fmt::Display| {
        Error::TooLarge(format!("a body of {n} bytes: at most {limit}"))
    };
    let declared = headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<u64>().ok());
    if let Some(n) = declared.filter(|&n| n > limit as u64) {
        return Err(too_large(&n));
    }
    let read = async {
        let mut stream = body.into_data_stream();
        let mut out = Vec::with_capacity(declared.unwrap_or(0) as usize);
        while let Some(chunk) = stream.next().await {
            let chunk =
                chunk.map_err(|e| Error::invalid(format!("the body could not be read: {e}")))?;
            if out.len() + chunk.len() > limit {
                return Err(too_large(&format!("more than {limit}")));
            }
            out.extend_from_slice(&chunk);
        }
        Ok(out)
    };
    tokio::time::timeout(timeout, read).await.map_err(|_| {
        Error::TimedOut(format!(
            "the body did not arrive within {} s",
            timeout.as_secs_f64()
        ))
    })?
}

async fn generate_response(
    state: &Arc<AppState>,
    access: &Access,
    query: std::result::Result<Query<GenerateQuery>, QueryRejection>,
    kind: BodyKind,
    headers: &HeaderMap,
    body: Body,
) -> Result<Response> {
    let Query(query) =
        query.map_err(|e| Error::invalid(format!("the query: {}", e.body_text())))?;
    let l = &state.limits;
    let body = read_body(headers, body, l.max_message_bytes, l.body_timeout).await?;
    let file = match query.format.as_deref() {
        None | Some("bvh") => Some(OutputKind::Bvh),
        Some("glb") => Some(OutputKind::Glb),
        Some("npz") => Some(OutputKind::Npz),
        Some("json") => None,
        Some(other) => {
            return Err(Error::invalid(format!(
                "format {}: bvh, glb, npz or json",
                crate::error::echo(other)
            )))
        }
    };
    let job = if kind == BodyKind::Json {
        if query.database.is_some()
            || query.seed.is_some()
            || query.frame_format.is_some()
            || query.target.is_some()
        {
            return Err(Error::invalid(
                "with a JSON body, database, seed, frameFormat and target go in the body",
            ));
        }
        let b: GenerateBody = serde_json::from_slice(&body)
            .map_err(|e| Error::invalid(format!("a bad JSON body: {e}")))?;
        GenerateJob {
            database: b.database,
            wav: base64_decode(&b.wav)?,
            words: b
                .words
                .into_iter()
                .map(|w| convert::word(w.into()))
                .collect(),
            seed: b.seed,
            controls: convert::controls(b.controls.map(Into::into)),
            frames: convert::frame_format(messages::frame_format(&b.frame_format)?)?,
            file,
            target: b.target,
        }
    } else {
        let frames = query.frame_format.map(EnumValue::Name);
        GenerateJob {
            database: query.database.unwrap_or_default(),
            wav: body,
            words: Vec::new(),
            seed: query.seed.unwrap_or(0),
            controls: convert::controls(None),
            frames: convert::frame_format(messages::frame_format(&frames)?)?,
            file,
            target: query.target.unwrap_or_default(),
        }
    };
    let mut result = generate(state, access, job, "http").await?;
    if let Some(bytes) = result.file.take() {
        let content_type = match file {
            Some(OutputKind::Glb) => "model/gltf-binary",
            Some(OutputKind::Npz) => "application/octet-stream",
            _ => "text/plain; charset=utf-8",
        };
        return Ok(([(header::CONTENT_TYPE, content_type)], bytes).into_response());
    }
    let joints = result
        .joints
        .iter()
        .map(|j| messages::JointJson::from(convert::joint(j)))
        .collect();
    let steps = convert::generated_steps(&result)
        .into_iter()
        .map(StepJson::from)
        .collect();
    Ok(Json(GenerateJsonResponse {
        database: result.database,
        target: result.target,
        joints,
        fps: result.fps,
        frames: result.total_frames,
        steps,
    })
    .into_response())
}

/// Base64 as proto3 JSON allows it: the standard or URL-safe alphabet, padded or not.
fn base64_decode(text: &str) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in text.bytes().filter(|c| !c.is_ascii_whitespace()) {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => break,
            _ => {
                return Err(Error::invalid(format!(
                    "wav: {:?} is not a base64 character",
                    c as char
                )))
            }
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::base64_decode;

    #[test]
    fn base64_in_both_alphabets_with_or_without_padding() {
        for (text, want) in [
            ("aGVsbG8=", &b"hello"[..]),
            ("aGVsbG8", b"hello"),
            ("////", &[255, 255, 255]),
            ("____", &[255, 255, 255]),
            ("", b""),
        ] {
            assert_eq!(base64_decode(text).ok().as_deref(), Some(want), "{text}");
        }
        assert!(base64_decode("a*b").is_err());
    }
}
