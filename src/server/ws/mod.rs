//! The WebSocket stream at `/v1/stream`, a thin adapter over the driver (see `messages` for the
//! JSON).
//!
//! The client sends a text frame `{"type":"config", ...}` (a `StreamConfig` in proto3 JSON
//! naming), then binary frames of audio in the configured encoding and text frames
//! `{"type":"word","text":..,"start":..,"end":..}`, then `{"type":"end"}`. The server sends text
//! frames `{"type":"header"|"step"|"warning"|"end", ...}` mirroring `StreamResponse`, and closes
//! with 1000 after the end; on an error it sends `{"type":"error","code":KIND,"message":..}` and
//! closes with the kind's close code (`errors::ws_close_code`) and `KIND: message` as the reason.
//! A full server, or a key with all its streams open, answers the upgrade with HTTP 429; a
//! database the key may not use closes with 1008.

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
    let (tx, rx) = driver::outbound(state.limits.output_queue);
    let limit = state.limits.max_message_bytes;
    let inbound = Box::pin(
        (&mut source).filter_map(move |m| std::future::ready(inbound(m, limit).transpose())),
    );
    let default = state.default_database.clone();
    let inbound = Guarded::new(inbound, access, key_permit, default);
    // After the driver ended, what is queued and the close frame have this long to go out.
    let linger = state.limits.idle_timeout;
    tokio::join!(
        driver::drive(state.clone(), permit, inbound, tx),
        write(&mut sink, rx, linger)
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

/// A read error as the core's error, so that it closes with its code: an oversized message
/// 1009, text that is not UTF-8 1007, a frame that breaks the protocol 1002 (not 1013 "try
/// again later": retrying would not help). axum does not export tungstenite's error type; its
/// errors are known by their text.
fn read_error(e: axum::Error, limit: usize) -> Error {
    let text = e.to_string();
    if text.contains("Space limit exceeded") || text.contains("Message too long") {
        Error::TooLarge(format!(
            "a message over the limit of {limit} bytes ({text})"
        ))
    } else if text.contains("UTF-8 encoding error") {
        Error::invalid(format!("a text frame that is not UTF-8 ({text})"))
    } else if text.contains("Connection reset without closing handshake") {
        Error::Unavailable("the client left without closing".into())
    } else if text.contains("WebSocket protocol error") || text.contains("Attack attempt") {
        Error::Protocol(format!("the client broke the WebSocket protocol: {text}"))
    } else {
        Error::Unavailable(format!("the WebSocket connection failed: {text}"))
    }
}

/// The longest close reason RFC 6455 allows, in bytes.
const MAX_CLOSE_REASON: usize = 123;

/// `kind: message`, cut on a character boundary to fit a close frame.
fn close_reason(e: &Error) -> String {
    let mut reason = format!("{}: {e}", kind_name(e.kind()));
    if reason.len() > MAX_CLOSE_REASON {
        let mut end = MAX_CLOSE_REASON - '…'.len_utf8();
        while !reason.is_char_boundary(end) {
            end -= 1;
        }
        reason.truncate(end);
        reason.push('…');
    }
    reason
}

/// Sends the driver's messages as text frames, then the close frame: 1000 after the end, the
/// error's code and reason after an error. While the driver runs a frame may take as long as
/// it takes (the driver cuts off a reader too slow for its queue); once it has ended, the rest
/// and the close frame have `linger` to go out.
async fn write(
    sink: &mut futures::stream::SplitSink<WebSocket, Message>,
    mut rx: driver::OutboundReceiver,
    linger: Duration,
) {
    let mut ended = rx.ended();
    let mut close = (1000, "end".to_string());
    while let Some(item) = rx.recv().await {
        let (message, last) = match item {
            Ok(o) => {
                let last = matches!(o, Outbound::End(_));
                let m = convert::outbound(o).event.map(ServerMessage::from);
                (m, last)
            }
            Err(e) => {
                close = (ws_close_code(e.kind()), close_reason(&e));
                (Some(ServerMessage::error(&e)), true)
            }
        };
        let Some(message) = message else { continue };
        let text = match serde_json::to_string(&message) {
            Ok(t) => t,
            Err(e) => {
                tracing::error!("a server message as JSON: {e}");
                close = (1011, "internal".to_string());
                break;
            }
        };
        if !send(sink, Message::Text(text.into()), &mut ended, linger).await {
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
    ended.wait().await;
    send(sink, Message::Close(Some(frame)), &mut ended, linger).await;
}

/// Sends one frame: unbounded while the driver runs, then until `linger` after it ended.
async fn send(
    sink: &mut futures::stream::SplitSink<WebSocket, Message>,
    m: Message,
    ended: &mut driver::DriverEnded,
    linger: Duration,
) -> bool {
    let send = sink.send(m);
    tokio::pin!(send);
    if ended.deadline(linger).is_none() {
        tokio::select! {
            r = &mut send => return r.is_ok(),
            () = ended.wait() => {}
        }
    }
    let Some(deadline) = ended.deadline(linger) else {
        return false;
    };
    matches!(tokio::time::timeout_at(deadline, send).await, Ok(Ok(())))
}
