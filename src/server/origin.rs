//! Which web pages may use the HTTP port from a browser. Browsers name the page's origin in the
//! `Origin` header; other clients send none and are not concerned.
//!
//! - A WebSocket upgrade to `/v1/stream` from another origin than the server's own is refused
//!   (403) unless `--ws-origin` lists it: browsers let any page open a WebSocket anywhere.
//! - A request that changes something (not GET, HEAD or OPTIONS) from another origin is refused
//!   (403) unless `--cors-origin` lists it, so that no page can fire a request blind.
//! - `--cors-origin` also answers CORS preflights and adds `Access-Control-Allow-Origin`, so
//!   that a listed page may read the API's answers.
//!
//! "The server's own" origin is the one whose host and port are the request's `Host`.

use super::http_bodies::ErrorBody;
use axum::extract::{Request, State};
use axum::http::{header, HeaderMap, HeaderValue, Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::Json;
use std::sync::Arc;
use std::time::Duration;
use tower_http::cors::{AllowOrigin, CorsLayer};

/// Origins as the flags give them: `scheme://host[:port]`, or `*` for any.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct AllowList {
    origins: Vec<String>,
    any: bool,
}

impl AllowList {
    pub fn new(origins: &[String]) -> crate::Result<AllowList> {
        let mut list = AllowList::default();
        for o in origins.iter().map(|o| o.trim()).filter(|o| !o.is_empty()) {
            if o == "*" {
                list.any = true;
            } else if o == "null" || o.contains("://") {
                list.origins
                    .push(o.trim_end_matches('/').to_ascii_lowercase());
            } else {
                return Err(crate::Error::invalid(format!(
                    "origin {o:?}: scheme://host[:port], null or *"
                )));
            }
        }
        Ok(list)
    }

    pub fn is_empty(&self) -> bool {
        !self.any && self.origins.is_empty()
    }

    fn allows(&self, origin: &str) -> bool {
        self.any || self.origins.iter().any(|o| o.eq_ignore_ascii_case(origin))
    }
}

/// The two lists.
#[derive(Debug, Clone, Default)]
pub struct OriginPolicy {
    pub ws: AllowList,
    pub cors: AllowList,
}

impl OriginPolicy {
    /// The CORS layer for the listed origins (`None`: no CORS, same origin only).
    pub fn cors_layer(&self) -> Option<CorsLayer> {
        if self.cors.is_empty() {
            return None;
        }
        let allow = if self.cors.any {
            AllowOrigin::any()
        } else {
            let values: Vec<HeaderValue> = self
                .cors
                .origins
                .iter()
                .filter_map(|o| HeaderValue::from_str(o).ok())
                .collect();
            AllowOrigin::list(values)
        };
        Some(
            CorsLayer::new()
                .allow_origin(allow)
                .allow_methods([Method::GET, Method::POST])
                .allow_headers([header::AUTHORIZATION, header::CONTENT_TYPE])
                .max_age(Duration::from_secs(600)),
        )
    }
}

pub async fn check_origin(
    State(policy): State<Arc<OriginPolicy>>,
    request: Request,
    next: Next,
) -> Response {
    let Some(origin) = request
        .headers()
        .get(header::ORIGIN)
        .map(|o| o.to_str().unwrap_or("?"))
    else {
        return next.run(request).await;
    };
    let headers = request.headers();
    let same = same_origin(origin, headers);
    let upgrade = headers
        .get(header::UPGRADE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.eq_ignore_ascii_case("websocket"));
    let refused = if upgrade {
        !same && !policy.ws.allows(origin)
    } else {
        let safe = matches!(
            *request.method(),
            Method::GET | Method::HEAD | Method::OPTIONS
        );
        !safe && !same && !policy.cors.allows(origin)
    };
    if refused {
        let flag = if upgrade {
            "--ws-origin"
        } else {
            "--cors-origin"
        };
        let shown: String = origin.chars().take(100).collect();
        let body = ErrorBody {
            error: "permission_denied",
            message: format!("requests from the page at {shown:?} are not allowed (the server's {flag} lists the pages that may)"),
        };
        return (StatusCode::FORBIDDEN, Json(body)).into_response();
    }
    next.run(request).await
}

/// Whether `origin` (`scheme://host[:port]`) is the server's own: its host and port are the
/// request's `Host`.
fn same_origin(origin: &str, headers: &HeaderMap) -> bool {
    let Some(host) = headers.get(header::HOST).and_then(|h| h.to_str().ok()) else {
        return false;
    };
    origin
        .split_once("://")
        .is_some_and(|(_, authority)| authority.eq_ignore_ascii_case(host))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_origin_is_the_host_header() {
        let mut h = HeaderMap::new();
        h.insert(header::HOST, HeaderValue::from_static("example.org:8080"));
        assert!(same_origin("https://example.org:8080", &h));
        assert!(same_origin("http://EXAMPLE.org:8080", &h));
        assert!(!same_origin("http://example.org", &h));
        assert!(!same_origin("http://evil.example:8080", &h));
        assert!(!same_origin("null", &h));
    }

    #[test]
    fn lists_parse() {
        let l = AllowList::new(&["https://a.example/".into()]).unwrap();
        assert!(l.allows("https://a.example") && !l.allows("https://b.example"));
        assert!(AllowList::new(&["*".into()]).unwrap().allows("x"));
        assert!(AllowList::new(&["a.example".into()]).is_err());
        assert!(AllowList::new(&[]).unwrap().is_empty());
    }
}
