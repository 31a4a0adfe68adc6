//! A hostile client against the release binary, at the level of bytes on the wire, while a
//! healthy real-time WebSocket stream runs on the same server and gets its end: frames that
//! break the WebSocket protocol close with 1002 (1007 for text that is not UTF-8), a reader too
//! slow gets a 1013 close with its reason, connections that never finish their HTTP/1 headers
//! or HTTP/2 preface are closed, and `POST /v1/generate` answers 413 for a body over the limit
//! and 400 for non-finite samples. Skipped with a note when setup has not made the default
//! models.

mod server_common;
mod skip;
mod speech_common;

use futures::{SinkExt, StreamExt};
use serde_json::{json, Value};
use server_common::{http, setup_present, Server, Take};
use std::time::Duration;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio_tungstenite::tungstenite::Message;

/// The flags of every server here: a short header deadline and slow-reader wait, a small queue.
const FLAGS: &[&str] = &[
    "--header-timeout-seconds",
    "2",
    "--slow-reader-seconds",
    "1",
    "--output-queue",
    "4",
    "--max-message-bytes",
    "1000000",
];

fn config(frame_format: &str) -> Value {
    json!({
        "type": "config", "sampleRate": 16000, "encoding": "PCM_S16LE", "channels": 1,
        "frameFormat": frame_format, "latency": {"wordWaitMs": 0},
    })
}

fn pcm(take: &Take) -> Vec<u8> {
    take.pcm16.iter().flat_map(|s| s.to_le_bytes()).collect()
}

