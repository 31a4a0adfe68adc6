//! `qpgesture serve`: the streaming server. Every setting is a flag, with a `QPGESTURE_*`
//! environment fallback and an optional TOML file (`--config`) under both.

use crate::database::{default, default_path};
use crate::models::default_dir;
use crate::server::config::DatabaseEntry;
use crate::server::{serve, Limits, ServerConfig};
use crate::{Error, Result};
use clap::parser::ValueSource;
use clap::ArgMatches;
use serde::Deserialize;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Debug, Clone, clap::Args)]
pub struct ServeArgs {
    /// A TOML file with any of these settings (named as the flags, with `_` for `-`); flags and
    /// environment variables win over it.
    #[arg(long, env = "QPGESTURE_CONFIG")]
    pub config: Option<PathBuf>,
    /// The gRPC address (loopback by default: 0.0.0.0:50051 serves every interface).
    #[arg(long, env = "QPGESTURE_GRPC_ADDR", default_value = "127.0.0.1:50051")]
    pub grpc_addr: SocketAddr,
    /// The HTTP address (WebSocket, health, metrics; loopback by default).
    #[arg(long, env = "QPGESTURE_HTTP_ADDR", default_value = "127.0.0.1:8080")]
    pub http_addr: SocketAddr,
    /// A database to serve, `NAME=FILE`, or `NAME=FILE@MODELS_DIR` when it was built with other
    /// models than `--models`; repeatable (environment: comma-separated). Without any, the
    /// default database (models/default/synthetic.qpgdb of the source tree, or QPGESTURE_DB) is
    /// served as `default`.
    #[arg(long = "db", env = "QPGESTURE_DATABASES", value_delimiter = ',')]
    pub databases: Vec<String>,
    /// A custom rig streams may retarget to, `NAME=FILE` (a .vrm, a .glb/.gltf or .bvh
    /// skeleton with recognisable bone names, or a .json bone map); repeatable (environment:
    /// comma-separated). The built-in targets vrm, mixamo, ue5 and smplx are always there.
    #[arg(long = "rig", env = "QPGESTURE_RIGS", value_delimiter = ',')]
    pub rigs: Vec<String>,
    /// The database of streams that name none [default: the first --db].
    #[arg(long, env = "QPGESTURE_DEFAULT_DB")]
    pub default_db: Option<String>,
    /// The models the databases were built with [default: models/default, or QPGESTURE_MODELS].
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Worker threads for the streams' compute [default: one per core].
    #[arg(long, env = "QPGESTURE_COMPUTE_THREADS")]
    pub compute_threads: Option<usize>,
    /// Compute jobs that may wait for a worker.
    #[arg(long, env = "QPGESTURE_COMPUTE_QUEUE", default_value_t = 1024)]
    pub compute_queue: usize,
    /// Threads inside each ONNX session.
    #[arg(long, env = "QPGESTURE_INTRA_THREADS", default_value_t = 1)]
    pub intra_threads: usize,
    /// The most sentences one text encoder run batches across streams (0: no batching, each
    /// step embeds its own sentence). Above 0 the encoder runs batch-invariant: codes equal
    /// `generate --batch-invariant-text`'s instead of `generate`'s.
    #[arg(long, env = "QPGESTURE_TEXT_BATCH", default_value_t = 0)]
    pub text_batch: usize,
    /// Streams open at once; more are refused (RESOURCE_EXHAUSTED, HTTP 429).
    #[arg(long, env = "QPGESTURE_MAX_STREAMS", default_value_t = Limits::default().max_streams)]
    pub max_streams: usize,
    /// The largest gRPC or WebSocket message, in bytes.
    #[arg(long, env = "QPGESTURE_MAX_MESSAGE_BYTES", default_value_t = Limits::default().max_message_bytes)]
    pub max_message_bytes: usize,
    /// The longest audio chunk, in seconds.
    #[arg(long, env = "QPGESTURE_MAX_CHUNK_SECONDS", default_value_t = Limits::default().max_chunk_seconds)]
    pub max_chunk_seconds: f64,
    /// The longest stream or generate request, in seconds of audio.
    #[arg(long, env = "QPGESTURE_MAX_STREAM_SECONDS", default_value_t = Limits::default().max_stream_seconds)]
    pub max_stream_seconds: f64,
    /// Seconds without a message after which a stream is ended (DEADLINE_EXCEEDED).
    #[arg(long, env = "QPGESTURE_IDLE_TIMEOUT_SECONDS", default_value_t = Limits::default().idle_timeout.as_secs_f64())]
    pub idle_timeout_seconds: f64,
    /// Messages queued for one stream's reader.
    #[arg(long, env = "QPGESTURE_OUTPUT_QUEUE", default_value_t = Limits::default().output_queue)]
    pub output_queue: usize,
    /// Seconds a reader may leave its queue full before it is cut off (RESOURCE_EXHAUSTED).
    #[arg(long, env = "QPGESTURE_SLOW_READER_SECONDS", default_value_t = Limits::default().slow_reader_timeout.as_secs_f64())]
    pub slow_reader_seconds: f64,
    /// How long a step waits for its words, in ms, unless the stream asks otherwise.
    #[arg(long, env = "QPGESTURE_WORD_WAIT_MS", default_value_t = Limits::default().word_wait.as_millis() as u64)]
    pub word_wait_ms: u64,
    /// The longest word wait a stream may ask for, in ms.
    #[arg(long, env = "QPGESTURE_MAX_WORD_WAIT_MS", default_value_t = Limits::default().max_word_wait.as_millis() as u64)]
    pub max_word_wait_ms: u64,
    /// How far past the audio received a word may start, in seconds.
    #[arg(long, env = "QPGESTURE_MAX_WORD_LEAD_SECONDS", default_value_t = Limits::default().max_word_lead_seconds)]
    pub max_word_lead_seconds: f64,
    /// On SIGTERM, seconds running streams may take to finish.
    #[arg(long, env = "QPGESTURE_SHUTDOWN_GRACE_SECONDS", default_value_t = Limits::default().shutdown_grace.as_secs_f64())]
    pub shutdown_grace_seconds: f64,
    /// The lowest sample rate a stream or generate request may have, in Hz.
    #[arg(long, env = "QPGESTURE_MIN_SAMPLE_RATE", default_value_t = Limits::default().input.min_sample_rate)]
    pub min_sample_rate: u32,
    /// The most characters of one word.
    #[arg(long, env = "QPGESTURE_MAX_WORD_CHARS", default_value_t = Limits::default().input.max_word_chars)]
    pub max_word_chars: usize,
    /// The most words of one step's text context (words whose centres lie within the text
    /// radius of the step's).
    #[arg(long, env = "QPGESTURE_MAX_CONTEXT_WORDS", default_value_t = Limits::default().input.max_context_words)]
    pub max_context_words: usize,
    /// Seconds a connection has to send its HTTP/1 request headers or its HTTP/2 preface.
    #[arg(long, env = "QPGESTURE_HEADER_TIMEOUT_SECONDS", default_value_t = Limits::default().header_timeout.as_secs_f64())]
    pub header_timeout_seconds: f64,
    /// Seconds a generate request's body has to arrive.
    #[arg(long, env = "QPGESTURE_BODY_TIMEOUT_SECONDS", default_value_t = Limits::default().body_timeout.as_secs_f64())]
    pub body_timeout_seconds: f64,
    #[command(flatten)]
    pub security: super::security::SecurityArgs,
}

