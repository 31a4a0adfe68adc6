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
        ErrorKind::TooLarge => tonic::Code::ResourceExhausted,
        ErrorKind::Protocol => tonic::Code::InvalidArgument,
        ErrorKind::Io | ErrorKind::Internal => tonic::Code::Internal,
    }
}

/// The most characters of a status message: it travels in the `grpc-message` header, which
/// standard clients cap at 16 KiB after percent-encoding (up to 12 bytes a character).
pub const MAX_STATUS_CHARS: usize = 1024;

/// The error as a gRPC status; its message is cut to [`MAX_STATUS_CHARS`] (messages quote
/// client input cut already, see [`crate::error::echo`]; this is the last guard).
pub fn grpc_status(err: &Error) -> tonic::Status {
    let message = err.to_string();
    let message = crate::error::truncated(&message, MAX_STATUS_CHARS);
    tonic::Status::new(grpc_code(err.kind()), message.into_owned())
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
        ErrorKind::TooLarge => StatusCode::PAYLOAD_TOO_LARGE,
        ErrorKind::Protocol => StatusCode::BAD_REQUEST,
        ErrorKind::Io | ErrorKind::Internal => StatusCode::INTERNAL_SERVER_ERROR,
    }
}

/// WebSocket close codes (RFC 6455 §7.4 and the registered 1013 "try again later").
pub fn ws_close_code(kind: ErrorKind) -> u16 {
    match kind {
        // 1002: protocol error; 1007: invalid data; 1008: policy violation; 1009: too big.
        ErrorKind::Protocol => 1002,
        ErrorKind::InvalidInput | ErrorKind::Mismatch => 1007,
        ErrorKind::TooLarge => 1009,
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
        ErrorKind::TooLarge => "too_large",
        ErrorKind::Protocol => "protocol",
        ErrorKind::Io => "io",
        ErrorKind::Internal => "internal",
    }
}
