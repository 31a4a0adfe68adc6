//! The core error's kinds, mapped once to gRPC status codes, once to HTTP status codes and once
//! to WebSocket close codes.

use crate::{Error, ErrorKind};

pub fn grpc_code(kind: ErrorKind) -> tonic::Code {
    match kind {
        ErrorKind::InvalidInput => tonic::Code::InvalidArgument,
        ErrorKind::NotFound => tonic::Code::NotFound,
        ErrorKind::Mismatch => tonic::Code::FailedPrecondition,
        ErrorKind::Unavailable => tonic::Code::Unavailable,
        ErrorKind::Exhausted => tonic::Code::ResourceExhausted,
        ErrorKind::TimedOut => tonic::Code::DeadlineExceeded,
        ErrorKind::Unauthenticated => tonic::Code::Unauthenticated,
        ErrorKind::PermissionDenied => tonic::Code::PermissionDenied,
        ErrorKind::QuotaExceeded => tonic::Code::ResourceExhausted,
        ErrorKind::Io | ErrorKind::Internal => tonic::Code::Internal,
    }
}

pub fn grpc_status(err: &Error) -> tonic::Status {
    tonic::Status::new(grpc_code(err.kind()), err.to_string())
}

pub fn http_status(kind: ErrorKind) -> axum::http::StatusCode {
    use axum::http::StatusCode;
    match kind {
        ErrorKind::InvalidInput => StatusCode::BAD_REQUEST,
        ErrorKind::NotFound => StatusCode::NOT_FOUND,
        ErrorKind::Mismatch => StatusCode::UNPROCESSABLE_ENTITY,
        ErrorKind::Unavailable => StatusCode::SERVICE_UNAVAILABLE,
        ErrorKind::Exhausted => StatusCode::TOO_MANY_REQUESTS,
        ErrorKind::TimedOut => StatusCode::REQUEST_TIMEOUT,
        ErrorKind::Unauthenticated => StatusCode::UNAUTHORIZED,
        ErrorKind::PermissionDenied => StatusCode::FORBIDDEN,
        ErrorKind::QuotaExceeded => StatusCode::TOO_MANY_REQUESTS,
        ErrorKind::Io | ErrorKind::Internal => StatusCode::INTERNAL_SERVER_ERROR,
    }
}

/// WebSocket close codes (RFC 6455 §7.4 and the registered 1013 "try again later").
pub fn ws_close_code(kind: ErrorKind) -> u16 {
    match kind {
        // 1007: invalid data; 1008: policy violation.
        ErrorKind::InvalidInput | ErrorKind::Mismatch => 1007,
        ErrorKind::NotFound => 1008,
        ErrorKind::Unavailable | ErrorKind::Exhausted => 1013,
        ErrorKind::TimedOut => 1008,
        // A key's own limits are policy, not the server's load: retrying at once will not help.
        ErrorKind::Unauthenticated | ErrorKind::PermissionDenied | ErrorKind::QuotaExceeded => 1008,
        ErrorKind::Io | ErrorKind::Internal => 1011,
    }
}

/// A stable lower-case name of a kind, for metrics labels and JSON.
pub fn kind_name(kind: ErrorKind) -> &'static str {
    match kind {
        ErrorKind::InvalidInput => "invalid_input",
        ErrorKind::NotFound => "not_found",
        ErrorKind::Mismatch => "mismatch",
        ErrorKind::Unavailable => "unavailable",
        ErrorKind::Exhausted => "exhausted",
        ErrorKind::TimedOut => "timed_out",
        ErrorKind::Unauthenticated => "unauthenticated",
        ErrorKind::PermissionDenied => "permission_denied",
        ErrorKind::QuotaExceeded => "quota_exceeded",
        ErrorKind::Io => "io",
        ErrorKind::Internal => "internal",
    }
}