/// A real-time stream of `take` over WebSocket in 100 ms frames: its message types and close
/// code.
async fn healthy(server: &Server, take: &Take) -> (Vec<String>, Option<u16>) {
    let (mut ws, _) = tokio_tungstenite::connect_async(server.ws_url("/v1/stream"))
        .await
        .expect("connect");
    ws.send(Message::text(config("FRAME_FORMAT_NONE").to_string()))
        .await
        .expect("config");
    let bytes = pcm(take);
    let (mut sink, mut source) = ws.split();
    let send = async move {
        for chunk in bytes.chunks(3200) {
            sink.send(Message::binary(chunk.to_vec()))
                .await
                .expect("audio");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        sink.send(Message::text(json!({"type": "end"}).to_string()))
            .await
            .expect("end");
        sink
    };
    let read = async {
        let mut types = Vec::new();
        while let Some(m) = source.next().await {
            match m.expect("read") {
                Message::Text(t) => {
                    let v: Value = serde_json::from_str(t.as_str()).expect("JSON");
                    types.push(v["type"].as_str().unwrap_or("?").to_string());
                }
                Message::Close(f) => return (types, f.map(|f| u16::from(f.code))),
                _ => {}
            }
        }
        (types, None)
    };
    let (_, got) =
        tokio::time::timeout(Duration::from_secs(120), async { tokio::join!(send, read) })
            .await
            .expect("the healthy stream ended in time");
    got
}

fn check_healthy((types, close): (Vec<String>, Option<u16>)) {
    assert_eq!(close, Some(1000), "{types:?}");
    assert_eq!(types.first().map(String::as_str), Some("header"));
    assert_eq!(types.last().map(String::as_str), Some("end"));
    assert!(
        types.iter().filter(|t| *t == "step").count() >= 8,
        "{types:?}"
    );
}

/// A WebSocket opened by hand over TCP, so that frames no library would send can be.
async fn raw_ws(server: &Server) -> TcpStream {
    let mut s = TcpStream::connect(server.http).await.expect("connect");
    let head = format!(
        "GET /v1/stream HTTP/1.1\r\nHost: {}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n",
        server.http
    );
    s.write_all(head.as_bytes()).await.expect("upgrade");
    let mut got = Vec::new();
    while !got.ends_with(b"\r\n\r\n") {
        let mut b = [0u8; 1];
        s.read_exact(&mut b).await.expect("the upgrade answer");
        got.push(b[0]);
    }
    assert!(
        got.starts_with(b"HTTP/1.1 101"),
        "{}",
        String::from_utf8_lossy(&got)
    );
    s
}

/// One masked client frame: `first` is the FIN/RSV/opcode byte.
fn frame(first: u8, payload: &[u8]) -> Vec<u8> {
    let mask = [1u8, 2, 3, 4];
    let mut f = vec![first];
    match u16::try_from(payload.len()) {
        Ok(n) if n < 126 => f.push(0x80 | n as u8),
        Ok(n) => {
            f.push(0x80 | 126);
            f.extend_from_slice(&n.to_be_bytes());
        }
        Err(_) => panic!("a test frame over 64 KiB"),
    }
    f.extend_from_slice(&mask);
    f.extend(payload.iter().enumerate().map(|(i, b)| b ^ mask[i % 4]));
    f
}

/// Reads server frames until its close frame; its code and reason.
async fn close_of(s: &mut TcpStream) -> Option<(u16, String)> {
    let read = async {
        loop {
            let mut h = [0u8; 2];
            s.read_exact(&mut h).await.ok()?;
            let mut len = u64::from(h[1] & 0x7f);
            if len == 126 {
                let mut b = [0u8; 2];
                s.read_exact(&mut b).await.ok()?;
                len = u64::from(u16::from_be_bytes(b));
            } else if len == 127 {
                let mut b = [0u8; 8];
                s.read_exact(&mut b).await.ok()?;
                len = u64::from_be_bytes(b);
            }
            let mut payload = vec![0u8; len as usize];
            s.read_exact(&mut payload).await.ok()?;
            if h[0] & 0x0f == 0x8 && payload.len() >= 2 {
                let code = u16::from_be_bytes([payload[0], payload[1]]);
                return Some((code, String::from_utf8_lossy(&payload[2..]).into_owned()));
            }
        }
    };
    tokio::time::timeout(Duration::from_secs(30), read)
        .await
        .expect("the server closed in time")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn websocket_protocol_errors_close_with_1002_or_1007_not_1013() {
    if !setup_present() {
        return;
    }
    let take = Take::make(8.0);
    let server = Server::start(FLAGS);
    let config = config("FRAME_FORMAT_NONE").to_string();
    let hostile = async {
        for (what, bad, want) in [
            ("reserved bits", frame(0x80 | 0x40 | 0x1, b"{}"), 1002),
            ("an unknown opcode", frame(0x80 | 0x3, b"x"), 1002),
            (
                "a text frame that is not UTF-8",
                frame(0x81, &[0xff, 0xfe, 0x41]),
                1007,
            ),
        ] {
            let mut s = raw_ws(&server).await;
            s.write_all(&frame(0x81, config.as_bytes()))
                .await
                .expect("the config");
            s.write_all(&bad).await.expect("the bad frame");
            let got = close_of(&mut s).await;
            let (code, reason) = got.unwrap_or_else(|| panic!("{what}: no close frame"));
            assert_eq!(code, want, "{what}: {reason}");
            assert!(!reason.is_empty(), "{what}: a close without a reason");
        }
    };
    let (_, h) = tokio::join!(hostile, healthy(&server, &take));
    check_healthy(h);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn a_websocket_reader_too_slow_gets_a_1013_close_with_its_reason() {
    if !setup_present() {
        return;
    }
    let take = Take::make(8.0);
    let server = Server::start(FLAGS);
    let hostile = async {
        // A client that takes in little: a small receive buffer, and it stops reading.
        let socket = tokio::net::TcpSocket::new_v4().expect("socket");
        socket.set_recv_buffer_size(4096).expect("buffer");
        let tcp = socket.connect(server.http).await.expect("connect");
        let (mut ws, _) = tokio_tungstenite::client_async(server.ws_url("/v1/stream"), tcp)
            .await
            .expect("upgrade");
        ws.send(Message::text(
            config("FRAME_FORMAT_QUATERNIONS").to_string(),
        ))
        .await
        .expect("config");
        let bytes = pcm(&take);
        for _ in 0..8 {
            for chunk in bytes.chunks(32000) {
                ws.send(Message::binary(chunk.to_vec()))
                    .await
                    .expect("audio");
            }
        }
        ws.send(Message::text(json!({"type": "end"}).to_string()))
            .await
            .expect("end");
        tokio::time::sleep(Duration::from_secs(6)).await;
        let mut last = None;
        let read = async {
            while let Some(m) = ws.next().await {
                match m {
                    Ok(Message::Text(t)) => last = Some(t.as_str().to_string()),
                    Ok(Message::Close(f)) => {
                        return f.map(|f| (u16::from(f.code), f.reason.as_str().to_string()))
                    }
                    Ok(_) => {}
                    Err(e) => panic!("no close frame: {e}"),
                }
            }
            None
        };
        let close = tokio::time::timeout(Duration::from_secs(60), read)
            .await
            .expect("the server closed in time");
        let (code, reason) = close.expect("a close frame");
        assert_eq!(code, 1013, "{reason}");
        assert!(reason.contains("too slowly"), "{reason}");
        let last: Value = serde_json::from_str(&last.expect("an error message")).expect("JSON");
        assert_eq!(last["type"], "error", "{last}");
        assert_eq!(last["code"], "exhausted", "{last}");
    };
    let (_, h) = tokio::join!(hostile, healthy(&server, &take));
    check_healthy(h);
}

/// Whether the server closes `s` within `within` (reads until EOF or a reset).
async fn closed_within(s: &mut TcpStream, within: Duration) -> bool {
    let read = async {
        let mut buf = [0u8; 1024];
        loop {
            match s.read(&mut buf).await {
                Ok(0) | Err(_) => return,
                Ok(_) => {}
            }
        }
    };
    tokio::time::timeout(within, read).await.is_ok()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn connections_that_never_finish_their_headers_or_preface_are_closed() {
    if !setup_present() {
        return;
    }
    let take = Take::make(8.0);
    let server = Server::start(FLAGS);
    let hostile = async {
        // Half an HTTP/1 request head; nothing at all; half an HTTP/2 preface.
        let mut half_head = TcpStream::connect(server.http).await.expect("connect");
        half_head
            .write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
            .await
            .expect("write");
        let mut silent = TcpStream::connect(server.http).await.expect("connect");
        let mut half_preface = TcpStream::connect(server.grpc).await.expect("connect");
        half_preface
            .write_all(b"PRI * HTTP/2.0\r\n")
            .await
            .expect("write");
        let mut silent_grpc = TcpStream::connect(server.grpc).await.expect("connect");
        let within = Duration::from_secs(20);
        assert!(closed_within(&mut half_head, within).await, "HTTP/1 head");
        assert!(closed_within(&mut silent, within).await, "silent HTTP");
        assert!(
            closed_within(&mut half_preface, within).await,
            "HTTP/2 preface"
        );
        assert!(closed_within(&mut silent_grpc, within).await, "silent gRPC");
    };
    let (_, h) = tokio::join!(hostile, healthy(&server, &take));
    check_healthy(h);
    // The server still answers.
    assert_eq!(
        http(server.http, "GET", "/healthz", None, b"").await.status,
        200
    );
}

/// A mono 32-bit float WAV of `samples` at 16 kHz.
fn float_wav(samples: &[f32]) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 16_000,
        bits_per_sample: 32,
        sample_format: hound::SampleFormat::Float,
    };
    let mut w = hound::WavWriter::new(&mut out, spec).expect("wav");
    for &s in samples {
        w.write_sample(s).expect("sample");
    }
    w.finalize().expect("finalize");
    out.into_inner()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn generate_answers_413_over_the_limit_and_400_for_non_finite_samples() {
    if !setup_present() {
        return;
    }
    let take = Take::make(8.0);
    let server = Server::start(FLAGS);
    let a = server.http;
    let hostile = async {
        let big = vec![0u8; 1_000_001];
        let r = http(a, "POST", "/v1/generate", Some("audio/wav"), &big).await;
        assert_eq!(r.status, 413, "{}", r.text());
        assert_eq!(r.json()["error"], "too_large");
        for bad in [f32::NAN, f32::INFINITY] {
            let mut samples = vec![0.0f32; 16_000];
            samples[8000] = bad;
            let r = http(
                a,
                "POST",
                "/v1/generate",
                Some("audio/wav"),
                &float_wav(&samples),
            )
            .await;
            assert_eq!(r.status, 400, "{bad}: {}", r.text());
            assert!(r.text().contains("not a finite number"), "{}", r.text());
        }
        // A WAV at 1 Hz: refused from its header, before anything is resampled.
        let mut w = std::io::Cursor::new(Vec::new());
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: 1,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let mut writer = hound::WavWriter::new(&mut w, spec).expect("wav");
        for _ in 0..3600 {
            writer.write_sample(100i16).expect("sample");
        }
        writer.finalize().expect("finalize");
        let r = http(
            a,
            "POST",
            "/v1/generate",
            Some("audio/wav"),
            &w.into_inner(),
        )
        .await;
        assert_eq!(r.status, 400, "{}", r.text());
        assert!(r.text().contains("sample rate 1 Hz"), "{}", r.text());
    };
    let (_, h) = tokio::join!(hostile, healthy(&server, &take));
    check_healthy(h);
}
