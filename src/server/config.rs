//! The server's configuration: addresses, databases, limits.

use crate::stream::InputLimits;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

/// Every limit the server enforces. The defaults are the documented ones (README, "Limits").
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Streams open at once; one more is refused at once (RESOURCE_EXHAUSTED / HTTP 429).
    pub max_streams: usize,
    /// The largest gRPC or WebSocket message, in bytes.
    pub max_message_bytes: usize,
    /// The longest audio chunk, in seconds.
    pub max_chunk_seconds: f64,
    /// The longest stream (and `Generate` request), in seconds of audio.
    pub max_stream_seconds: f64,
    /// A stream that sends nothing for this long is ended (DEADLINE_EXCEEDED).
    pub idle_timeout: Duration,
    /// Messages queued for one stream's reader.
    pub output_queue: usize,
    /// A reader that leaves its queue full this long is cut off (RESOURCE_EXHAUSTED).
    pub slow_reader_timeout: Duration,
    /// How long a step waits for its words unless the stream asks otherwise, and the most a
    /// stream may ask for.
    pub word_wait: Duration,
    pub max_word_wait: Duration,
    /// How far past the audio received a word may start, in seconds.
    pub max_word_lead_seconds: f64,
    /// On SIGTERM, running streams may finish for this long before they are ended
    /// (UNAVAILABLE).
    pub shutdown_grace: Duration,
    /// The lowest sample rate, the longest word and the most words of a step's context.
    pub input: InputLimits,
    /// A connection must send its HTTP/1 request headers (on the HTTP port) or its HTTP/2
    /// preface (on the gRPC port) within this long, or it is closed.
    pub header_timeout: Duration,
    /// A `POST /v1/generate` body must arrive within this long (HTTP 408).
    pub body_timeout: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_streams: 256,
            max_message_bytes: 4 << 20,
            max_chunk_seconds: 10.0,
            max_stream_seconds: 3600.0,
            idle_timeout: Duration::from_secs(30),
            output_queue: 128,
            slow_reader_timeout: Duration::from_secs(5),
            word_wait: Duration::from_millis(300),
            max_word_wait: Duration::from_secs(5),
            max_word_lead_seconds: 30.0,
            shutdown_grace: Duration::from_secs(10),
            input: InputLimits::default(),
            header_timeout: Duration::from_secs(10),
            body_timeout: Duration::from_secs(60),
        }
    }
}

/// One database to serve, and the models it was built with (`None`: the server's `models`).
#[derive(Debug, Clone, PartialEq)]
pub struct DatabaseEntry {
    pub name: String,
    pub path: PathBuf,
    pub models: Option<PathBuf>,
}

#[derive(Debug, Clone)]
pub struct ServerConfig {
    pub grpc_addr: SocketAddr,
    pub http_addr: SocketAddr,
    /// Databases by name; the first is the default unless `default_database` names another.
    pub databases: Vec<DatabaseEntry>,
    pub default_database: Option<String>,
    pub models: PathBuf,
    /// Worker threads of the compute pool, and jobs its queue holds.
    pub compute_threads: usize,
    pub compute_queue: usize,
    /// Threads inside each ONNX session.
    pub intra_threads: usize,
    /// The most sentences one run of the text encoder batches across streams; 0 turns the
    /// batching off (each step embeds its sentence on the compute pool).
    pub text_batch: usize,
    /// Custom rigs to retarget to, by name, beside the built-in ones.
    pub rigs: Vec<(String, PathBuf)>,
    pub limits: Limits,
    /// TLS, API keys and the page origins allowed.
    pub security: super::security::SecurityConfig,
}
