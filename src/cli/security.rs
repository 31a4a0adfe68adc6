//! `serve`'s security flags (TLS, API keys, page origins), and `qpgesture keys`: make a key and
//! its line of the key file, or hash a key.

use crate::server::auth::http::OpenEndpoints;
use crate::server::auth::keys::{format_entry, generate_key, hash_key, Databases, KeyEntry};
use crate::server::security::SecurityConfig;
use crate::server::tls::TlsFiles;
use crate::{Error, Result};
use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Debug, Clone, clap::Args)]
pub struct SecurityArgs {
    /// TLS on both ports: the server's certificate chain (PEM). Needs --tls-key. Reloaded on
    /// SIGHUP.
    #[arg(long, env = "QPGESTURE_TLS_CERT", requires = "tls_key")]
    pub tls_cert: Option<PathBuf>,
    /// The certificate's private key (PEM: PKCS#8, PKCS#1 or SEC1). Reloaded on SIGHUP.
    #[arg(long, env = "QPGESTURE_TLS_KEY", requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
    /// Mutual TLS: the CA certificates (PEM) every client must present a certificate of.
    #[arg(long, env = "QPGESTURE_TLS_CLIENT_CA", requires = "tls_cert")]
    pub tls_client_ca: Option<PathBuf>,
    /// Seconds a client has to finish its TLS handshake.
    #[arg(long, env = "QPGESTURE_TLS_HANDSHAKE_TIMEOUT_SECONDS", default_value_t = SecurityConfig::default().tls_handshake_timeout.as_secs_f64())]
    pub tls_handshake_timeout_seconds: f64,
    /// API keys: a file of `SHA256_HEX NAME STREAMS DATABASES` lines (`qpgesture keys add`
    /// makes them). Clients send `authorization: Bearer KEY`; without this flag no key is
    /// needed. Reloaded on SIGHUP.
    #[arg(long, env = "QPGESTURE_API_KEYS")]
    pub api_keys: Option<PathBuf>,
    /// With --api-keys, the endpoints served without a key: healthz, readyz (also the gRPC
    /// health service), metrics, or none (environment: comma-separated).
    #[arg(
        long,
        env = "QPGESTURE_OPEN_ENDPOINTS",
        value_delimiter = ',',
        default_value = "healthz,readyz"
    )]
    pub open_endpoints: Vec<String>,
    /// A page (`scheme://host[:port]`, or `*`) that may call the HTTP API from a browser
    /// (CORS); repeatable (environment: comma-separated) [default: the server's own only].
    #[arg(
        long = "cors-origin",
        env = "QPGESTURE_CORS_ORIGINS",
        value_delimiter = ','
    )]
    pub cors_origin: Vec<String>,
    /// A page (`scheme://host[:port]`, or `*`) that may open a WebSocket stream; repeatable
    /// (environment: comma-separated) [default: the server's own only].
    #[arg(
        long = "ws-origin",
        env = "QPGESTURE_WS_ORIGINS",
        value_delimiter = ','
    )]
    pub ws_origin: Vec<String>,
}

impl SecurityArgs {
    pub fn into_config(self) -> Result<SecurityConfig> {
        let tls = match (self.tls_cert, self.tls_key) {
            (Some(cert), Some(key)) => Some(TlsFiles {
                cert,
                key,
                client_ca: self.tls_client_ca,
            }),
            (None, None) if self.tls_client_ca.is_none() => None,
            _ => {
                return Err(Error::invalid(
                    "TLS needs both --tls-cert and --tls-key (and --tls-client-ca needs them)",
                ))
            }
        };
        let tls_handshake_timeout = Duration::try_from_secs_f64(self.tls_handshake_timeout_seconds)
            .map_err(|_| {
                Error::invalid("--tls-handshake-timeout-seconds: a finite number of seconds ≥ 0")
            })?;
        Ok(SecurityConfig {
            tls,
            tls_handshake_timeout,
            api_keys: self.api_keys,
            open_endpoints: OpenEndpoints::parse(&self.open_endpoints)?,
            cors_origins: self.cors_origin,
            ws_origins: self.ws_origin,
        })
    }
}

#[derive(Debug, clap::Args)]
pub struct KeysArgs {
    #[command(subcommand)]
    pub command: KeysCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum KeysCommand {
    /// Make a new random key, append its line to the key file (made if missing), and print the
    /// key: the only time it is shown, the file holds only its hash. SIGHUP the server to use
    /// it.
    Add {
        /// The key file (as `serve --api-keys`).
        #[arg(long, env = "QPGESTURE_API_KEYS")]
        file: PathBuf,
        /// The key's name, as logs and errors show it (letters, digits, `-`, `_`, `.`).
        #[arg(long)]
        name: String,
        /// Streams (and generate requests) the key may have open at once [default: no limit
        /// but the server's].
        #[arg(long)]
        streams: Option<usize>,
        /// Databases the key may use, comma-separated [default: all].
        #[arg(long, value_delimiter = ',')]
        databases: Vec<String>,
    },
    /// Print the SHA-256 of each key read from standard input (one a line), as the key file
    /// holds it.
    Hash,
}

pub fn run_keys(args: KeysArgs) -> Result<ExitCode> {
    match args.command {
        KeysCommand::Add {
            file,
            name,
            streams,
            databases,
        } => add_key(&file, name, streams, databases),
        KeysCommand::Hash => {
            let stdin = std::io::stdin();
            for line in stdin.lock().lines() {
                let line = line.map_err(|e| Error::io("standard input", e))?;
                let key = line.trim();
                if !key.is_empty() {
                    println!("{}", hex::encode(hash_key(key)));
                }
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn add_key(
    file: &std::path::Path,
    name: String,
    streams: Option<usize>,
    databases: Vec<String>,
) -> Result<ExitCode> {
    let name_ok = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if !name_ok {
        return Err(Error::invalid(format!(
            "--name {name:?}: letters, digits, -, _ and . only"
        )));
    }
    if streams == Some(0) {
        return Err(Error::invalid("--streams 0: a key needs at least one"));
    }
    let mut needs_newline = false;
    if file.exists() {
        let text = std::fs::read_to_string(file).map_err(|e| Error::io(file, e))?;
        needs_newline = !text.is_empty() && !text.ends_with('\n');
        let table = crate::server::auth::keys::KeyTable::read(file)?;
        if table.names().any(|n| n == name) {
            return Err(Error::invalid(format!(
                "{}: there is a key named {name:?} already",
                file.display()
            )));
        }
    }
    let key = generate_key()?;
    let entry = KeyEntry {
        hash: hash_key(&key),
        name,
        max_streams: streams,
        databases: if databases.is_empty() {
            Databases::All
        } else {
            Databases::Only(databases.into_iter().collect())
        },
    };
    let mut options = std::fs::OpenOptions::new();
    options.create(true).append(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::mode(&mut options, 0o600);
    let mut out = options.open(file).map_err(|e| Error::io(file, e))?;
    let newline = if needs_newline { "\n" } else { "" };
    writeln!(out, "{newline}{}", format_entry(&entry)).map_err(|e| Error::io(file, e))?;
    println!("{key}");
    Ok(ExitCode::SUCCESS)
}
