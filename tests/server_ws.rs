//! The WebSocket stream at `/v1/stream` against the release binary on port
//! 0: a stream of a synthetic take in 100 ms binary frames with its words gets the header,
//! every step and the end, with offline `generate`'s codes; bad input gets an error message
//! and its close code while a healthy stream on the same server finishes; a client that leaves
//! frees its place. Skipped with a note when setup has not made the default models.

mod server_common;
mod skip;
mod speech_common;

use futures::{SinkExt, StreamExt};
use serde_json::{json, Value};
use server_common::{expected, read_until_close, setup_present, Server, Take, Ws};
use std::time::Duration;
use tokio_tungstenite::tungstenite::Message;

const SEED: u64 = 11;

async fn connect(server: &Server) -> Ws {
    let (ws, _) = tokio_tungstenite::connect_async(server.ws_url("/v1/stream"))
        .await
        .expect("WebSocket connect");
    ws
}

async fn send_json(ws: &mut Ws, v: Value) {
    ws.send(Message::text(v.to_string())).await.expect("send");
}

/// What the server sent until its close frame, and the close code.
struct Received {
    messages: Vec<Value>,
    close: Option<u16>,
}

impl Received {
    fn types(&self) -> Vec<&str> {
        self.messages
            .iter()
            .map(|m| m["type"].as_str().unwrap_or("?"))
            .collect()
    }

    fn last(&self) -> &Value {
        self.messages.last().expect("a message")
    }
}

async fn receive(ws: &mut Ws) -> Received {
    let (messages, close) = read_until_close(ws).await;
    Received { messages, close }
}

fn config(encoding: &str, frame_format: &str) -> Value {
    json!({
        "type": "config",
        "sampleRate": 16000,
        "encoding": encoding,
        "channels": 1,
        "frameFormat": frame_format,
        "seed": SEED.to_string(),
        "latency": {"wordWaitMs": 5000},
    })
}

/// Streams `take` (words first, then 100 ms frames, `pause` between them) and reads the answer.
async fn stream_take(server: &Server, take: &Take, encoding: &str, pause: Duration) -> Received {
    let mut ws = connect(server).await;
    send_json(&mut ws, config(encoding, "FRAME_FORMAT_MATRICES")).await;
    for w in &take.words {
        send_json(
            &mut ws,
            json!({"type": "word", "text": w.text, "start": w.start, "end": w.end}),
        )
        .await;
    }
    let bytes: Vec<u8> = if encoding == "PCM_S16LE" {
        take.pcm16.iter().flat_map(|s| s.to_le_bytes()).collect()
    } else {
        take.samples.iter().flat_map(|s| s.to_le_bytes()).collect()
    };
    let frame = if encoding == "PCM_S16LE" { 3200 } else { 6400 };
    for chunk in bytes.chunks(frame) {
        ws.send(Message::binary(chunk.to_vec()))
            .await
            .expect("audio");
        if !pause.is_zero() {
            tokio::time::sleep(pause).await;
        }
    }
    send_json(&mut ws, json!({"type": "end"})).await;
    receive(&mut ws).await
}

