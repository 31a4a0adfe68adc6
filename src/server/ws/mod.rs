//! The WebSocket stream at `/v1/stream`, a thin adapter over the driver (see `messages` for the
//! JSON).
//!
//! The client sends a text frame `{"type":"config", ...}` (a `StreamConfig` in proto3 JSON
//! naming), then binary frames of audio in the configured encoding and text frames
//! `{"type":"word","text":..,"start":..,"end":..}`, then `{"type":"end"}`. The server sends text
//! frames `{"type":"header"|"step"|"warning"|"end", ...}` mirroring `StreamResponse`, and closes
//! with 1000 after the end; on an error it sends `{"type":"error","code":KIND,"message":..}` and
//! closes with the kind's close code (`errors::ws_close_code`). A full server, or a key with
//! all its streams open, answers the upgrade with HTTP 429; a database the key may not use
//! closes with 1008.

pub mod messages;

use super::auth::{Access, Guarded, KeyPermit, WS_PROTOCOL};
use super::convert;
use super::driver::{self, Inbound, Outbound};
use super::errors::{kind_name, ws_close_code};
use super::state::{AppState, StreamPermit};
use crate::{Error, Result};
use axum::extract::ws::{CloseFrame, Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Extension, State};
use axum::response::Response;
use futures::{SinkExt, StreamExt};
use messages::ServerMessage;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::mpsc;

/// After its close frame, how long the server reads (and drops) what the client still sends
/// while it waits for the client's close frame: closing a socket with unread data resets the
/// connection, and the client could lose the last messages.
const CLOSE_WAIT: Duration = Duration::from_secs(2);

pub async fn stream(
    ws: WebSocketUpgrade,
    State(state): State<Arc<AppState>>,
    Extension(access): Extension<Access>,
) -> Response {
    let permits = access.admit().and_then(|key| Ok((key, state.admit("ws")?)));
    let (key_permit, permit) = match permits {
        Ok(p) => p,
        Err(e) => {
            state.metrics.error(e.kind());
            return super::http::error_response(&e);
        }
    };
    let limit = state.limits.max_message_bytes;
    // A browser offering its key as a subprotocol gets this one back (see `auth`).
    ws.protocols([WS_PROTOCOL])
        .max_message_size(limit)
        .max_frame_size(limit)
        .on_upgrade(move |socket| serve(state, (permit, access, key_permit), socket))
}

async fn serve(
    state: Arc<AppState>,
    (permit, access, key_permit): (StreamPermit, Access, KeyPermit),
    socket: WebSocket,
) {
    let (mut sink, mut source) = socket.split();
    let (tx, rx) = mpsc::channel(state.limits.output_queue.max(1));
    let limit = state.limits.max_message_bytes;
    let inbound = Box::pin(
        (&mut source).filter_map(move |m| std::future::ready(inbound(m, limit).transpose())),
    );
    let default = state.default_database.clone();
    let inbound = Guarded::new(inbound, access, key_permit, default);
    let timeout = state.limits.slow_reader_timeout;
    tokio::join!(
        driver::drive(state.clone(), permit, inbound, tx),
        write(&mut sink, rx, timeout)
    );
    let _ = tokio::time::timeout(CLOSE_WAIT, async {
        loop {
            match source.next().await {
                Some(Ok(Message::Close(_))) => return,
                Some(Ok(_)) => {}
                // After an oversized frame its payload is still unread: give the client the
                // rest of the wait to read the error and leave.
                Some(Err(_)) | None => std::future::pending::<()>().await,
            }
        }
    })
    .await;
}

/// A client frame as the driver's message; `Ok(None)` for frames it does not see (ping,
/// pong, close: the stream ends when the socket does).
fn inbound(m: std::result::Result<Message, axum::Error>, limit: usize) -> Result<Option<Inbound>> {
    match m {
        Ok(Message::Binary(bytes)) => Ok(Some(Inbound::Audio(bytes.to_vec()))),
        Ok(Message::Text(text)) => {
            convert::inbound(messages::client_text(text.as_str())?).map(Some)
        }
        Ok(Message::Ping(_) | Message::Pong(_) | Message::Close(_)) => Ok(None),
        Err(e) => Err(read_error(e, limit)),
    }
}

/// axum does not export tungstenite's error type; its capacity error, the one a client can
/// fix, is known by its text.
fn read_error(e: axum::Error, limit: usize) -> Error {
    let text = e.to_string();
    if text.contains("Space limit exceeded") {
        Error::invalid(format!(
            "a message over the limit of {limit} bytes ({text})"
        ))
    } else {
        Error::Unavailable(format!("the WebSocket connection failed: {text}"))
    }
}

/// Sends the driver's messages as text frames, then the close frame. A client that does not
/// take a frame within `timeout` is dropped.
async fn write(
    sink: &mut futures::stream::SplitSink<WebSocket, Message>,
    mut rx: mpsc::Receiver<Result<Outbound>>,
    timeout: Duration,
) {
    let mut close = (1000, "end");
    while let Some(item) = rx.recv().await {
        let (message, last) = match item {
            Ok(o) => {
                let last = matches!(o, Outbound::End(_));
                let m = convert::outbound(o).event.map(ServerMessage::from);
                (m, last)
            }
            Err(e) => {
                close = (ws_close_code(e.kind()), kind_name(e.kind()));
                (Some(ServerMessage::error(&e)), true)
            }
        };
        let Some(message) = message else { continue };
        let text = match serde_json::to_string(&message) {
            Ok(t) => t,
            Err(e) => {
                tracing::error!("a server message as JSON: {e}");
                close = (1011, "internal");
                break;
            }
        };
        if !send(sink, Message::Text(text.into()), timeout).await {
            return;
        }
        if last {
            break;
        }
    }
    // Also when the driver ended without a message: the client closed before its config.
    let (code, reason) = close;
    let frame = CloseFrame {
        code,
        reason: reason.into(),
    };
    send(sink, Message::Close(Some(frame)), timeout).await;
}

async fn send(
    sink: &mut futures::stream::SplitSink<WebSocket, Message>,
    m: Message,
    timeout: Duration,
) -> bool {
    matches!(
        tokio::time::timeout(timeout, sink.send(m)).await,
        Ok(Ok(()))
    )
}
