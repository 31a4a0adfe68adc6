//! Targets through the real server: a gRPC stream with `target` gives the frames of
//! `generate --target`, the WebSocket and `POST /v1/generate` take a target too, and an
//! unknown target is NOT_FOUND on each. Skipped with a note when setup has not made the
//! default database and text encoder.

mod server_common;
mod skip;
mod speech_common;

use futures::{SinkExt, StreamExt};
use qpgesture::motion::{bvh, Quat};
use qpgesture::server::proto as pb;
use qpgesture::server::proto::gesture_service_client::GestureServiceClient;
use serde_json::{json, Value};
use server_common::{http, read_until_close, Server, Take, Ws};
use std::path::{Path, PathBuf};
use tokio_stream::wrappers::ReceiverStream;
use tokio_tungstenite::tungstenite::Message;

const SEED: u64 = 3;

fn words_file(wav: &Path) -> PathBuf {
    ["TextGrid", "json"]
        .iter()
        .map(|e| wav.with_extension(e))
        .find(|p| p.is_file())
        .expect("the take's words file")
}

/// Every frame of a gRPC stream of `take` with `target`, in order, and its header.
async fn grpc_frames(
    server: &Server,
    take: &Take,
    target: &str,
) -> (pb::StreamHeader, Vec<Vec<f32>>) {
    use pb::stream_request::Event;
    let msg = |e: Event| pb::StreamRequest { event: Some(e) };
    let mut requests = vec![msg(Event::Config(pb::StreamConfig {
        sample_rate: 16_000,
        encoding: pb::AudioEncoding::PcmS16le as i32,
        channels: 1,
        frame_format: pb::FrameFormat::Quaternions as i32,
        seed: SEED,
        target: target.to_string(),
        ..Default::default()
    }))];
    requests.extend(take.words.iter().map(|w| {
        msg(Event::Word(pb::WordEvent {
            text: w.text.clone(),
            start: w.start,
            end: w.end,
        }))
    }));
    let bytes: Vec<u8> = take.pcm16.iter().flat_map(|s| s.to_le_bytes()).collect();
    requests.extend(
        bytes
            .chunks(3200)
            .map(|c| msg(Event::Audio(pb::AudioChunk { data: c.to_vec() }))),
    );
    requests.push(msg(Event::End(pb::EndOfStream {})));
    let (tx, rx) = tokio::sync::mpsc::channel(16);
    tokio::spawn(async move {
        for r in requests {
            if tx.send(r).await.is_err() {
                break;
            }
        }
        tx.closed().await;
    });
    let mut client = GestureServiceClient::connect(format!("http://{}", server.grpc))
        .await
        .expect("connect")
        .max_decoding_message_size(64 << 20);
    let mut responses = client
        .stream_gestures(ReceiverStream::new(rx))
        .await
        .expect("stream")
        .into_inner();
    let (mut header, mut frames) = (None, Vec::new());
    while let Some(r) = responses.message().await.expect("a response") {
        match r.event {
            Some(pb::stream_response::Event::Header(h)) => header = Some(h),
            Some(pb::stream_response::Event::Step(s)) => {
                assert_eq!(s.frames_start as usize, frames.len());
                frames.extend(s.frames.into_iter().map(|f| f.values));
            }
            Some(pb::stream_response::Event::End(e)) => {
                assert_eq!(e.frames_start as usize, frames.len());
                frames.extend(e.frames.into_iter().map(|f| f.values));
            }
            _ => {}
        }
    }
    (header.expect("a header"), frames)
}

/// A gRPC stream's status for a config alone.
async fn grpc_refusal(server: &Server, config: pb::StreamConfig) -> tonic::Status {
    let msg = pb::StreamRequest {
        event: Some(pb::stream_request::Event::Config(config)),
    };
    let mut client = GestureServiceClient::connect(format!("http://{}", server.grpc))
        .await
        .expect("connect");
    let stream = tokio_stream::iter(vec![msg]).chain(tokio_stream::pending());
    match client.stream_gestures(stream).await {
        Err(status) => status,
        Ok(r) => {
            let mut r = r.into_inner();
            loop {
                match r.message().await {
                    Err(status) => return status,
                    Ok(None) => panic!("the stream ended without an error"),
                    Ok(Some(_)) => {}
                }
            }
        }
    }
}