/// A whole stream: header, steps 0.. in order with the expected codes and every frame, end.
fn check_stream(r: &Received, want: &server_common::Expected) {
    let types = r.types();
    assert_eq!(types.first(), Some(&"header"), "{types:?}");
    assert_eq!(types.last(), Some(&"end"), "{types:?}");
    assert_eq!(r.close, Some(1000));
    let header = &r.messages[0];
    assert_eq!(header["database"], "default");
    assert_eq!(header["fps"], 60.0);
    assert_eq!(header["stepCodes"], 4);
    assert!(header["skeletonBvh"]
        .as_str()
        .is_some_and(|b| b.starts_with("HIERARCHY")));
    let mut codes = Vec::new();
    let mut frames = 0;
    for m in r.messages.iter().filter(|m| m["type"] == "step") {
        assert_eq!(m["index"], codes.len() as u64);
        assert_eq!(m["firstFrame"], 32 * codes.len() as u64);
        assert_eq!(m["framesStart"], frames as u64);
        let c: Vec<u32> = serde_json::from_value(m["codes"].clone()).expect("codes");
        codes.push(<[u32; 4]>::try_from(c).expect("4 codes"));
        let f = m["frames"].as_array().expect("frames");
        assert!(f
            .iter()
            .all(|f| f.as_array().is_some_and(|v| v.len() == 135)));
        frames += f.len();
        assert!(m["timings"]["latencyUs"].is_u64(), "{}", m["timings"]);
        assert!(m["modality"].is_string() && m["candidates"].is_array());
    }
    let end = r.last();
    assert_eq!(end["steps"], codes.len() as u64);
    assert_eq!(end["totalFrames"], want.frames as u64);
    assert_eq!(end["framesStart"], frames as u64);
    frames += end["frames"].as_array().expect("end frames").len();
    assert_eq!(frames, want.frames, "every frame once");
    assert_eq!(codes, want.codes, "the codes of offline generate");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn a_websocket_stream_gives_the_codes_of_generate() {
    if !setup_present() {
        return;
    }
    let take = Take::make(10.0);
    let want = expected(&take, true, SEED);
    assert!(want.codes.len() >= 10);
    let server = Server::start(&[]);
    let (s16, f32le) = tokio::join!(
        stream_take(&server, &take, "PCM_S16LE", Duration::ZERO),
        stream_take(&server, &take, "PCM_F32LE", Duration::ZERO),
    );
    check_stream(&s16, &want);
    check_stream(&f32le, &want);
    let words = s16.last()["words"].as_u64();
    assert_eq!(words, Some(take.words.len() as u64));
}

/// Sends `frames` and returns what the server answered.
async fn bad(server: &Server, frames: Vec<Message>) -> Received {
    let mut ws = connect(server).await;
    for f in frames {
        // The server may already have closed: what it sent is what counts.
        if ws.send(f).await.is_err() {
            break;
        }
    }
    receive(&mut ws).await
}

fn text(v: Value) -> Message {
    Message::text(v.to_string())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn bad_input_gets_its_error_and_close_code_and_harms_no_other_stream() {
    if !setup_present() {
        return;
    }
    let take = Take::make(8.0);
    let want = expected(&take, true, SEED);
    let server = Server::start(&["--max-message-bytes", "65536"]);
    let good = config("PCM_S16LE", "FRAME_FORMAT_MATRICES");
    let healthy = stream_take(&server, &take, "PCM_S16LE", Duration::from_millis(15));
    let cases = async {
        let mut unknown_db = good.clone();
        unknown_db["database"] = json!("nope");
        let mut rate0 = good.clone();
        rate0["sampleRate"] = json!(0);
        let mut unknown_field = good.clone();
        unknown_field["sample_rate"] = json!(16000);
        let cases: Vec<(&str, Vec<Message>, &str, u16)> = vec![
            (
                "audio before config",
                vec![Message::binary(vec![0; 3200])],
                "invalid_input",
                1007,
            ),
            (
                "a second config",
                vec![text(good.clone()), text(good.clone())],
                "invalid_input",
                1007,
            ),
            (
                "an unknown database",
                vec![text(unknown_db)],
                "not_found",
                1008,
            ),
            ("sample rate 0", vec![text(rate0)], "invalid_input", 1007),
            (
                "an odd byte count for 16-bit audio",
                vec![text(good.clone()), Message::binary(vec![0; 3201])],
                "invalid_input",
                1007,
            ),
            (
                "a text frame that is not JSON",
                vec![Message::text("hello")],
                "invalid_input",
                1007,
            ),
            (
                "an unknown config field",
                vec![text(unknown_field)],
                "invalid_input",
                1007,
            ),
            (
                "an oversized message",
                vec![text(good.clone()), Message::binary(vec![0; 100_000])],
                "too_large",
                1009,
            ),
        ];
        for (what, frames, code, close) in cases {
            eprintln!("case: {what}");
            let r = bad(&server, frames).await;
            let last = r.last();
            assert_eq!(last["type"], "error", "{what}: {:?}", r.messages);
            assert_eq!(last["code"], code, "{what}: {last}");
            assert!(last["message"].as_str().is_some_and(|m| !m.is_empty()));
            assert_eq!(r.close, Some(close), "{what}: {last}");
            eprintln!("{what}: {}", last["message"]);
        }
    };
    let (healthy, ()) = tokio::join!(healthy, cases);
    check_stream(&healthy, &want);
    assert_eq!(
        server
            .wait_metric("qpgesture_active_streams", 0.0, Duration::from_secs(5))
            .await,
        0.0
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn a_client_that_leaves_frees_its_place_and_a_full_server_answers_429() {
    if !setup_present() {
        return;
    }
    let take = Take::make(8.0);
    let server = Server::start(&["--max-streams", "1"]);
    let mut ws = connect(&server).await;
    send_json(&mut ws, config("PCM_F32LE", "FRAME_FORMAT_NONE")).await;
    let header = ws.next().await.expect("header").expect("header");
    assert!(header.to_text().is_ok_and(|t| t.contains("\"header\"")));
    let bytes: Vec<u8> = take.samples[..32_000]
        .iter()
        .flat_map(|s| s.to_le_bytes())
        .collect();
    for chunk in bytes.chunks(6400) {
        ws.send(Message::binary(chunk.to_vec()))
            .await
            .expect("audio");
    }
    assert_eq!(server.metric("qpgesture_active_streams").await, 1.0);

    match tokio_tungstenite::connect_async(server.ws_url("/v1/stream")).await {
        Err(tokio_tungstenite::tungstenite::Error::Http(r)) => {
            assert_eq!(r.status().as_u16(), 429);
            let body = r.body().as_deref().map(String::from_utf8_lossy);
            assert!(
                body.as_ref().is_some_and(|b| b.contains("exhausted")),
                "{body:?}"
            );
        }
        other => panic!("a second stream on a full server: {:?}", other.map(|_| ())),
    }

    // Gone without a close frame, mid-stream.
    drop(ws);
    let active = server
        .wait_metric("qpgesture_active_streams", 0.0, Duration::from_secs(5))
        .await;
    assert_eq!(active, 0.0, "the session was not freed");
    let mut again = connect(&server).await;
    send_json(&mut again, json!({"type": "end"})).await;
    let r = receive(&mut again).await;
    assert_eq!(r.last()["code"], "invalid_input");
    assert_eq!(r.close, Some(1007));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn sigterm_ends_a_running_stream_with_unavailable_and_1013_within_the_grace() {
    if !setup_present() {
        return;
    }
    let take = Take::make(8.0);
    let mut server = Server::start(&["--shutdown-grace-seconds", "1"]);
    let mut ws = connect(&server).await;
    send_json(&mut ws, config("PCM_F32LE", "FRAME_FORMAT_NONE")).await;
    let bytes: Vec<u8> = take.samples[..32_000]
        .iter()
        .flat_map(|s| s.to_le_bytes())
        .collect();
    for chunk in bytes.chunks(6400) {
        ws.send(Message::binary(chunk.to_vec()))
            .await
            .expect("audio");
    }
    assert_eq!(server.metric("qpgesture_active_streams").await, 1.0);
    let start = std::time::Instant::now();
    server.terminate();
    let r = receive(&mut ws).await;
    let waited = start.elapsed();
    assert_eq!(r.types().first(), Some(&"header"));
    assert_eq!(r.last()["type"], "error", "{:?}", r.types());
    assert_eq!(r.last()["code"], "unavailable", "{}", r.last());
    assert_eq!(r.close, Some(1013));
    assert!(
        waited >= Duration::from_millis(800) && waited < Duration::from_secs(4),
        "ended after {waited:?} with a grace of 1 s"
    );
    let status = server.wait_exit(Duration::from_secs(10));
    assert!(status.is_some_and(|s| s.success()), "{status:?}");
}