/// The TOML file: the same settings, all optional.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileConfig {
    grpc_addr: Option<SocketAddr>,
    http_addr: Option<SocketAddr>,
    /// `{ NAME = "FILE", ... }` or `{ NAME = "FILE@MODELS_DIR", ... }`
    databases: Option<std::collections::BTreeMap<String, String>>,
    /// `{ NAME = "FILE", ... }`
    rigs: Option<std::collections::BTreeMap<String, PathBuf>>,
    default_db: Option<String>,
    models: Option<PathBuf>,
    compute_threads: Option<usize>,
    compute_queue: Option<usize>,
    intra_threads: Option<usize>,
    text_batch: Option<usize>,
    max_streams: Option<usize>,
    max_message_bytes: Option<usize>,
    max_chunk_seconds: Option<f64>,
    max_stream_seconds: Option<f64>,
    idle_timeout_seconds: Option<f64>,
    output_queue: Option<usize>,
    slow_reader_seconds: Option<f64>,
    word_wait_ms: Option<u64>,
    max_word_wait_ms: Option<u64>,
    max_word_lead_seconds: Option<f64>,
    shutdown_grace_seconds: Option<f64>,
    min_sample_rate: Option<u32>,
    max_word_chars: Option<usize>,
    max_context_words: Option<usize>,
    header_timeout_seconds: Option<f64>,
    body_timeout_seconds: Option<f64>,
    // The security settings (cli/security.rs).
    tls_cert: Option<PathBuf>,
    tls_key: Option<PathBuf>,
    tls_client_ca: Option<PathBuf>,
    tls_handshake_timeout_seconds: Option<f64>,
    api_keys: Option<PathBuf>,
    open_endpoints: Option<Vec<String>>,
    cors_origin: Option<Vec<String>>,
    ws_origin: Option<Vec<String>>,
}

