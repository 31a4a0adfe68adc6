//! The streaming server: thin gRPC and HTTP/WebSocket front ends over the stream
//! session core.
//!
//! - [`config`]: addresses, databases, limits.
//! - [`conn`]: connection deadlines (HTTP/1 headers, the HTTP/2 preface).
//! - [`state`]: what handlers share; admission of streams; the server's phase.
//! - [`pool`]: the compute workers.
//! - [`driver`]: one stream's life, for every transport.
//! - [`errors`]: the core error mapped to gRPC, HTTP and WebSocket codes.
//! - [`metrics`]: Prometheus metrics.
//! - [`proto`]: the generated gRPC code.
//! - [`ws`]: the WebSocket stream and the HTTP API's JSON messages.
//! - [`page`]: the browser page at `/`, compiled in.
//! - [`security`]: TLS ([`tls`], [`listen`]), API keys ([`auth`]) and page origins
//!   ([`origin`]), around the front ends.

// No function here over 100 lines of code or 7 arguments (the thresholds are in clippy.toml).
#![warn(clippy::too_many_lines)]

pub mod auth;
pub mod config;
pub mod conn;
pub mod convert;
pub mod driver;
pub mod errors;
pub mod generate;
pub mod grpc;
pub mod http;
pub mod http_bodies;
pub mod listen;
pub mod metrics;
pub mod origin;
pub mod page;
pub mod pool;
pub mod proto;
pub mod run;
pub mod security;
pub mod state;
pub mod text_batch;
pub mod tls;
pub mod ws;

pub use config::{Limits, ServerConfig};
pub use run::serve;
