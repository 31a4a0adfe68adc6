//! Connection-level limits the HTTP libraries leave open: the HTTP port serves HTTP/1 with a
//! deadline for each request's headers (hyper's, from the first byte the connection waits
//! for), and the gRPC port's connections must send the HTTP/2 preface within a deadline
//! ([`HandshakeDeadline`]). A connection that never finishes either is closed.

use super::listen::Incoming;
use super::state::AppState;
use crate::{Error, Result};
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use std::future::Future;
use std::io;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};

/// The bytes of an HTTP/2 client's opening: the 24-byte preface and its SETTINGS frame's
/// 9-byte header.
pub const HTTP2_OPENING_BYTES: usize = 24 + 9;

/// A connection that must deliver its first `needed` bytes within a deadline; a read after
/// the deadline, with fewer bytes in, fails with `TimedOut`, and the server drops it.
#[derive(Debug)]
pub struct HandshakeDeadline<T> {
    inner: T,
    needed: usize,
    received: usize,
    deadline: Pin<Box<tokio::time::Sleep>>,
}

impl<T> HandshakeDeadline<T> {
    pub fn new(inner: T, needed: usize, timeout: Duration) -> Self {
        HandshakeDeadline {
            inner,
            needed,
            received: 0,
            deadline: Box::pin(tokio::time::sleep(timeout)),
        }
    }
}

impl<T: AsyncRead + Unpin> AsyncRead for HandshakeDeadline<T> {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let this = &mut *self;
        if this.received < this.needed && this.deadline.as_mut().poll(cx).is_ready() {
            return Poll::Ready(Err(io::Error::new(
                io::ErrorKind::TimedOut,
                "the connection did not finish its handshake in time",
            )));
        }
        let before = buf.filled().len();
        let r = Pin::new(&mut this.inner).poll_read(cx, buf);
        this.received = this
            .received
            .saturating_add(buf.filled().len().saturating_sub(before));
        r
    }
}

impl<T: AsyncWrite + Unpin> AsyncWrite for HandshakeDeadline<T> {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.inner).poll_write(cx, buf)
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.inner).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.inner).poll_shutdown(cx)
    }
}

impl<T: tonic::transport::server::Connected> tonic::transport::server::Connected
    for HandshakeDeadline<T>
{
    type ConnectInfo = T::ConnectInfo;

    fn connect_info(&self) -> Self::ConnectInfo {
        self.inner.connect_info()
    }
}

/// Serves `router` over HTTP/1 (with WebSocket upgrades) on `listener` until `stop` resolves,
/// then lets the open connections finish their requests and returns when they have. With TLS,
/// `listener` hands over connections whose handshake is done (within its own deadline), so the
/// header deadline counts from there.
pub async fn serve_http(
    mut listener: Incoming,
    router: axum::Router,
    state: Arc<AppState>,
    stop: impl Future<Output = ()>,
) -> Result<()> {
    let header_timeout = state.limits.header_timeout;
    let (closing_tx, closing_rx) = tokio::sync::watch::channel(false);
    let mut connections = tokio::task::JoinSet::new();
    let mut ended = None;
    tokio::pin!(stop);
    loop {
        let (stream, _) = tokio::select! {
            () = &mut stop => break,
            accepted = listener.accept() => match accepted {
                Ok(a) => a,
                // The accepting task (which retries its own accept errors) has ended: nothing
                // more will come; finish the open connections and report it.
                Err(e) => {
                    ended = Some(e);
                    break;
                }
            },
        };
        let service = TowerToHyperService::new(router.clone());
        let mut closing = closing_rx.clone();
        connections.spawn(async move {
            let mut builder = hyper::server::conn::http1::Builder::new();
            builder
                .timer(TokioTimer::new())
                .header_read_timeout(header_timeout);
            let conn = builder
                .serve_connection(TokioIo::new(stream), service)
                .with_upgrades();
            tokio::pin!(conn);
            tokio::select! {
                r = conn.as_mut() => {
                    if let Err(e) = r {
                        tracing::debug!("HTTP connection: {e}");
                    }
                    return;
                }
                _ = closing.wait_for(|c| *c) => conn.as_mut().graceful_shutdown(),
            }
            if let Err(e) = conn.await {
                tracing::debug!("HTTP connection: {e}");
            }
        });
        // Reap finished connections so that the set holds only open ones.
        while connections.try_join_next().is_some() {}
    }
    drop(listener);
    let _ = closing_tx.send(true);
    while let Some(r) = connections.join_next().await {
        r.map_err(|e| Error::Internal(format!("HTTP connection task: {e}")))?;
    }
    match ended {
        Some(e) => Err(Error::Internal(format!("accepting HTTP connections: {e}"))),
        None => Ok(()),
    }
}