/// `FILE` or `FILE@MODELS_DIR` for database `name`.
fn database_entry(name: &str, value: &str) -> Result<DatabaseEntry> {
    let (path, models) = match value.rsplit_once('@') {
        Some((path, models)) => (path, Some(PathBuf::from(models.trim()))),
        None => (value, None),
    };
    let name = name.trim();
    if name.is_empty() || path.trim().is_empty() {
        return Err(Error::invalid(format!(
            "database {name:?} = {value:?}: expected NAME=FILE[@MODELS_DIR]"
        )));
    }
    Ok(DatabaseEntry {
        name: name.to_string(),
        path: PathBuf::from(path.trim()),
        models,
    })
}

/// A custom rig's name and file.
type RigEntry = (String, PathBuf);

/// `NAME=FILE` of `--rig`.
fn rig_entry(entry: &str) -> Result<RigEntry> {
    let (name, file) = entry
        .split_once('=')
        .filter(|(n, f)| !n.trim().is_empty() && !f.trim().is_empty())
        .ok_or_else(|| Error::invalid(format!("--rig {entry:?}: expected NAME=FILE")))?;
    Ok((name.trim().to_string(), PathBuf::from(file.trim())))
}

fn seconds(name: &str, s: f64) -> Result<Duration> {
    Duration::try_from_secs_f64(s).map_err(|_| {
        Error::invalid(format!(
            "--{name} {s}: must be a finite number of seconds ≥ 0"
        ))
    })
}

