//! API keys on the gRPC port: an interceptor that reads `authorization: Bearer KEY` from the
//! metadata and puts the caller's [`Access`] in the request's extensions, or answers
//! UNAUTHENTICATED. Handlers take the access with [`access_of`].

use super::{Access, Keys, BEARER};
use crate::server::errors::grpc_status;
use crate::Error;
use std::sync::Arc;
use tonic::{Request, Status};

/// The interceptor for the services that need a key (the gesture service, reflection).
#[derive(Debug, Clone)]
pub struct KeyInterceptor {
    keys: Arc<Keys>,
}

impl KeyInterceptor {
    pub fn new(keys: Arc<Keys>) -> KeyInterceptor {
        KeyInterceptor { keys }
    }
}

impl tonic::service::Interceptor for KeyInterceptor {
    fn call(&mut self, mut request: Request<()>) -> Result<Request<()>, Status> {
        let key = request
            .metadata()
            .get("authorization")
            .and_then(|v| v.to_str().ok())
            .and_then(bearer_token);
        let access = self.keys.authenticate(key).map_err(|e| grpc_status(&e))?;
        request.extensions_mut().insert(access);
        Ok(request)
    }
}

/// The token of an `authorization` value `Bearer TOKEN` (the scheme in any case).
pub fn bearer_token(value: &str) -> Option<&str> {
    let scheme = value.get(..BEARER.len())?;
    scheme
        .eq_ignore_ascii_case(BEARER)
        .then(|| value[BEARER.len()..].trim())
}

/// The access the interceptor gave the request. A request without one (a service wired without
/// the interceptor) is refused rather than served open.
pub fn access_of<T>(request: &Request<T>) -> Result<Access, Status> {
    request
        .extensions()
        .get::<Access>()
        .cloned()
        .ok_or_else(|| {
            grpc_status(&Error::Internal(
                "the request passed no API key check".into(),
            ))
        })
}
