//! The one error type of the core. Front ends map [`ErrorKind`] once each: to gRPC status codes,
//! to HTTP status codes and to process exit codes.

use std::path::PathBuf;

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// What kind of failure an [`Error`] is, for the front ends' mappings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The caller's input is malformed or out of range.
    InvalidInput,
    /// A named file, model, database or take does not exist.
    NotFound,
    /// A model, database or file does not fit what the code needs.
    Mismatch,
    /// A needed runtime part (ONNX Runtime, espeak-ng) is missing or failed, or the server is
    /// shutting down.
    Unavailable,
    /// A limit was reached: too many streams, a reader too slow for its output queue.
    Exhausted,
    /// A time limit passed (an idle stream).
    TimedOut,
    /// The caller did not say who it is, or is no one the server knows.
    Unauthenticated,
    /// The caller is known but may not use what it asked for.
    PermissionDenied,
    /// The caller has used up its own share (its concurrent streams), not the server's.
    QuotaExceeded,
    /// A request or message larger than the limit.
    TooLarge,
    /// The peer broke its transport's protocol (a malformed WebSocket frame).
    Protocol,
    /// Reading or writing failed (a file that does not exist is [`ErrorKind::NotFound`]).
    Io,
    /// A bug or an impossible state.
    Internal,
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A malformed text file; `line` is 1-based.
    #[error("{path}:{line}: {message}")]
    Parse {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{0}")]
    InvalidInput(String),
    #[error("{0}")]
    NotFound(String),
    /// A model card, database or file that does not fit: `what` names the thing, `message` the
    /// difference.
    #[error("{what}: {message}")]
    Mismatch { what: String, message: String },
    #[error("{0}")]
    Unavailable(String),
    #[error("{0}")]
    Exhausted(String),
    #[error("{0}")]
    TimedOut(String),
    #[error("{0}")]
    Unauthenticated(String),
    #[error("{0}")]
    PermissionDenied(String),
    #[error("{0}")]
    QuotaExceeded(String),
    #[error("{0}")]
    TooLarge(String),
    #[error("{0}")]
    Protocol(String),
    #[error("{0}")]
    Internal(String),
}

impl Error {
    /// The same error of the same kind, its message prefixed with `what` (the take or file it
    /// concerns). I/O and parse errors already name their file and are returned unchanged.
    pub fn context(self, what: impl std::fmt::Display) -> Error {
        match self {
            Error::InvalidInput(m) => Error::InvalidInput(format!("{what}: {m}")),
            Error::NotFound(m) => Error::NotFound(format!("{what}: {m}")),
            Error::Mismatch { what: w, message } => Error::Mismatch {
                what: format!("{what}: {w}"),
                message,
            },
            Error::Unavailable(m) => Error::Unavailable(format!("{what}: {m}")),
            Error::Exhausted(m) => Error::Exhausted(format!("{what}: {m}")),
            Error::TimedOut(m) => Error::TimedOut(format!("{what}: {m}")),
            Error::Unauthenticated(m) => Error::Unauthenticated(format!("{what}: {m}")),
            Error::PermissionDenied(m) => Error::PermissionDenied(format!("{what}: {m}")),
            Error::QuotaExceeded(m) => Error::QuotaExceeded(format!("{what}: {m}")),
            Error::TooLarge(m) => Error::TooLarge(format!("{what}: {m}")),
            Error::Protocol(m) => Error::Protocol(format!("{what}: {m}")),
            Error::Internal(m) => Error::Internal(format!("{what}: {m}")),
            e @ (Error::Io { .. } | Error::Parse { .. }) => e,
        }
    }

    pub fn kind(&self) -> ErrorKind {
        match self {
            // A file that is not there is the caller's to fix, as a missing model or take is.
            Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
                ErrorKind::NotFound
            }
            Error::Io { .. } => ErrorKind::Io,
            Error::Parse { .. } | Error::InvalidInput(_) => ErrorKind::InvalidInput,
            Error::NotFound(_) => ErrorKind::NotFound,
            Error::Mismatch { .. } => ErrorKind::Mismatch,
            Error::Unavailable(_) => ErrorKind::Unavailable,
            Error::Exhausted(_) => ErrorKind::Exhausted,
            Error::TimedOut(_) => ErrorKind::TimedOut,
            Error::Unauthenticated(_) => ErrorKind::Unauthenticated,
            Error::PermissionDenied(_) => ErrorKind::PermissionDenied,
            Error::QuotaExceeded(_) => ErrorKind::QuotaExceeded,
            Error::TooLarge(_) => ErrorKind::TooLarge,
            Error::Protocol(_) => ErrorKind::Protocol,
            Error::Internal(_) => ErrorKind::Internal,
        }
    }

    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    pub fn parse(path: impl Into<PathBuf>, line: usize, message: impl Into<String>) -> Self {
        Error::Parse {
            path: path.into(),
            line,
            message: message.into(),
        }
    }

    pub fn invalid(message: impl Into<String>) -> Self {
        Error::InvalidInput(message.into())
    }

    pub fn mismatch(what: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Mismatch {
            what: what.into(),
            message: message.into(),
        }
    }
}

/// The most characters of a client's input that a message quotes (see [`echo`]).
pub const ECHO_CHARS: usize = 64;

/// `text` cut to at most `max` characters, on a character boundary, with "…" when cut.
pub fn truncated(text: &str, max: usize) -> std::borrow::Cow<'_, str> {
    match text.char_indices().nth(max) {
        None => std::borrow::Cow::Borrowed(text),
        Some((end, _)) => std::borrow::Cow::Owned(format!("{}…", &text[..end])),
    }
}

/// A client's input as a message quotes it: in quotes, escaped, cut to [`ECHO_CHARS`]
/// characters. Every message that echoes what a client sent uses it, so that an error's text
/// (a gRPC status travels in a header) stays small whatever the input.
pub fn echo(text: &str) -> String {
    format!("{:?}", truncated(text, ECHO_CHARS))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn echoed_input_is_cut_on_a_character_boundary() {
        assert_eq!(truncated("hello", 5), "hello");
        assert_eq!(truncated("hello", 4), "hell…");
        assert_eq!(truncated("ééé", 2), "éé…");
        assert_eq!(truncated("", 0), "");
        let long = "ü".repeat(20_000);
        let e = echo(&long);
        assert_eq!(e.chars().count(), ECHO_CHARS + 3);
        assert!(e.starts_with("\"üü") && e.ends_with("…\""), "{e}");
        assert_eq!(echo("a\"b"), "\"a\\\"b\"");
    }
}