impl ServeArgs {
    /// Fills what neither a flag nor the environment set from the TOML file.
    /// Also gives the custom rigs: from the flags or the environment, else from the file.
    fn merge_file(
        &mut self,
        matches: Option<&ArgMatches>,
    ) -> Result<(Vec<DatabaseEntry>, Vec<RigEntry>)> {
        let file = match &self.config {
            None => FileConfig::default(),
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
                toml::from_str(&text).map_err(|e| {
                    Error::invalid(format!("{}: {}", path.display(), e.to_string().trim()))
                })?
            }
        };
        let unset = |id: &str| {
            matches
                .and_then(|m| m.value_source(id))
                .is_none_or(|s| s == ValueSource::DefaultValue)
        };
        macro_rules! take {
            ($($field:ident),*) => {$(
                if unset(stringify!($field)) {
                    if let Some(v) = file.$field.clone() {
                        self.$field = v;
                    }
                }
            )*};
        }
        take!(
            grpc_addr,
            http_addr,
            compute_queue,
            intra_threads,
            text_batch,
            max_streams,
            max_message_bytes,
            max_chunk_seconds,
            max_stream_seconds,
            idle_timeout_seconds,
            output_queue,
            slow_reader_seconds,
            word_wait_ms,
            max_word_wait_ms,
            max_word_lead_seconds,
            shutdown_grace_seconds,
            min_sample_rate,
            max_word_chars,
            max_context_words,
            header_timeout_seconds,
            body_timeout_seconds
        );
        macro_rules! take_security {
            ($($field:ident),*) => {$(
                if unset(stringify!($field)) {
                    if let Some(v) = file.$field.clone() {
                        self.security.$field = v;
                    }
                }
            )*};
        }
        take_security!(
            tls_handshake_timeout_seconds,
            open_endpoints,
            cors_origin,
            ws_origin
        );
        for (flag, value) in [
            (&mut self.security.tls_cert, &file.tls_cert),
            (&mut self.security.tls_key, &file.tls_key),
            (&mut self.security.tls_client_ca, &file.tls_client_ca),
            (&mut self.security.api_keys, &file.api_keys),
        ] {
            if flag.is_none() {
                flag.clone_from(value);
            }
        }
        if self.default_db.is_none() {
            self.default_db = file.default_db.clone();
        }
        if self.models.is_none() {
            self.models = file.models.clone();
        }
        if self.compute_threads.is_none() {
            self.compute_threads = file.compute_threads;
        }
        let mut databases = Vec::new();
        if self.databases.is_empty() {
            for (name, value) in file.databases.clone().unwrap_or_default() {
                databases.push(database_entry(&name, &value)?);
            }
        } else {
            for entry in &self.databases {
                let (name, value) = entry.split_once('=').ok_or_else(|| {
                    Error::invalid(format!("--db {entry:?}: expected NAME=FILE[@MODELS_DIR]"))
                })?;
                databases.push(database_entry(name, value)?);
            }
        }
        if databases.is_empty() {
            let path = default_path();
            if !path.is_file() {
                return Err(Error::NotFound(format!(
                    "no --db given and no default database at {} (made by {})",
                    path.display(),
                    default::PRODUCER
                )));
            }
            databases.push(DatabaseEntry {
                name: "default".to_string(),
                path,
                models: None,
            });
        }
        let rigs = if self.rigs.is_empty() {
            file.rigs.clone().unwrap_or_default().into_iter().collect()
        } else {
            self.rigs
                .iter()
                .map(|e| rig_entry(e))
                .collect::<Result<_>>()?
        };
        Ok((databases, rigs))
    }

    pub fn into_config(mut self, matches: Option<&ArgMatches>) -> Result<ServerConfig> {
        let (databases, rigs) = self.merge_file(matches)?;
        let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
        let limits = Limits {
            max_streams: self.max_streams,
            max_message_bytes: self.max_message_bytes,
            max_chunk_seconds: self.max_chunk_seconds,
            max_stream_seconds: self.max_stream_seconds,
            idle_timeout: seconds("idle-timeout-seconds", self.idle_timeout_seconds)?,
            output_queue: self.output_queue.max(1),
            slow_reader_timeout: seconds("slow-reader-seconds", self.slow_reader_seconds)?,
            word_wait: Duration::from_millis(self.word_wait_ms),
            max_word_wait: Duration::from_millis(self.max_word_wait_ms),
            max_word_lead_seconds: self.max_word_lead_seconds,
            shutdown_grace: seconds("shutdown-grace-seconds", self.shutdown_grace_seconds)?,
            input: crate::stream::InputLimits {
                min_sample_rate: self.min_sample_rate.max(1),
                max_word_chars: self.max_word_chars.max(1),
                max_context_words: self.max_context_words.max(1),
            },
            header_timeout: seconds("header-timeout-seconds", self.header_timeout_seconds)?,
            body_timeout: seconds("body-timeout-seconds", self.body_timeout_seconds)?,
        };
        Ok(ServerConfig {
            grpc_addr: self.grpc_addr,
            http_addr: self.http_addr,
            databases,
            default_database: self.default_db,
            models: self.models.unwrap_or_else(default_dir),
            compute_threads: self.compute_threads.unwrap_or(cores).max(1),
            compute_queue: self.compute_queue.max(1),
            intra_threads: self.intra_threads.max(1),
            text_batch: self.text_batch,
            rigs,
            limits,
            security: self.security.into_config()?,
        })
    }
}

pub fn run(args: ServeArgs, matches: Option<&ArgMatches>) -> Result<ExitCode> {
    let config = args.into_config(matches)?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| Error::Internal(format!("tokio runtime: {e}")))?;
    runtime.block_on(serve(config))?;
    Ok(ExitCode::SUCCESS)
}
