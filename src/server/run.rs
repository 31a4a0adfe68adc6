//! Starting the server: load and warm the databases, bind both front ends, and shut down
//! gracefully on SIGTERM or Ctrl-C.

use super::config::ServerConfig;
use super::conn::{HandshakeDeadline, HTTP2_OPENING_BYTES};
use super::grpc::GrpcService;
use super::metrics::Metrics;
use super::pool::ComputePool;
use super::proto::gesture_service_server::GestureServiceServer;
use super::security::Security;
use super::state::AppState;
use super::text_batch::TextBatcher;
use crate::engine::{self, OfflineConfig, Speech};
use crate::models::{ModelSet, SessionConfig};
use crate::retarget::{Retargeter, Rigs};
use crate::stream::ServedDatabase;
use crate::{Error, Result};
use futures::StreamExt;
use std::collections::BTreeMap;
use std::io::Write;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::net::TcpListener;
use tonic::service::interceptor::InterceptedService;

/// Loads everything, serves until a signal, drains, and returns.
pub async fn serve(config: ServerConfig) -> Result<()> {
    let state = Arc::new(load(&config)?);
    let security = Arc::new(Security::load(&config.security)?);
    let grpc_listener = security.grpc_incoming(bind(config.grpc_addr, "gRPC").await?)?;
    let http_listener = security.http_incoming(bind(config.http_addr, "HTTP").await?)?;
    let grpc_addr = grpc_listener.local_addr();
    let http_addr = http_listener.local_addr();

    let (health, health_service) = tonic_health::server::health_reporter();
    health
        .set_not_serving::<GestureServiceServer<GrpcService>>()
        .await;
    let reflection = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(super::proto::FILE_DESCRIPTOR_SET)
        .build_v1()
        .map_err(|e| Error::Internal(format!("reflection: {e}")))?;
    let limit = state.limits.max_message_bytes;
    let gestures = GestureServiceServer::new(GrpcService::new(state.clone()))
        .max_decoding_message_size(limit)
        .max_encoding_message_size(usize::MAX);
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let stopped = |mut rx: tokio::sync::watch::Receiver<bool>| async move {
        let _ = rx.wait_for(|s| *s).await;
    };
    let header_timeout = state.limits.header_timeout;
    // After the TLS handshake (the listener's own deadline), the HTTP/2 preface has its own.
    let incoming = grpc_listener
        .into_stream()
        .map(move |c| c.map(|s| HandshakeDeadline::new(s, HTTP2_OPENING_BYTES, header_timeout)));
    let grpc = tonic::transport::Server::builder()
        .add_service(InterceptedService::new(
            reflection,
            security.grpc_interceptor(),
        ))
        .add_service(InterceptedService::new(
            gestures,
            security.grpc_interceptor(),
        ));
    let grpc = if security.grpc_health_open() {
        grpc.add_service(health_service)
    } else {
        grpc.add_service(InterceptedService::new(
            health_service,
            security.grpc_interceptor(),
        ))
    }
    .serve_with_incoming_shutdown(incoming, stopped(stop_rx.clone()));
    let http = super::conn::serve_http(
        http_listener,
        security.http_router(super::http::router(state.clone())),
        state.clone(),
        stopped(stop_rx.clone()),
    );
    let grpc = tokio::spawn(grpc);
    let http = tokio::spawn(http);

    warm(&state).await?;
    state.set_ready(true);
    health
        .set_serving::<GestureServiceServer<GrpcService>>()
        .await;
    let shutdown = shutdown_signal();
    security.reload_on_sighup()?;
    // Tests and scripts read the bound addresses from this line.
    println!("qpgesture serving: grpc={grpc_addr} http={http_addr}");
    let _ = std::io::stdout().flush();
    tracing::info!(
        "serving {} database(s) (default {:?}) on gRPC {grpc_addr} and HTTP {http_addr} ({}, {})",
        state.databases.len(),
        state.default_database,
        if security.tls() { "TLS" } else { "no TLS" },
        if security.keys_enabled() {
            "API keys"
        } else {
            "no API keys"
        },
    );

    shutdown.await;
    let grace = state.limits.shutdown_grace;
    tracing::info!(
        "shutting down: {} stream(s) running, up to {} s to finish",
        state.active_streams(),
        grace.as_secs_f64()
    );
    health
        .set_not_serving::<GestureServiceServer<GrpcService>>()
        .await;
    let deadline = Instant::now() + grace;
    state.start_draining(deadline);
    // Streams end by themselves at the deadline; a little longer lets their last status out.
    while state.active_streams() > 0 && Instant::now() < deadline + Duration::from_millis(500) {
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let _ = stop_tx.send(true);
    let grpc = grpc
        .await
        .map_err(|e| Error::Internal(format!("gRPC task: {e}")))?;
    grpc.map_err(|e| Error::Internal(format!("gRPC server: {e}")))?;
    let http = http
        .await
        .map_err(|e| Error::Internal(format!("HTTP task: {e}")))?;
    http?;
    tracing::info!("stopped");
    Ok(())
}

async fn bind(addr: std::net::SocketAddr, what: &str) -> Result<TcpListener> {
    TcpListener::bind(addr)
        .await
        .map_err(|e| Error::io(format!("{what} address {addr}"), e))
}

fn load(config: &ServerConfig) -> Result<AppState> {
    if config.databases.is_empty() {
        return Err(Error::invalid("no database to serve"));
    }
    let session = SessionConfig {
        intra_threads: config.intra_threads.max(1),
        replicas: config.compute_threads.max(1),
        ..SessionConfig::default()
    };
    // One model set per models directory, shared by the databases built with it.
    let mut model_sets: BTreeMap<std::path::PathBuf, ModelSet> = BTreeMap::new();
    let mut databases = BTreeMap::new();
    for entry in &config.databases {
        let (name, path) = (&entry.name, &entry.path);
        let dir = entry
            .models
            .clone()
            .unwrap_or_else(|| config.models.clone());
        let models = match model_sets.get(&dir) {
            Some(m) => m.clone(),
            None => {
                let mut m = ModelSet::load(&dir, &session)?;
                if config.text_batch > 0 {
                    // Batched or not, a sentence then gets the same bits (see TextBatcher).
                    m.text = m.text.batch_invariant();
                }
                model_sets.insert(dir.clone(), m.clone());
                m
            }
        };
        if name.is_empty() {
            return Err(Error::invalid(format!(
                "{}: a database needs a name",
                path.display()
            )));
        }
        if databases.contains_key(name) {
            return Err(Error::invalid(format!(
                "database name {name:?} given twice"
            )));
        }
        if !path.is_file() {
            return Err(Error::NotFound(format!(
                "database {name}: no file {}",
                path.display()
            )));
        }
        let served = ServedDatabase::load(name, path, models)?;
        tracing::info!(
            "database {name}: {} (models {})",
            path.display(),
            dir.display()
        );
        databases.insert(name.clone(), Arc::new(served));
    }
    let default = match &config.default_database {
        Some(name) if databases.contains_key(name) => name.clone(),
        Some(name) => {
            return Err(Error::NotFound(format!(
                "default database {name:?} is not served"
            )))
        }
        None => config.databases[0].name.clone(),
    };
    let pool = ComputePool::new(config.compute_threads, config.compute_queue)?;
    let metrics = Arc::new(Metrics::new());
    let mut text = BTreeMap::new();
    if config.text_batch > 0 {
        for (name, served) in &databases {
            let batcher = TextBatcher::start(
                name,
                served.models.text.clone(),
                config.text_batch,
                config.compute_queue,
                metrics.clone(),
            )?;
            text.insert(name.clone(), batcher);
        }
    }
    let rigs = load_rigs(config, &databases)?;
    Ok(AppState::new(
        databases,
        default,
        config.limits.clone(),
        pool,
        metrics,
        text,
        rigs,
    ))
}

/// The built-in rigs and the configured custom ones, each checked against every database's
/// skeleton so that a rig no database can drive fails at startup, not in a stream.
fn load_rigs(
    config: &ServerConfig,
    databases: &BTreeMap<String, Arc<ServedDatabase>>,
) -> Result<Rigs> {
    let mut rigs = Rigs::builtin()?;
    for (name, path) in &config.rigs {
        rigs.register(name, path)?;
        tracing::info!("rig {name}: {}", path.display());
    }
    for target in rigs.names() {
        let Some(rig) = rigs.get(&target)? else {
            continue;
        };
        for (name, served) in databases {
            Retargeter::new(&served.skeleton, &served.map, rig.clone())
                .map_err(|e| e.context(format!("rig {target} on database {name}")))?;
        }
    }
    Ok(rigs)
}

/// Runs every model once per database (a second of quiet noise with a word), so the first
/// stream does not pay for ONNX Runtime's first runs.
async fn warm(state: &Arc<AppState>) -> Result<()> {
    for served in state.databases.values() {
        let served = served.clone();
        state
            .pool
            .run(move || -> Result<()> {
                let samples: Vec<f32> = (0..24_000)
                    .map(|i| 1e-3 * ((i % 97) as f32 / 97.0 - 0.5))
                    .collect();
                let speech = Speech {
                    samples,
                    seconds: 1.5,
                    words: vec![crate::corpus::Word {
                        text: "hello".into(),
                        start: 0.2,
                        end: 0.6,
                    }],
                };
                engine::generate(
                    served.database(),
                    &served.models,
                    &speech,
                    &OfflineConfig::default(),
                )?;
                Ok(())
            })
            .await??;
    }
    Ok(())
}

/// Registers for SIGTERM at once, so that a SIGTERM right after the ready line drains the
/// server instead of killing it; the future ends on SIGTERM or Ctrl-C.
fn shutdown_signal() -> impl std::future::Future<Output = ()> {
    #[cfg(unix)]
    let term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
    async move {
        let ctrl_c = tokio::signal::ctrl_c();
        #[cfg(unix)]
        if let Some(mut term) = term {
            tokio::select! {
                _ = ctrl_c => {}
                _ = term.recv() => {}
            }
            return;
        }
        let _ = ctrl_c.await;
    }
}
