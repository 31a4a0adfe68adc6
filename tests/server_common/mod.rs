//! Shared by the `server_*` integration tests: the release binary started as a child process
//! on ports 0 (killed on drop), a small HTTP/1.1 client, a synthetic speaker take and the codes
//! offline `generate` gives for it in-process.
#![allow(dead_code)]

use qpgesture::corpus::{read_wav, Word};
use qpgesture::database::default_path;
use qpgesture::engine::{self, OfflineConfig, Speech};
use qpgesture::models::{default_dir, ModelSet, SessionConfig};
use qpgesture::stream::{ControlsRequest, ServedDatabase};
use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;
use tokio::io::{AsyncReadExt, AsyncWriteExt};

/// False, with a note, when setup has not made the default database and text encoder.
pub fn setup_present() -> bool {
    super::speech_common::defaults_present()
}

/// `qpgesture serve` on 127.0.0.1 port 0, started and ready.
pub struct Server {
    child: Child,
    pub grpc: SocketAddr,
    pub http: SocketAddr,
}

impl Server {
    /// Starts the server with `extra` flags and waits for its `qpgesture serving:` line.
    pub fn start(extra: &[&str]) -> Server {
        let mut child = Command::new(env!("CARGO_BIN_EXE_qpgesture"))
            .args([
                "serve",
                "--grpc-addr",
                "127.0.0.1:0",
                "--http-addr",
                "127.0.0.1:0",
            ])
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start qpgesture serve");
        let stdout = child.stdout.take().expect("stdout");
        let (tx, rx) = mpsc::channel();
        // Reads the ready line, then keeps the pipe drained.
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if let Some(rest) = line.strip_prefix("qpgesture serving: ") {
                    let _ = tx.send(rest.to_string());
                }
            }
        });
        let line = match rx.recv_timeout(Duration::from_secs(180)) {
            Ok(line) => line,
            Err(e) => {
                let _ = child.kill();
                panic!("the server printed no ready line: {e}");
            }
        };
        let addr = |key: &str| -> SocketAddr {
            line.split_whitespace()
                .find_map(|kv| kv.strip_prefix(key))
                .and_then(|a| a.parse().ok())
                .unwrap_or_else(|| panic!("no {key} in {line:?}"))
        };
        Server {
            grpc: addr("grpc="),
            http: addr("http="),
            child,
        }
    }

    pub fn ws_url(&self, path: &str) -> String {
        format!("ws://{}{path}", self.http)
    }

    /// The value of an unlabelled metric, such as `qpgesture_active_streams`.
    pub async fn metric(&self, name: &str) -> f64 {
        let r = http(self.http, "GET", "/metrics", None, b"").await;
        assert_eq!(r.status, 200);
        let text = r.text();
        text.lines()
            .find_map(|l| l.strip_prefix(name)?.strip_prefix(' ')?.trim().parse().ok())
            .unwrap_or_else(|| panic!("no {name} in /metrics:\n{text}"))
    }

    /// Polls `/metrics` until `name` is `value`, for at most `within`.
    pub async fn wait_metric(&self, name: &str, value: f64, within: Duration) -> f64 {
        let start = std::time::Instant::now();
        loop {
            let v = self.metric(name).await;
            if v == value || start.elapsed() > within {
                return v;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }
}

impl Server {
    /// Sends SIGTERM (the server drains its streams, then exits).
    pub fn terminate(&self) {
        let status = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .expect("kill");
        assert!(status.success());
    }

    /// Waits for the process to exit, for at most `within`; its exit status.
    pub fn wait_exit(&mut self, within: Duration) -> Option<std::process::ExitStatus> {
        let start = std::time::Instant::now();
        while start.elapsed() < within {
            if let Ok(Some(s)) = self.child.try_wait() {
                return Some(s);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        None
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

pub struct HttpResponse {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl HttpResponse {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }

    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }

    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("not JSON ({e}): {}", self.text()))
    }
}

/// One HTTP/1.1 request with `Connection: close`; the body is read to the end of the stream.
pub async fn http(
    addr: SocketAddr,
    method: &str,
    path: &str,
    content_type: Option<&str>,
    body: &[u8],
) -> HttpResponse {
    let mut s = tokio::net::TcpStream::connect(addr).await.expect("connect");
    let mut head = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\nContent-Length: {}\r\n",
        body.len()
    );
    if let Some(t) = content_type {
        head.push_str(&format!("Content-Type: {t}\r\n"));
    }
    head.push_str("\r\n");
    // A server may answer (413, 415, 401) from the head and close before the body is written,
    // as HTTP/1.1 allows; the client then reads the answer that is already on its way.
    if let Err(e) = s.write_all(head.as_bytes()).await {
        assert!(closed_early(&e), "write: {e}");
    }
    if let Err(e) = s.write_all(body).await {
        assert!(closed_early(&e), "write: {e}");
    }
    let mut raw = Vec::new();
    if let Err(e) = s.read_to_end(&mut raw).await {
        assert!(closed_early(&e) && !raw.is_empty(), "read: {e}");
    }
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("a response head");
    let head = String::from_utf8_lossy(&raw[..split]).into_owned();
    let mut lines = head.lines();
    let status = lines
        .next()
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|c| c.parse().ok())
        .expect("a status line");
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect();
    let mut body = raw[split + 4..].to_vec();
    let chunked = headers
        .iter()
        .any(|(k, v)| k.eq_ignore_ascii_case("transfer-encoding") && v.contains("chunked"));
    if chunked {
        body = dechunk(&body);
    }
    HttpResponse {
        status,
        headers,
        body,
    }
}

