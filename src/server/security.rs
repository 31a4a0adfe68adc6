//! The server's security settings and what startup makes of them: TLS on both ports
//! ([`super::tls`], [`super::listen`]), API keys ([`super::auth`]), the page origins allowed
//! ([`super::origin`]), and the reload of certificates and keys on SIGHUP.

use super::auth::http::{HttpKeys, OpenEndpoints};
use super::auth::{grpc::KeyInterceptor, Keys};
use super::listen::Incoming;
use super::origin::{AllowList, OriginPolicy};
use super::tls::{TlsConfig, TlsFiles};
use crate::{Error, Result};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;
use tokio::net::TcpListener;

#[derive(Debug, Clone, PartialEq)]
pub struct SecurityConfig {
    /// TLS on both ports; `None`: plain TCP.
    pub tls: Option<TlsFiles>,
    /// A TLS handshake must finish within this long, or the connection is closed.
    pub tls_handshake_timeout: Duration,
    /// The API key file; `None`: no keys, every request served.
    pub api_keys: Option<PathBuf>,
    /// The operational endpoints served without a key.
    pub open_endpoints: OpenEndpoints,
    /// Pages (origins) that may use the HTTP API from a browser, and open a WebSocket stream.
    pub cors_origins: Vec<String>,
    pub ws_origins: Vec<String>,
}

impl Default for SecurityConfig {
    fn default() -> Self {
        SecurityConfig {
            tls: None,
            tls_handshake_timeout: Duration::from_secs(10),
            api_keys: None,
            open_endpoints: OpenEndpoints::default(),
            cors_origins: Vec::new(),
            ws_origins: Vec::new(),
        }
    }
}

/// The loaded settings, shared by the listeners, the gRPC interceptor and the HTTP layers.
#[derive(Debug)]
pub struct Security {
    keys: Arc<Keys>,
    open: OpenEndpoints,
    origins: Arc<OriginPolicy>,
    tls_grpc: Option<Arc<TlsConfig>>,
    tls_http: Option<Arc<TlsConfig>>,
    handshake_timeout: Duration,
}

impl Security {
    /// Reads the certificates and the key file; any problem stops the server from starting.
    pub fn load(config: &SecurityConfig) -> Result<Security> {
        let keys = match &config.api_keys {
            Some(file) => Keys::load(file.clone())?,
            None => Keys::open(),
        };
        let (tls_grpc, tls_http) = match &config.tls {
            Some(files) => (
                Some(Arc::new(TlsConfig::load(files, &[b"h2"])?)),
                // HTTP/1.1 only: the WebSocket upgrade is an HTTP/1.1 one.
                Some(Arc::new(TlsConfig::load(files, &[b"http/1.1"])?)),
            ),
            None => (None, None),
        };
        let origins = OriginPolicy {
            ws: AllowList::new(&config.ws_origins)?,
            cors: AllowList::new(&config.cors_origins)?,
        };
        Ok(Security {
            keys: Arc::new(keys),
            open: config.open_endpoints,
            origins: Arc::new(origins),
            tls_grpc,
            tls_http,
            handshake_timeout: config.tls_handshake_timeout,
        })
    }

    pub fn tls(&self) -> bool {
        self.tls_grpc.is_some()
    }

    pub fn keys_enabled(&self) -> bool {
        self.keys.enabled()
    }

    /// Whether the gRPC health service answers without a key (as `/readyz` does).
    pub fn grpc_health_open(&self) -> bool {
        !self.keys.enabled() || self.open.readyz
    }

    pub fn grpc_interceptor(&self) -> KeyInterceptor {
        KeyInterceptor::new(self.keys.clone())
    }

    /// The HTTP router with the key check inside, the origin check around it and the CORS
    /// layer outermost (a preflight carries no key).
    pub fn http_router(&self, router: axum::Router) -> axum::Router {
        let keys = HttpKeys {
            keys: self.keys.clone(),
            open: self.open,
        };
        let router = router
            .layer(axum::middleware::from_fn_with_state(
                keys,
                super::auth::http::require_key,
            ))
            .layer(axum::middleware::from_fn_with_state(
                self.origins.clone(),
                super::origin::check_origin,
            ));
        match self.origins.cors_layer() {
            Some(cors) => router.layer(cors),
            None => router,
        }
    }

    pub fn grpc_incoming(&self, listener: TcpListener) -> Result<Incoming> {
        Incoming::start(
            listener,
            self.tls_grpc.clone(),
            self.handshake_timeout,
            "gRPC",
        )
        .map_err(|e| Error::io("gRPC socket", e))
    }

    pub fn http_incoming(&self, listener: TcpListener) -> Result<Incoming> {
        Incoming::start(
            listener,
            self.tls_http.clone(),
            self.handshake_timeout,
            "HTTP",
        )
        .map_err(|e| Error::io("HTTP socket", e))
    }

    /// Reads the certificates and the key file again. What fails to load is logged and the
    /// old one stays in use; open connections and streams are not touched.
    pub fn reload(&self) {
        for (tls, port) in [(&self.tls_grpc, "gRPC"), (&self.tls_http, "HTTP")] {
            if let Some(tls) = tls {
                match tls.reload() {
                    Ok(()) => tracing::info!("reloaded the {port} port's TLS certificate"),
                    Err(e) => {
                        tracing::error!("TLS certificate not reloaded, the old one stays: {e}")
                    }
                }
            }
        }
        if self.keys.enabled() {
            match self.keys.reload() {
                Ok(n) => tracing::info!("reloaded the API keys: {n}"),
                Err(e) => tracing::error!("API keys not reloaded, the old ones stay: {e}"),
            }
        }
    }

    /// Reloads on every SIGHUP, when there is something to reload (otherwise SIGHUP keeps its
    /// default meaning and ends the process). Registers at once, so that a SIGHUP right after
    /// the ready line reloads instead of killing the server.
    pub fn reload_on_sighup(self: &Arc<Self>) -> Result<()> {
        if !self.tls() && !self.keys_enabled() {
            return Ok(());
        }
        #[cfg(unix)]
        {
            use tokio::signal::unix::{signal, SignalKind};
            let mut hup = signal(SignalKind::hangup())
                .map_err(|e| Error::Internal(format!("SIGHUP handler: {e}")))?;
            let security = self.clone();
            tokio::spawn(async move {
                while hup.recv().await.is_some() {
                    security.reload();
                }
            });
        }
        Ok(())
    }
}
