//! One load-test stream: its own connection, a sender on the real-time schedule, and a reader
//! that times every reply.

use super::report::StreamResult;
use super::{Timeline, CHUNK_SECONDS, SAMPLE_RATE};
use crate::server::proto as pb;
use pb::gesture_service_client::GestureServiceClient;
use pb::stream_request::Event as Req;
use pb::stream_response::Event as Resp;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;

/// What one stream sends.
#[derive(Debug, Clone)]
pub struct StreamSpec {
    pub url: String,
    pub database: String,
    pub seed: u64,
    pub frame_format: pb::FrameFormat,
    pub words_ahead: f64,
    pub word_wait_ms: Option<u32>,
    pub input: Timeline,
}

/// How long past its audio a stream may take before it counts as stuck.
const SLACK: Duration = Duration::from_secs(120);

/// Runs one stream; every failure ends up in the result, never as a panic.
pub async fn run_stream(spec: StreamSpec) -> StreamResult {
    let limit = Duration::from_secs_f64(spec.input.seconds) + SLACK;
    match tokio::time::timeout(limit, stream(spec)).await {
        Ok(r) => r,
        Err(_) => StreamResult::failed("client_timeout"),
    }
}

async fn stream(spec: StreamSpec) -> StreamResult {
    let endpoint = match tonic::transport::Endpoint::from_shared(spec.url.clone()) {
        Ok(e) => e.connect_timeout(Duration::from_secs(10)),
        Err(_) => return StreamResult::failed("bad_url"),
    };
    let channel = match endpoint.connect().await {
        Ok(c) => c,
        Err(_) => return StreamResult::failed("connect"),
    };
    let mut client = GestureServiceClient::new(channel).max_decoding_message_size(usize::MAX);
    let (tx, rx) = mpsc::channel::<pb::StreamRequest>(64);
    let t0 = Instant::now();
    let seconds = spec.input.seconds;
    let config = pb::StreamConfig {
        database: spec.database.clone(),
        sample_rate: SAMPLE_RATE,
        encoding: pb::AudioEncoding::PcmS16le as i32,
        channels: 1,
        frame_format: spec.frame_format as i32,
        seed: spec.seed,
        latency: Some(pb::LatencySettings {
            word_wait_ms: spec.word_wait_ms,
            lookahead_codes: None,
        }),
        without_words: spec.input.words.is_empty(),
        ..Default::default()
    };
    let sender = tokio::spawn(send(tx, config, spec.input, spec.words_ahead, t0));
    let mut result = StreamResult::default();
    match client.stream_gestures(ReceiverStream::new(rx)).await {
        Ok(response) => read(response.into_inner(), t0, seconds, &mut result).await,
        Err(status) => result.error = Some(code_name(status.code())),
    }
    // The reader is done (an end, or an error): a sender still on its schedule has no one left.
    sender.abort();
    result
}

/// The config at once; chunk k when its audio ends, at t0 + (k + 1) × 100 ms, after the words
/// that start before that (plus `ahead`); then the end.
async fn send(
    tx: mpsc::Sender<pb::StreamRequest>,
    config: pb::StreamConfig,
    input: Timeline,
    ahead: f64,
    t0: Instant,
) {
    let msg = |e: Req| pb::StreamRequest { event: Some(e) };
    if tx.send(msg(Req::Config(config))).await.is_err() {
        return;
    }
    let chunk_bytes = 2 * (CHUNK_SECONDS * SAMPLE_RATE as f64) as usize;
    let mut words = input.words.into_iter().peekable();
    for (k, data) in input.pcm.chunks(chunk_bytes).enumerate() {
        let end = ((k * chunk_bytes + data.len()) / 2) as f64 / SAMPLE_RATE as f64;
        tokio::time::sleep_until((t0 + Duration::from_secs_f64(end)).into()).await;
        while let Some(w) = words.next_if(|w| w.start < end + ahead) {
            let word = pb::WordEvent {
                text: w.text,
                start: w.start,
                end: w.end,
            };
            if tx.send(msg(Req::Word(word))).await.is_err() {
                return;
            }
        }
        let audio = pb::AudioChunk {
            data: data.to_vec(),
        };
        if tx.send(msg(Req::Audio(audio))).await.is_err() {
            return;
        }
    }
    let _ = tx.send(msg(Req::End(pb::EndOfStream {}))).await;
}

/// Reads replies to the end, timing each step.
async fn read(
    mut replies: tonic::Streaming<pb::StreamResponse>,
    t0: Instant,
    seconds: f64,
    result: &mut StreamResult,
) {
    let first_audio = t0 + Duration::from_secs_f64(CHUNK_SECONDS.min(seconds));
    let mut fps = 60.0;
    let mut lookahead = 0.0;
    loop {
        let reply = match replies.message().await {
            Ok(Some(r)) => r,
            Ok(None) => {
                if !result.ended {
                    result.error = Some("no_end".into());
                }
                return;
            }
            Err(status) => {
                result.error = Some(code_name(status.code()));
                return;
            }
        };
        let now = Instant::now();
        match reply.event {
            Some(Resp::Header(h)) => {
                fps = h.fps;
                lookahead = h.match_lookahead_seconds;
            }
            Some(Resp::Step(s)) => {
                if s.index != result.steps as u64 {
                    result.error = Some("step_out_of_order".into());
                    return;
                }
                if result.steps == 0 {
                    result.first_step_ms = Some(ms(now.saturating_duration_since(first_audio)));
                }
                result.steps += 1;
                let t = s.timings.unwrap_or_default();
                result
                    .compute_ms
                    .push((t.match_us + t.text_us + t.decode_us) as f64 / 1000.0);
                // The step's audio was all spoken at t0 + (its start + the match look-ahead).
                let window = (s.first_frame as f64 / fps + lookahead).min(seconds);
                let complete = t0 + Duration::from_secs_f64(window.max(0.0));
                result.lag_ms.push(signed_ms(now, complete));
                if s.words_late {
                    result.late_steps += 1;
                }
            }
            Some(Resp::Warning(_)) => result.warnings += 1,
            Some(Resp::End(_)) => result.ended = true,
            None => {}
        }
    }
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1000.0
}

/// `a - b` in milliseconds, negative when `a` is earlier.
fn signed_ms(a: Instant, b: Instant) -> f64 {
    match a.checked_duration_since(b) {
        Some(d) => ms(d),
        None => -ms(b.duration_since(a)),
    }
}

/// The canonical gRPC name of a status code, such as `RESOURCE_EXHAUSTED`.
pub fn code_name(code: tonic::Code) -> String {
    use tonic::Code::*;
    match code {
        Ok => "OK",
        Cancelled => "CANCELLED",
        Unknown => "UNKNOWN",
        InvalidArgument => "INVALID_ARGUMENT",
        DeadlineExceeded => "DEADLINE_EXCEEDED",
        NotFound => "NOT_FOUND",
        AlreadyExists => "ALREADY_EXISTS",
        PermissionDenied => "PERMISSION_DENIED",
        ResourceExhausted => "RESOURCE_EXHAUSTED",
        FailedPrecondition => "FAILED_PRECONDITION",
        Aborted => "ABORTED",
        OutOfRange => "OUT_OF_RANGE",
        Unimplemented => "UNIMPLEMENTED",
        Internal => "INTERNAL",
        Unavailable => "UNAVAILABLE",
        DataLoss => "DATA_LOSS",
        Unauthenticated => "UNAUTHENTICATED",
    }
    .to_string()
}
