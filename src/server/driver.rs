//! One stream's life on the server, for every transport: the first message must be a config;
//! then audio, words and the end go through the session on the compute pool, and what it gives
//! goes to the client through a bounded queue. The stream ends on its end marker, an error, an
//! idle client, a client that leaves (its work is dropped at once), a reader too slow, or the
//! end of the shutdown grace. However it ends, the client learns why: the error that ends a
//! stream is kept beside the queue (see [`Outlet`]), never dropped into a full one, and the
//! transports give it after the messages queued before it.

use super::state::{AppState, Phase, StreamPermit};
use crate::corpus::Word;
use crate::stream::{
    Output, RequestBounds, Session, SessionEnd, StepOutput, StreamHeader, StreamRequest,
};
use crate::{Error, Result};
use futures::{Stream, StreamExt};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::mpsc::error::SendTimeoutError;
use tokio::sync::{mpsc, watch};

/// What a client sends, whatever the transport.
#[derive(Debug)]
pub enum Inbound {
    Config(Box<StreamRequest>),
    Audio(Vec<u8>),
    Word(Word),
    End,
}

/// What the server sends, whatever the transport.
#[derive(Debug)]
pub enum Outbound {
    Header(Box<StreamHeader>),
    Step(Box<StepOutput>),
    Warning { code: &'static str, message: String },
    End(Box<SessionEnd>),
}

/// The driver's half of a stream's output: a bounded queue of messages and, beside it, the
/// error that ended the stream, so that a reader too slow for the queue still gets it.
#[derive(Debug)]
pub struct Outlet {
    queue: mpsc::Sender<Outbound>,
    last: Arc<Mutex<Option<Error>>>,
    /// Dropped with the outlet: tells the transport that the driver has ended.
    _ended: watch::Sender<()>,
}

/// The transport's half: the queued messages, then the stream's error if it ended with one.
#[derive(Debug)]
pub struct OutboundReceiver {
    queue: mpsc::Receiver<Outbound>,
    last: Arc<Mutex<Option<Error>>>,
    ended: watch::Receiver<()>,
}

/// A stream's output with room for `capacity` queued messages.
pub fn outbound(capacity: usize) -> (Outlet, OutboundReceiver) {
    let (tx, rx) = mpsc::channel(capacity.max(1));
    let last = Arc::new(Mutex::new(None));
    let (ended_tx, ended_rx) = watch::channel(());
    (
        Outlet {
            queue: tx,
            last: last.clone(),
            _ended: ended_tx,
        },
        OutboundReceiver {
            queue: rx,
            last,
            ended: ended_rx,
        },
    )
}

impl Outlet {
    /// Keeps the error that ends the stream, for after the queued messages.
    fn fail(&self, e: Error) {
        if let Ok(mut last) = self.last.lock() {
            *last = Some(e);
        }
    }
}

impl OutboundReceiver {
    /// The next message; after the last one the stream's error, if it ended with one; then
    /// `None`.
    pub async fn recv(&mut self) -> Option<Result<Outbound>> {
        match self.queue.recv().await {
            Some(o) => Some(Ok(o)),
            None => self.last.lock().ok().and_then(|mut l| l.take()).map(Err),
        }
    }

    /// What tells when the driver has ended (its last message and error are in).
    pub fn ended(&self) -> DriverEnded {
        DriverEnded {
            signal: self.ended.clone(),
            at: None,
        }
    }

    pub fn into_stream(self) -> impl Stream<Item = Result<Outbound>> + Send {
        futures::stream::unfold(self, |mut r| async move { r.recv().await.map(|m| (m, r)) })
    }
}

/// Whether, and since when, a stream's driver has ended.
#[derive(Debug, Clone)]
pub struct DriverEnded {
    signal: watch::Receiver<()>,
    at: Option<tokio::time::Instant>,
}

impl DriverEnded {
    /// Resolves when the driver has ended.
    pub async fn wait(&mut self) {
        if self.at.is_none() {
            while self.signal.changed().await.is_ok() {}
            self.at = Some(tokio::time::Instant::now());
        }
    }

