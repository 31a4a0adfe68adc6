//! API keys on the HTTP port: a middleware that lets the open endpoints through and, for the
//! rest of the API (`/v1/…`, and `/metrics` unless it is open), reads the key from
//! `Authorization: Bearer KEY` or, for a WebSocket, from a `bearer.KEY` subprotocol, and puts
//! the caller's [`Access`] in the request's extensions or answers 401. The page's files are
//! always open: they hold nothing a key protects.

use super::grpc::bearer_token;
use super::{Access, Keys, WS_KEY_PROTOCOL_PREFIX};
use crate::server::http::error_response;
use axum::extract::{Request, State};
use axum::http::{header, HeaderMap, HeaderValue};
use axum::middleware::Next;
use axum::response::Response;
use std::sync::Arc;

/// Which of the operational endpoints answer without a key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OpenEndpoints {
    pub healthz: bool,
    pub readyz: bool,
    pub metrics: bool,
}

impl Default for OpenEndpoints {
    /// Probes open, metrics behind a key.
    fn default() -> Self {
        OpenEndpoints {
            healthz: true,
            readyz: true,
            metrics: false,
        }
    }
}

impl OpenEndpoints {
    /// From names as `--open-endpoints` takes them: `healthz`, `readyz`, `metrics`, or `none`.
    pub fn parse(names: &[String]) -> crate::Result<OpenEndpoints> {
        let mut open = OpenEndpoints {
            healthz: false,
            readyz: false,
            metrics: false,
        };
        for name in names {
            match name.trim().trim_start_matches('/') {
                "healthz" => open.healthz = true,
                "readyz" => open.readyz = true,
                "metrics" => open.metrics = true,
                "none" | "" => {}
                other => {
                    return Err(crate::Error::invalid(format!(
                        "--open-endpoints {other:?}: healthz, readyz, metrics or none"
                    )))
                }
            }
        }
        Ok(open)
    }

    fn needs_key(&self, path: &str) -> bool {
        match path {
            "/healthz" => !self.healthz,
            "/readyz" => !self.readyz,
            "/metrics" => !self.metrics,
            p => p.starts_with("/v1/") || p == "/v1",
        }
    }
}

/// What the middleware needs.
#[derive(Debug, Clone)]
pub struct HttpKeys {
    pub keys: Arc<Keys>,
    pub open: OpenEndpoints,
}

pub async fn require_key(
    State(auth): State<HttpKeys>,
    mut request: Request,
    next: Next,
) -> Response {
    if !auth.keys.enabled() {
        request.extensions_mut().insert(Access::Open);
        return next.run(request).await;
    }
    if !auth.open.needs_key(request.uri().path()) {
        return next.run(request).await;
    }
    match auth.keys.authenticate(presented_key(request.headers())) {
        Ok(access) => {
            request.extensions_mut().insert(access);
            next.run(request).await
        }
        Err(e) => {
            let mut response = error_response(&e);
            response
                .headers_mut()
                .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
            response
        }
    }
}

/// The key of `Authorization: Bearer KEY`, else of a `bearer.KEY` WebSocket subprotocol.
fn presented_key(headers: &HeaderMap) -> Option<&str> {
    if let Some(value) = headers.get(header::AUTHORIZATION) {
        return value.to_str().ok().and_then(bearer_token);
    }
    headers
        .get_all(header::SEC_WEBSOCKET_PROTOCOL)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .find_map(|p| p.trim().strip_prefix(WS_KEY_PROTOCOL_PREFIX))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_key_comes_from_the_header_or_the_subprotocol() {
        let mut h = HeaderMap::new();
        assert_eq!(presented_key(&h), None);
        h.insert(
            header::SEC_WEBSOCKET_PROTOCOL,
            HeaderValue::from_static("qpgesture.v1, bearer.k1"),
        );
        assert_eq!(presented_key(&h), Some("k1"));
        h.insert(header::AUTHORIZATION, HeaderValue::from_static("bearer k2"));
        assert_eq!(presented_key(&h), Some("k2"));
        h.insert(header::AUTHORIZATION, HeaderValue::from_static("Basic k2"));
        assert_eq!(presented_key(&h), None);
    }

    #[test]
    fn open_endpoints_parse_and_decide() {
        let open = OpenEndpoints::parse(&["/metrics".into(), "healthz".into()]).unwrap();
        assert!(!open.needs_key("/metrics") && !open.needs_key("/healthz"));
        assert!(open.needs_key("/readyz") && open.needs_key("/v1/stream"));
        assert!(!open.needs_key("/") && !open.needs_key("/app/main.js"));
        assert!(OpenEndpoints::parse(&["info".into()]).is_err());
    }
}
