//! TLS, API keys and origins against the release binary, with a test CA and certificates made
//! here (rcgen), keys made by `qpgesture keys add`, and real TLS WebSocket and HTTP clients
//! (tokio-rustls, tokio-tungstenite): no key or a wrong key gets 401, a key past its quota 429,
//! a database the key may not use a 1008 close, a foreign page's WebSocket 403; SIGHUP swaps
//! the certificate for new connections while an open stream runs on; with a client CA a
//! client without a certificate is refused; no key appears in the server's log; and a
//! connection stalled before its TLS handshake ends, or after it before its HTTP headers or
//! HTTP/2 preface, is closed.
//! Skipped with a note when setup has not made the default models.

mod skip;
mod speech_common;

use futures::{SinkExt, StreamExt};
use rcgen::{CertificateParams, IsCa, Issuer, KeyPair};
use rustls::pki_types::{CertificateDer, PrivateKeyDer, ServerName};
use serde_json::{json, Value};
use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio_rustls::client::TlsStream;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::http::{HeaderName, HeaderValue};
use tokio_tungstenite::tungstenite::{self, Message};

type Ws = tokio_tungstenite::WebSocketStream<TlsStream<TcpStream>>;

const BIN: &str = env!("CARGO_BIN_EXE_qpgesture");

/// A test CA and the certificates it signs.
struct Pki {
    issuer: Issuer<'static, KeyPair>,
    ca: CertificateDer<'static>,
}

impl Pki {
    fn new() -> Pki {
        let mut params = CertificateParams::new(Vec::<String>::new()).expect("CA params");
        params.is_ca = IsCa::Ca(rcgen::BasicConstraints::Unconstrained);
        let key = KeyPair::generate().expect("CA key");
        let ca = params.self_signed(&key).expect("CA certificate");
        Pki {
            ca: ca.der().clone(),
            issuer: Issuer::new(params, key),
        }
    }

    /// A certificate for `names` and its key, as PEM files under `dir`.
    fn leaf(&self, dir: &Path, stem: &str, names: &[&str]) -> (PathBuf, PathBuf) {
        let names: Vec<String> = names.iter().map(|s| s.to_string()).collect();
        let params = CertificateParams::new(names).expect("params");
        let key = KeyPair::generate().expect("key");
        let cert = params.signed_by(&key, &self.issuer).expect("certificate");
        let (cert_path, key_path) = (
            dir.join(format!("{stem}.pem")),
            dir.join(format!("{stem}.key")),
        );
        std::fs::write(&cert_path, cert.pem()).expect("write certificate");
        std::fs::write(&key_path, key.serialize_pem()).expect("write key");
        (cert_path, key_path)
    }

    fn ca_pem(&self, dir: &Path) -> PathBuf {
        let path = dir.join("ca.pem");
        let b64 = base64_lines(self.ca.as_ref());
        std::fs::write(
            &path,
            format!("-----BEGIN CERTIFICATE-----\n{b64}-----END CERTIFICATE-----\n"),
        )
        .expect("write CA");
        path
    }
}

fn base64_lines(der: &[u8]) -> String {
    use base64::Engine;
    let text = base64::engine::general_purpose::STANDARD.encode(der);
    text.as_bytes()
        .chunks(64)
        .map(|c| format!("{}\n", String::from_utf8_lossy(c)))
        .collect()
}

/// `qpgesture serve` on loopback port 0 with `args`, its log (stderr) in `log`.
struct Server {
    child: Child,
    grpc: SocketAddr,
    http: SocketAddr,
}

