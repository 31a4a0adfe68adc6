//! The JSON bodies the HTTP front end answers with, as types: an error, `GET /v1/info`. Field
//! names are camelCase, as in the proto's JSON form.

use super::config::Limits;
use super::errors::kind_name;
use super::proto as pb;
use crate::Error;
use serde::Serialize;

/// `{"error": KIND, "message": ...}`: every refusal over HTTP.
#[derive(Debug, Serialize)]
pub struct ErrorBody {
    pub error: &'static str,
    pub message: String,
}

impl ErrorBody {
    pub fn of(e: &Error) -> ErrorBody {
        ErrorBody {
            error: kind_name(e.kind()),
            message: e.to_string(),
        }
    }
}

/// `GET /v1/info`: the version, databases (as gRPC `ListDatabases` gives them), limits and load.
#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct InfoBody {
    pub version: &'static str,
    pub default_database: String,
    pub databases: Vec<DatabaseBody>,
    pub limits: LimitsBody,
    pub active_streams: usize,
    pub ready: bool,
    pub targets: Vec<String>,
}

/// One served database. Counts are JSON numbers (not proto3 JSON's strings for 64-bit values):
/// the page and clients read them as numbers.
#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct DatabaseBody {
    pub name: String,
    pub is_default: bool,
    pub positions: u64,
    pub seconds: f64,
    pub codebook_size: u32,
    pub sentences: u64,
    pub audio_features: bool,
    pub file_bytes: u64,
}

impl From<pb::DatabaseInfo> for DatabaseBody {
    fn from(d: pb::DatabaseInfo) -> DatabaseBody {
        DatabaseBody {
            name: d.name,
            is_default: d.is_default,
            positions: d.positions,
            seconds: d.seconds,
            codebook_size: d.codebook_size,
            sentences: d.sentences,
            audio_features: d.audio_features,
            file_bytes: d.file_bytes,
        }
    }
}

/// The limits a client may run into, durations in seconds or milliseconds as named.
#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct LimitsBody {
    pub max_streams: usize,
    pub max_message_bytes: usize,
    pub max_chunk_seconds: f64,
    pub max_stream_seconds: f64,
    pub idle_timeout_seconds: f64,
    pub output_queue: usize,
    pub slow_reader_seconds: f64,
    pub word_wait_ms: u64,
    pub max_word_wait_ms: u64,
    pub max_word_lead_seconds: f64,
    pub shutdown_grace_seconds: f64,
    pub min_sample_rate: u32,
    pub max_word_chars: usize,
    pub max_context_words: usize,
    pub header_timeout_seconds: f64,
    pub body_timeout_seconds: f64,
}

impl From<&Limits> for LimitsBody {
    fn from(l: &Limits) -> LimitsBody {
        LimitsBody {
            max_streams: l.max_streams,
            max_message_bytes: l.max_message_bytes,
            max_chunk_seconds: l.max_chunk_seconds,
            max_stream_seconds: l.max_stream_seconds,
            idle_timeout_seconds: l.idle_timeout.as_secs_f64(),
            output_queue: l.output_queue,
            slow_reader_seconds: l.slow_reader_timeout.as_secs_f64(),
            word_wait_ms: millis(l.word_wait),
            max_word_wait_ms: millis(l.max_word_wait),
            max_word_lead_seconds: l.max_word_lead_seconds,
            shutdown_grace_seconds: l.shutdown_grace.as_secs_f64(),
            min_sample_rate: l.input.min_sample_rate,
            max_word_chars: l.input.max_word_chars,
            max_context_words: l.input.max_context_words,
            header_timeout_seconds: l.header_timeout.as_secs_f64(),
            body_timeout_seconds: l.body_timeout.as_secs_f64(),
        }
    }
}

fn millis(d: std::time::Duration) -> u64 {
    u64::try_from(d.as_millis()).unwrap_or(u64::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_limits_body_names_every_limit_in_camel_case() {
        let body = serde_json::to_value(LimitsBody::from(&Limits::default())).unwrap();
        let names: Vec<&str> = body
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        assert_eq!(names.len(), 16);
        assert!(names.contains(&"slowReaderSeconds") && names.contains(&"maxContextWords"));
        assert_eq!(body["wordWaitMs"], 300);
        assert_eq!(body["minSampleRate"], 8000);
    }

    #[test]
    fn an_error_body_is_its_kind_and_message() {
        let body = serde_json::to_value(ErrorBody::of(&Error::invalid("no"))).unwrap();
        assert_eq!(body["error"], "invalid_input");
        assert!(body["message"].as_str().unwrap().contains("no"));
    }
}