    /// `linger` after the driver ended, if it has (as far as [`DriverEnded::wait`] saw).
    pub fn deadline(&self, linger: Duration) -> Option<tokio::time::Instant> {
        self.at.map(|t| t + linger)
    }
}

/// The bounds a stream's request is checked against, from the server's limits.
pub fn request_bounds(state: &AppState) -> RequestBounds {
    let l = &state.limits;
    RequestBounds {
        default_word_wait: l.word_wait,
        max_word_wait: l.max_word_wait,
        max_chunk_seconds: l.max_chunk_seconds,
        max_stream_seconds: l.max_stream_seconds,
        max_word_lead_seconds: l.max_word_lead_seconds,
        input: l.input,
    }
}

/// Runs one stream to its end. `inbound` yields the client's messages (an `Err` for a message
/// the transport could not decode, which ends the stream with that error).
pub async fn drive<S>(state: Arc<AppState>, permit: StreamPermit, inbound: S, out: Outlet)
where
    S: Stream<Item = Result<Inbound>> + Unpin + Send,
{
    let _permit = permit;
    let result = run(&state, inbound, &out).await;
    if let Err(e) = result {
        state.metrics.error(e.kind());
        if !out.queue.is_closed() {
            tracing::debug!("stream ended: {e}");
            out.fail(e);
        }
    }
}

async fn run<S>(state: &Arc<AppState>, mut inbound: S, out: &Outlet) -> Result<()>
where
    S: Stream<Item = Result<Inbound>> + Unpin + Send,
{
    let mut phase = state.watch_phase();
    let first = next_message(state, &mut inbound, out, &mut phase, None).await?;
    let Some(request) = config_of(first)? else {
        return Ok(());
    };
    let served = state.database(&request.database)?;
    let settings = request.settings(
        &request_bounds(state),
        &served.database().header().joints,
        &state.rigs,
    )?;
    let session = compute(state, move || Session::new(served, settings)).await??;
    send(state, out, Outbound::Header(Box::new(session.header()))).await?;
    let mut session = Some(session);
    let mut first_audio: Option<Instant> = None;
    let mut first_step_seen = false;
    loop {
        let deadline = session.as_ref().and_then(Session::deadline);
        let message = next_message(state, &mut inbound, out, &mut phase, deadline).await?;
        let now = Instant::now();
        let mut s = session
            .take()
            .ok_or_else(|| Error::Internal("stream session lost".into()))?;
        let (s, outputs, end) = match message {
            None if deadline.is_some_and(|d| d <= now) => {
                let (s, r) = compute(state, move || {
                    let r = s.on_deadline(now);
                    (s, r)
                })
                .await?;
                (s, r?, None)
            }
            None => {
                return Err(Error::invalid(
                    "the client closed the stream without its end marker",
                ))
            }
            Some(Inbound::Config(_)) => {
                return Err(Error::invalid("a second config: a stream has exactly one"))
            }
            Some(Inbound::Audio(bytes)) => {
                first_audio.get_or_insert(now);
                let (s, r) = compute(state, move || {
                    let r = s.push_audio(&bytes, now);
                    (s, r)
                })
                .await?;
                (s, r?, None)
            }
            Some(Inbound::Word(w)) => {
                let (s, r) = compute(state, move || {
                    let r = s.push_word(w, now);
                    (s, r)
                })
                .await?;
                (s, r?, None)
            }
            Some(Inbound::End) => {
                let (s, r) = compute(state, move || {
                    let r = s.end(now);
                    (s, r)
                })
                .await?;
                let mut end = r?;
                let outputs = std::mem::take(&mut end.outputs);
                (s, outputs, Some(end))
            }
        };
        session = Some(prefetch_text(state, s).await?);
        for o in outputs {
            if matches!(o, Output::Step(_)) && !first_step_seen {
                first_step_seen = true;
                if let Some(t) = first_audio {
                    state
                        .metrics
                        .first_step_latency_seconds
                        .observe(t.elapsed().as_secs_f64());
                }
            }
            send(state, out, to_outbound(state, o)).await?;
        }
        if let Some(end) = end {
            send(state, out, Outbound::End(Box::new(end))).await?;
            return Ok(());
        }
    }
}

/// The stream's config from its first message (`None` when the client left before sending
/// one); anything else first is an error.
fn config_of(first: Option<Inbound>) -> Result<Option<Box<StreamRequest>>> {
    match first {
        Some(Inbound::Config(c)) => Ok(Some(c)),
        Some(Inbound::Audio(_)) => Err(Error::invalid(
            "audio before the config: the first message must be a config",
        )),
        Some(Inbound::Word(_)) => Err(Error::invalid(
            "a word before the config: the first message must be a config",
        )),
        Some(Inbound::End) => Err(Error::invalid(
            "the end before the config: the first message must be a config",
        )),
        None => Ok(None),
    }
}

fn to_outbound(state: &AppState, o: Output) -> Outbound {
    match o {
        Output::Step(step) => {
            let m = &state.metrics;
            m.steps.inc();
            if step.words_late {
                m.late_steps.inc();
            }
            m.step_compute_seconds
                .observe(step.timings.compute_us() as f64 * 1e-6);
            m.step_latency_seconds
                .observe(step.timings.latency_us as f64 * 1e-6);
            Outbound::Step(step)
        }
        Output::Warning { code, message } => Outbound::Warning { code, message },
    }
}

/// The next client message: `None` when the client ended the stream (or, with a `deadline`,
/// when it passed first). Errors on an idle client, a client that left, and the end of the
/// shutdown grace.
async fn next_message<S>(
    state: &AppState,
    inbound: &mut S,
    out: &Outlet,
    phase: &mut tokio::sync::watch::Receiver<Phase>,
    deadline: Option<Instant>,
) -> Result<Option<Inbound>>
where
    S: Stream<Item = Result<Inbound>> + Unpin + Send,
{
    let idle = tokio::time::sleep(state.limits.idle_timeout);
    tokio::pin!(idle);
    loop {
        let grace = match *phase.borrow() {
            Phase::Running => None,
            Phase::Draining { deadline } => Some(deadline),
        };
        tokio::select! {
            m = inbound.next() => return m.transpose(),
            _ = &mut idle => {
                return Err(Error::TimedOut(format!(
                    "no message for {} s: the stream was idle",
                    state.limits.idle_timeout.as_secs_f64()
                )))
            }
            _ = out.queue.closed() => return Err(Error::Unavailable("the client left".into())),
            _ = sleep_until(deadline) => return Ok(None),
            _ = sleep_until(grace) => {
                return Err(Error::Unavailable(
                    "the server is shutting down and its grace period for running streams ended".into(),
                ))
            }
            changed = phase.changed() => {
                if changed.is_err() {
                    return Err(Error::Unavailable("the server stopped".into()));
                }
            }
        }
    }
}

async fn sleep_until(deadline: Option<Instant>) {
    match deadline {
        Some(d) => tokio::time::sleep_until(tokio::time::Instant::from_std(d)).await,
        None => std::future::pending().await,
    }
}

/// Embeds the sentences of the session's coming steps through the database's text batcher
/// (when the server batches), so that the steps find them cached.
async fn prefetch_text(state: &AppState, mut session: Session) -> Result<Session> {
    let Some(batcher) = state.text.get(&session.served().name) else {
        return Ok(session);
    };
    let sentences = session.contexts_to_embed();
    if !sentences.is_empty() {
        let raw = batcher.embed(sentences.clone()).await?;
        session.add_embeddings(sentences, &raw)?;
    }
    Ok(session)
}

/// Runs `f` on the compute pool, noting the queue's depth.
async fn compute<T: Send + 'static>(
    state: &AppState,
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<T> {
    state
        .metrics
        .compute_queue_depth
        .set(state.pool.queued() as i64);
    state.pool.run(f).await
}

/// Queues one message; a reader that leaves the queue full too long is cut off.
async fn send(state: &AppState, out: &Outlet, message: Outbound) -> Result<()> {
    match out
        .queue
        .send_timeout(message, state.limits.slow_reader_timeout)
        .await
    {
        Ok(()) => Ok(()),
        Err(SendTimeoutError::Closed(_)) => Err(Error::Unavailable("the client left".into())),
        Err(SendTimeoutError::Timeout(_)) => Err(Error::Exhausted(format!(
            "the client read too slowly: its queue of {} messages stayed full for {} s",
            out.queue.max_capacity(),
            state.limits.slow_reader_timeout.as_secs_f64()
        ))),
    }
}