/// The peer closed (or reset) the connection: what a server that answered early does.
fn closed_early(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::BrokenPipe | std::io::ErrorKind::ConnectionReset
    )
}

fn dechunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    while let Some(eol) = b.windows(2).position(|w| w == b"\r\n") {
        let size = usize::from_str_radix(String::from_utf8_lossy(&b[..eol]).trim(), 16)
            .expect("a chunk size");
        if size == 0 {
            break;
        }
        out.extend_from_slice(&b[eol + 2..eol + 2 + size]);
        b = &b[eol + 2 + size + 2..];
    }
    out
}

/// A synthetic speaker take (speaker seed 5): its WAV, 16 kHz samples, raw 16-bit samples and
/// words.
pub struct Take {
    pub wav: PathBuf,
    pub samples: Vec<f32>,
    pub pcm16: Vec<i16>,
    pub words: Vec<Word>,
    pub seconds: f64,
    _tmp: tempfile::TempDir,
}

impl Take {
    pub fn make(seconds: f64) -> Take {
        let tmp = tempfile::tempdir().expect("tempdir");
        let (wav, words) = super::speech_common::synthetic_take(tmp.path(), 5, seconds);
        let (samples, info) = read_wav(&wav).expect("wav");
        assert_eq!((info.sample_rate, info.channels), (16_000, 1));
        let mut reader = hound::WavReader::open(&wav).expect("wav");
        assert_eq!(reader.spec().bits_per_sample, 16);
        let pcm16 = reader
            .samples::<i16>()
            .collect::<Result<Vec<_>, _>>()
            .expect("samples");
        Take {
            seconds: info.duration(),
            wav,
            samples,
            pcm16,
            words,
            _tmp: tmp,
        }
    }

    pub fn wav_bytes(&self) -> Vec<u8> {
        std::fs::read(&self.wav).expect("wav")
    }
}

/// What offline `generate` gives in-process, with the server's default database and models.
pub struct Expected {
    pub codes: Vec<[u32; 4]>,
    pub frames: usize,
}

/// `words`: `None` for audio only.
pub fn expected(take: &Take, words: bool, seed: u64) -> Expected {
    let models = ModelSet::load(default_dir(), &SessionConfig::default()).expect("models");
    let served = ServedDatabase::load("default", &default_path(), models).expect("database");
    let db = served.database();
    let controls = ControlsRequest::default()
        .to_controls(seed, &db.header().joints)
        .expect("controls");
    let speech = Speech {
        samples: take.samples.clone(),
        seconds: take.seconds,
        words: if words {
            take.words.clone()
        } else {
            Vec::new()
        },
    };
    let config = OfflineConfig {
        controls,
        ..OfflineConfig::default()
    };
    let g = engine::generate(db, &served.models, &speech, &config).expect("generate");
    Expected {
        codes: g.steps.iter().map(|s| s.choice.codes).collect(),
        frames: g.frames.len(),
    }
}

/// A WebSocket client connection to the server.
pub type Ws =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

/// The server's text messages (as JSON) until it closes the WebSocket, and its close code;
/// within 120 s.
pub async fn read_until_close(ws: &mut Ws) -> (Vec<serde_json::Value>, Option<u16>) {
    use futures::StreamExt;
    use tokio_tungstenite::tungstenite::Message;
    let mut messages = Vec::new();
    let read = async {
        while let Some(m) = ws.next().await {
            match m.expect("read") {
                Message::Text(t) => messages.push(serde_json::from_str(t.as_str()).expect("JSON")),
                Message::Close(frame) => return frame.map(|f| u16::from(f.code)),
                _ => {}
            }
        }
        None
    };
    let close = tokio::time::timeout(Duration::from_secs(120), read)
        .await
        .expect("the server closed the stream in time");
    (messages, close)
}