fn generate_bvh(take: &Take, target: &str, out: &Path) -> qpgesture::motion::Motion {
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_qpgesture"))
        .args([
            "generate",
            "--seed",
            &SEED.to_string(),
            "--target",
            target,
            "--audio",
        ])
        .arg(&take.wav)
        .arg("--words")
        .arg(words_file(&take.wav))
        .arg("--out")
        .arg(out)
        .status()
        .expect("generate");
    assert!(status.success());
    bvh::read(out).expect("the BVH").0
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn a_grpc_stream_with_a_target_gives_the_frames_of_generate_target() {
    if !server_common::setup_present() {
        return;
    }
    let server = Server::start(&[]);
    let take = Take::make(8.0);
    let dir = tempfile::tempdir().expect("tempdir");
    for target in ["vrm", "ue5"] {
        let (header, frames) = grpc_frames(&server, &take, target).await;
        assert_eq!(header.target, target);
        let rig = qpgesture::retarget::Rigs::builtin()
            .expect("rigs")
            .get(target)
            .expect("get")
            .expect("rig");
        let names: Vec<&str> = header.joints.iter().map(|j| j.name.as_str()).collect();
        let want: Vec<&str> = rig
            .skeleton
            .joints
            .iter()
            .map(|j| j.name.as_str())
            .collect();
        assert_eq!(names, want);
        assert!(header.joints.iter().all(|j| j.rest_rotation.len() == 4));
        let (rest, _) = bvh::parse(&header.skeleton_bvh, Path::new("header")).expect("rest BVH");
        assert_eq!(rest.skeleton.joints.len(), names.len());
        let motion = generate_bvh(&take, target, &dir.path().join(format!("{target}.bvh")));
        assert_eq!(
            motion.frames.len(),
            frames.len(),
            "{target}: every frame once"
        );
        for (f, (streamed, offline)) in frames.iter().zip(&motion.frames).enumerate() {
            assert_eq!(streamed.len(), 4 * names.len());
            for (j, name) in names.iter().enumerate() {
                let k = motion.skeleton.find(name).expect("the BVH's joint");
                let v = &streamed[4 * j..4 * j + 4];
                let q = Quat::new(v[0] as f64, v[1] as f64, v[2] as f64, v[3] as f64);
                let a = q.angle_between(offline.rotations[k]);
                assert!(a < 1e-3, "{target}: frame {f} {name}: {a}°");
            }
        }
    }
    // An unknown target is NOT_FOUND; a target with matrix frames is refused.
    let config = |target: &str, format: pb::FrameFormat| pb::StreamConfig {
        sample_rate: 16_000,
        encoding: pb::AudioEncoding::PcmS16le as i32,
        frame_format: format as i32,
        target: target.to_string(),
        ..Default::default()
    };
    let status = grpc_refusal(&server, config("maya", pb::FrameFormat::Quaternions)).await;
    assert_eq!(status.code(), tonic::Code::NotFound, "{status:?}");
    assert!(status.message().contains("vrm"), "{}", status.message());
    let status = grpc_refusal(&server, config("vrm", pb::FrameFormat::Matrices)).await;
    assert_eq!(status.code(), tonic::Code::InvalidArgument, "{status:?}");
}

/// Sends `config` (and, when `audio` is not empty, the audio and the end); the server's
/// messages and its close code.
async fn ws_stream(server: &Server, config: Value, audio: &[u8]) -> (Vec<Value>, Option<u16>) {
    let (mut ws, _): (Ws, _) = tokio_tungstenite::connect_async(server.ws_url("/v1/stream"))
        .await
        .expect("connect");
    ws.send(Message::text(config.to_string()))
        .await
        .expect("config");
    if !audio.is_empty() {
        for c in audio.chunks(3200) {
            ws.send(Message::binary(c.to_vec())).await.expect("audio");
        }
        ws.send(Message::text(json!({"type": "end"}).to_string()))
            .await
            .expect("end");
    }
    read_until_close(&mut ws).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn websocket_and_http_take_a_target() {
    if !server_common::setup_present() {
        return;
    }
    let server = Server::start(&[]);
    let take = Take::make(8.0);
    let audio: Vec<u8> = take.pcm16.iter().flat_map(|s| s.to_le_bytes()).collect();
    let config = |target: &str, format: &str| {
        json!({"type": "config", "sampleRate": 16000, "encoding": "PCM_S16LE",
               "frameFormat": format, "withoutWords": true, "target": target})
    };
    let (messages, close) = ws_stream(
        &server,
        config("mixamo", "FRAME_FORMAT_QUATERNIONS"),
        &audio,
    )
    .await;
    assert_eq!(close, Some(1000));
    let header = &messages[0];
    assert_eq!(header["type"], "header");
    assert_eq!(header["target"], "mixamo");
    let joints = header["joints"].as_array().expect("joints");
    assert_eq!(joints[0]["name"], "mixamorig:Hips");
    assert!(joints
        .iter()
        .all(|j| j["restRotation"].as_array().is_some_and(|r| r.len() == 4)));
    let step = messages
        .iter()
        .find(|m| m["type"] == "step" && !m["frames"].as_array().is_some_and(Vec::is_empty));
    let frame = &step.expect("a step with frames")["frames"][0];
    assert_eq!(frame.as_array().map(Vec::len), Some(4 * joints.len()));
    // No target: the header has neither a target nor rest rotations.
    let (messages, _) = ws_stream(&server, config("", "FRAME_FORMAT_NONE"), &audio).await;
    assert!(messages[0].get("target").is_none());
    assert!(messages[0]["joints"][0].get("restRotation").is_none());
    let (messages, close) =
        ws_stream(&server, config("maya", "FRAME_FORMAT_QUATERNIONS"), &[]).await;
    assert_eq!(
        messages.last().map(|m| m["code"].clone()),
        Some(json!("not_found"))
    );
    assert_eq!(close, Some(1008));

    let wav = take.wav_bytes();
    let post = |query: String| {
        let wav = wav.clone();
        let addr = server.http;
        async move {
            http(
                addr,
                "POST",
                &format!("/v1/generate?{query}"),
                Some("audio/wav"),
                &wav,
            )
            .await
        }
    };
    let r = post("target=ue5".into()).await;
    assert_eq!(r.status, 200, "{}", r.text());
    assert!(r.text().contains("JOINT spine_05"));
    let r = post("target=vrm&format=glb".into()).await;
    assert_eq!(
        (r.status, r.header("content-type")),
        (200, Some("model/gltf-binary"))
    );
    assert!(r.body.starts_with(b"glTF"));
    let r = post("target=smplx&format=npz".into()).await;
    assert_eq!(r.status, 200);
    assert!(r.body.starts_with(b"PK"));
    let npz = qpgesture::retarget::npz::Npz::from_bytes(&r.body).expect("npz");
    assert_eq!(npz.get("poses").map(|a| a.shape[1]), Some(165));
    let r = post("target=vrm&format=json&frameFormat=FRAME_FORMAT_QUATERNIONS".into()).await;
    let body = r.json();
    assert_eq!(body["target"], "vrm");
    assert_eq!(body["joints"][0]["name"], "hips");
    let r = post("target=maya".into()).await;
    assert_eq!(
        (r.status, r.json()["error"].clone()),
        (404, json!("not_found"))
    );
    let r = post("format=npz".into()).await;
    assert_eq!(
        r.status,
        400,
        "an .npz needs the smplx target: {}",
        r.text()
    );
    let info = http(server.http, "GET", "/v1/info", None, b"").await.json();
    assert_eq!(
        info["targets"],
        json!(["database", "mixamo", "smplx", "ue5", "vrm"])
    );
}