impl Server {
    fn start(args: &[&str], log: &Path) -> Server {
        let mut child = Command::new(BIN)
            .args([
                "serve",
                "--grpc-addr",
                "127.0.0.1:0",
                "--http-addr",
                "127.0.0.1:0",
            ])
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(log).expect("log file"))
            .spawn()
            .expect("start qpgesture serve");
        let stdout = child.stdout.take().expect("stdout");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if let Some(rest) = line.strip_prefix("qpgesture serving: ") {
                    let _ = tx.send(rest.to_string());
                }
            }
        });
        let Ok(line) = rx.recv_timeout(Duration::from_secs(180)) else {
            let _ = child.kill();
            panic!(
                "no ready line; the log:\n{}",
                std::fs::read_to_string(log).unwrap_or_default()
            );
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

    fn hangup(&self) {
        let status = Command::new("kill")
            .args(["-HUP", &self.child.id().to_string()])
            .status()
            .expect("kill");
        assert!(status.success());
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A new key named `name` in the key file, from the CLI.
fn add_key(file: &Path, name: &str, extra: &[&str]) -> String {
    let out = Command::new(BIN)
        .args(["keys", "add", "--file"])
        .arg(file)
        .args(["--name", name])
        .args(extra)
        .output()
        .expect("keys add");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let key = String::from_utf8(out.stdout)
        .expect("UTF-8")
        .trim()
        .to_string();
    assert!(key.starts_with("qpg_"), "{key}");
    key
}

#[allow(deprecated)] // ring's provider: see src/server/tls.rs
fn client_config(
    ca: &CertificateDer<'static>,
    identity: Option<(&Path, &Path)>,
) -> Arc<rustls::ClientConfig> {
    let mut roots = rustls::RootCertStore::empty();
    roots.add(ca.clone()).expect("CA");
    let builder = rustls::ClientConfig::builder_with_provider(Arc::new(
        rustls::crypto::ring::default_provider(),
    ))
    .with_safe_default_protocol_versions()
    .expect("versions")
    .with_root_certificates(roots);
    let mut config = match identity {
        None => builder.with_no_client_auth(),
        Some((cert, key)) => {
            use rustls::pki_types::pem::PemObject;
            let certs = CertificateDer::pem_file_iter(cert)
                .expect("cert")
                .collect::<Result<Vec<_>, _>>()
                .expect("cert");
            let key = PrivateKeyDer::from_pem_file(key).expect("key");
            builder
                .with_client_auth_cert(certs, key)
                .expect("client cert")
        }
    };
    config.alpn_protocols = vec![b"http/1.1".to_vec()];
    Arc::new(config)
}

async fn tls_connect(
    addr: SocketAddr,
    config: &Arc<rustls::ClientConfig>,
) -> std::io::Result<TlsStream<TcpStream>> {
    let tcp = TcpStream::connect(addr).await?;
    let name = ServerName::try_from("localhost").expect("name");
    tokio_rustls::TlsConnector::from(config.clone())
        .connect(name, tcp)
        .await
}

/// The status of `GET path` over TLS with these headers, or the I/O error.
async fn https_get(
    addr: SocketAddr,
    config: &Arc<rustls::ClientConfig>,
    path: &str,
    headers: &[(&str, &str)],
) -> std::io::Result<u16> {
    let mut s = tls_connect(addr, config).await?;
    let mut head = format!(
        "GET {path} HTTP/1.1\r\nHost: localhost:{}\r\nConnection: close\r\n",
        addr.port()
    );
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str("\r\n");
    s.write_all(head.as_bytes()).await?;
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).await?;
    let text = String::from_utf8_lossy(&raw);
    text.split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .ok_or_else(|| std::io::Error::other(format!("no HTTP status in {text:?}")))
}

/// A WebSocket stream over TLS: `Ok` the socket and the subprotocol chosen, `Err` the HTTP
/// status the upgrade was answered with.
async fn ws_connect(
    addr: SocketAddr,
    config: &Arc<rustls::ClientConfig>,
    headers: &[(&str, &str)],
) -> Result<(Ws, Option<String>), u16> {
    let tls = tls_connect(addr, config).await.expect("TLS");
    let mut request = format!("wss://localhost:{}/v1/stream", addr.port())
        .into_client_request()
        .expect("request");
    for (k, v) in headers {
        request.headers_mut().insert(
            HeaderName::from_bytes(k.as_bytes()).expect("name"),
            HeaderValue::from_str(v).expect("header"),
        );
    }
    match tokio_tungstenite::client_async(request, tls).await {
        Ok((ws, response)) => {
            let protocol = response
                .headers()
                .get("sec-websocket-protocol")
                .and_then(|v| v.to_str().ok())
                .map(String::from);
            Ok((ws, protocol))
        }
        Err(tungstenite::Error::Http(response)) => Err(response.status().as_u16()),
        Err(e) => panic!("WebSocket upgrade: {e}"),
    }
}

async fn send_json(ws: &mut Ws, v: Value) {
    ws.send(Message::text(v.to_string())).await.expect("send");
}

/// The messages until the close frame, and its code and reason.
async fn until_close(ws: &mut Ws) -> (Vec<Value>, Option<(u16, String)>) {
    let mut messages = Vec::new();
    let read = async {
        while let Some(m) = ws.next().await {
            match m.expect("read") {
                Message::Text(t) => messages.push(serde_json::from_str(t.as_str()).expect("JSON")),
                Message::Close(f) => return f.map(|f| (u16::from(f.code), f.reason.to_string())),
                _ => {}
            }
        }
        None
    };
    let close = tokio::time::timeout(Duration::from_secs(120), read)
        .await
        .expect("the server closes the stream");
    (messages, close)
}

async fn first_message(ws: &mut Ws) -> Value {
    let read = async {
        loop {
            match ws.next().await.expect("a message").expect("read") {
                Message::Text(t) => {
                    return serde_json::from_str::<Value>(t.as_str()).expect("JSON")
                }
                Message::Close(f) => panic!("closed before a message: {f:?}"),
                _ => {}
            }
        }
    };
    tokio::time::timeout(Duration::from_secs(60), read)
        .await
        .expect("a message in time")
}

fn config_message(database: &str) -> Value {
    json!({"type": "config", "sampleRate": 16000, "encoding": "PCM_S16LE", "database": database})
}

/// The DER of the certificate the server presents to a new connection.
async fn served_certificate(addr: SocketAddr, config: &Arc<rustls::ClientConfig>) -> Vec<u8> {
    let tls = tls_connect(addr, config).await.expect("TLS");
    let certs = tls.get_ref().1.peer_certificates().expect("a certificate");
    certs[0].as_ref().to_vec()
}

fn pem_der(path: &Path) -> Vec<u8> {
    use rustls::pki_types::pem::PemObject;
    CertificateDer::from_pem_file(path)
        .expect("PEM")
        .as_ref()
        .to_vec()
}

#[tokio::test]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn keys_quotas_origins_and_a_certificate_reload_over_tls() {
    if !speech_common::defaults_present() {
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let pki = Pki::new();
    let (cert, key) = pki.leaf(dir.path(), "server", &["localhost", "127.0.0.1"]);
    let keys = dir.path().join("keys");
    let alice = add_key(&keys, "alice", &["--streams", "1"]);
    let bob = add_key(&keys, "bob", &["--databases", "elsewhere"]);
    let wrong = format!("qpg_{}", "0".repeat(64));
    let log = dir.path().join("server.log");
    let server = Server::start(
        &[
            "--tls-cert",
            cert.to_str().unwrap(),
            "--tls-key",
            key.to_str().unwrap(),
            "--api-keys",
            keys.to_str().unwrap(),
            "--log-format",
            "json",
            "-v",
        ],
        &log,
    );
    let tls = client_config(&pki.ca, None);
    let bearer = |k: &str| format!("Bearer {k}");

    // HTTP: probes open, the API and metrics behind a key.
    assert_eq!(
        https_get(server.http, &tls, "/healthz", &[]).await.unwrap(),
        200
    );
    assert_eq!(
        https_get(server.http, &tls, "/metrics", &[]).await.unwrap(),
        401
    );
    assert_eq!(
        https_get(server.http, &tls, "/v1/info", &[]).await.unwrap(),
        401
    );
    let wrong_auth = bearer(&wrong);
    assert_eq!(
        https_get(
            server.http,
            &tls,
            "/v1/info",
            &[("authorization", &wrong_auth)]
        )
        .await
        .unwrap(),
        401
    );
    let alice_auth = bearer(&alice);
    assert_eq!(
        https_get(
            server.http,
            &tls,
            "/v1/info",
            &[("authorization", &alice_auth)]
        )
        .await
        .unwrap(),
        200
    );

    // WebSocket: no key, a wrong key, a foreign page.
    assert_eq!(ws_connect(server.http, &tls, &[]).await.err(), Some(401));
    let wrong_protocol = format!("qpgesture.v1, bearer.{wrong}");
    assert_eq!(
        ws_connect(
            server.http,
            &tls,
            &[("sec-websocket-protocol", &wrong_protocol)]
        )
        .await
        .err(),
        Some(401)
    );
    assert_eq!(
        ws_connect(
            server.http,
            &tls,
            &[
                ("authorization", &alice_auth),
                ("origin", "https://evil.example")
            ]
        )
        .await
        .err(),
        Some(403)
    );

    // Alice's one stream, her key as a browser sends it; a second is refused (429).
    let alice_protocol = format!("qpgesture.v1, bearer.{alice}");
    let (mut live, chosen) = ws_connect(
        server.http,
        &tls,
        &[("sec-websocket-protocol", &alice_protocol)],
    )
    .await
    .expect("alice's stream");
    assert_eq!(
        chosen.as_deref(),
        Some("qpgesture.v1"),
        "the server must not echo the key"
    );
    send_json(&mut live, config_message("")).await;
    assert_eq!(first_message(&mut live).await["type"], "header");
    assert_eq!(
        ws_connect(server.http, &tls, &[("authorization", &alice_auth)])
            .await
            .err(),
        Some(429)
    );

    // Bob may not use the default database: closed with 1008 and the reason.
    let bob_auth = bearer(&bob);
    let (mut ws, _) = ws_connect(server.http, &tls, &[("authorization", &bob_auth)])
        .await
        .expect("bob");
    send_json(&mut ws, config_message("")).await;
    let (messages, close) = until_close(&mut ws).await;
    assert_eq!(
        messages.last().map(|m| m["code"].clone()),
        Some(json!("permission_denied")),
        "{messages:?}"
    );
    assert_eq!(close.map(|c| c.0), Some(1008));

    // A new certificate on SIGHUP, for new connections; the open stream runs on.
    let old = served_certificate(server.http, &tls).await;
    assert_eq!(old, pem_der(&cert));
    let (new_cert, new_key) = pki.leaf(dir.path(), "server2", &["localhost"]);
    std::fs::copy(&new_cert, &cert).expect("replace certificate");
    std::fs::copy(&new_key, &key).expect("replace key");
    server.hangup();
    let start = Instant::now();
    let mut now = old.clone();
    while now == old && start.elapsed() < Duration::from_secs(30) {
        tokio::time::sleep(Duration::from_millis(100)).await;
        now = served_certificate(server.http, &tls).await;
    }
    assert_eq!(now, pem_der(&new_cert), "the reloaded certificate");
    assert_eq!(
        served_certificate(server.grpc, &{
            let mut c = (*client_config(&pki.ca, None)).clone();
            c.alpn_protocols = vec![b"h2".to_vec()];
            Arc::new(c)
        })
        .await,
        pem_der(&new_cert),
        "the gRPC port's too"
    );
    live.send(Message::binary(vec![0u8; 32_000]))
        .await
        .expect("audio after the reload");
    send_json(&mut live, json!({"type": "end"})).await;
    let (messages, close) = until_close(&mut live).await;
    assert_eq!(
        messages.last().map(|m| m["type"].clone()),
        Some(json!("end")),
        "{messages:?}"
    );
    assert_eq!(close.map(|c| c.0), Some(1000));

    // The log says what happened and names keys only by name.
    drop(server);
    let text = std::fs::read_to_string(&log).expect("log");
    assert!(
        text.contains("reloaded the HTTP port's TLS certificate"),
        "{text}"
    );
    assert!(
        text.lines()
            .all(|l| l.trim().is_empty() || l.starts_with('{')),
        "JSON lines only"
    );
    for secret in [&alice, &bob, &wrong] {
        assert!(!text.contains(secret.as_str()), "a key in the log");
        assert!(!text.contains(&secret[4..]), "a key's digits in the log");
    }
}

#[tokio::test]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn mutual_tls_refuses_a_client_without_a_certificate() {
    if !speech_common::defaults_present() {
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let pki = Pki::new();
    let (cert, key) = pki.leaf(dir.path(), "server", &["localhost"]);
    let (client_cert, client_key) = pki.leaf(dir.path(), "client", &["client.test"]);
    let ca = pki.ca_pem(dir.path());
    let server = Server::start(
        &[
            "--tls-cert",
            cert.to_str().unwrap(),
            "--tls-key",
            key.to_str().unwrap(),
            "--tls-client-ca",
            ca.to_str().unwrap(),
        ],
        &dir.path().join("server.log"),
    );
    let without = client_config(&pki.ca, None);
    assert!(
        https_get(server.http, &without, "/healthz", &[])
            .await
            .is_err(),
        "served without a client certificate"
    );
    let stranger = Pki::new();
    let (other_cert, other_key) = stranger.leaf(dir.path(), "other", &["client.test"]);
    let foreign = client_config(&pki.ca, Some((&other_cert, &other_key)));
    assert!(
        https_get(server.http, &foreign, "/healthz", &[])
            .await
            .is_err(),
        "served a certificate of another CA"
    );
    let with = client_config(&pki.ca, Some((&client_cert, &client_key)));
    assert_eq!(
        https_get(server.http, &with, "/healthz", &[])
            .await
            .unwrap(),
        200
    );
}

/// Whether the server closes `s` within `within` (reads until EOF or an error).
async fn closed_within<S: tokio::io::AsyncRead + Unpin>(s: &mut S, within: Duration) -> bool {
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

/// Both deadlines hold over TLS on both ports: a connection that never finishes its TLS
/// handshake is closed by the handshake deadline, and one that finishes it but never sends its
/// HTTP/1 request head (HTTP port) or HTTP/2 preface (gRPC port) by the header deadline.
#[tokio::test]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn tls_connections_that_stall_before_or_after_the_handshake_are_closed() {
    if !speech_common::defaults_present() {
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let pki = Pki::new();
    let (cert, key) = pki.leaf(dir.path(), "server", &["localhost"]);
    let server = Server::start(
        &[
            "--tls-cert",
            cert.to_str().unwrap(),
            "--tls-key",
            key.to_str().unwrap(),
            "--tls-handshake-timeout-seconds",
            "1",
            "--header-timeout-seconds",
            "1",
        ],
        &dir.path().join("server.log"),
    );
    // Far beyond both deadlines: without them these connections would stay open.
    let within = Duration::from_secs(30);
    for (port, addr) in [("HTTP", server.http), ("gRPC", server.grpc)] {
        let mut silent = TcpStream::connect(addr).await.expect("connect");
        assert!(
            closed_within(&mut silent, within).await,
            "a {port} connection without a TLS handshake stayed open"
        );
    }
    let http1 = client_config(&pki.ca, None);
    let mut no_head = tls_connect(server.http, &http1)
        .await
        .expect("TLS handshake");
    assert!(
        closed_within(&mut no_head, within).await,
        "a TLS connection without request headers stayed open"
    );
    let mut h2 = (*http1).clone();
    h2.alpn_protocols = vec![b"h2".to_vec()];
    let mut no_preface = tls_connect(server.grpc, &Arc::new(h2))
        .await
        .expect("TLS handshake (gRPC)");
    assert!(
        closed_within(&mut no_preface, within).await,
        "a TLS connection without the HTTP/2 preface stayed open"
    );
    assert_eq!(
        https_get(server.http, &http1, "/healthz", &[])
            .await
            .expect("a request after them"),
        200
    );
}
