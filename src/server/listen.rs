//! Accepting connections, in plain TCP or TLS, for both ports. With TLS each handshake runs in
//! its own task, within a deadline and a bound on handshakes at once, so that a slow or silent
//! client holds up no one; finished connections wait in a bounded queue for the server.
//! [`Incoming::accept`] feeds the HTTP port's accept loop (`conn::serve_http`), and
//! [`Incoming::into_stream`] is the incoming stream tonic takes (gRPC).

use super::tls::TlsConfig;
use std::io;
use std::net::SocketAddr;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{mpsc, Semaphore};

/// TLS handshakes in progress at once per port; more connections wait to be accepted.
const MAX_HANDSHAKES: usize = 256;
/// Connections accepted but not yet taken by the server.
const ACCEPTED_QUEUE: usize = 64;

/// One accepted connection.
#[derive(Debug)]
pub enum Connection {
    Plain(TcpStream),
    Tls(Box<tokio_rustls::server::TlsStream<TcpStream>>),
}

impl Connection {
    fn tcp(&self) -> &TcpStream {
        match self {
            Connection::Plain(s) => s,
            Connection::Tls(s) => s.get_ref().0,
        }
    }
}

macro_rules! delegate {
    ($self:ident, $s:ident => $e:expr) => {
        match $self.get_mut() {
            Connection::Plain($s) => {
                let $s = Pin::new($s);
                $e
            }
            Connection::Tls($s) => {
                let $s = Pin::new(&mut **$s);
                $e
            }
        }
    };
}

impl AsyncRead for Connection {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        delegate!(self, s => s.poll_read(cx, buf))
    }
}

impl AsyncWrite for Connection {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        delegate!(self, s => s.poll_write(cx, buf))
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        delegate!(self, s => s.poll_flush(cx))
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        delegate!(self, s => s.poll_shutdown(cx))
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        delegate!(self, s => s.poll_write_vectored(cx, bufs))
    }

    fn is_write_vectored(&self) -> bool {
        match self {
            Connection::Plain(s) => s.is_write_vectored(),
            Connection::Tls(s) => s.is_write_vectored(),
        }
    }
}

impl tonic::transport::server::Connected for Connection {
    type ConnectInfo = tonic::transport::server::TcpConnectInfo;

    fn connect_info(&self) -> Self::ConnectInfo {
        self.tcp().connect_info()
    }
}

/// A port's accepted connections.
#[derive(Debug)]
pub struct Incoming {
    accepted: mpsc::Receiver<(Connection, SocketAddr)>,
    local_addr: SocketAddr,
}

impl Incoming {
    /// Starts accepting on `listener` (a background task that ends when this is dropped); with
    /// `tls`, each connection is handed over after its handshake, which must finish within
    /// `handshake_timeout`.
    pub fn start(
        listener: TcpListener,
        tls: Option<Arc<TlsConfig>>,
        handshake_timeout: Duration,
        what: &'static str,
    ) -> io::Result<Incoming> {
        let local_addr = listener.local_addr()?;
        let (tx, rx) = mpsc::channel(ACCEPTED_QUEUE);
        tokio::spawn(accept_loop(listener, tls, handshake_timeout, tx, what));
        Ok(Incoming {
            accepted: rx,
            local_addr,
        })
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// The next connection, and its peer's address.
    pub async fn accept(&mut self) -> io::Result<(Connection, SocketAddr)> {
        self.accepted.recv().await.ok_or_else(|| {
            io::Error::new(io::ErrorKind::BrokenPipe, "the accepting task has ended")
        })
    }

    /// The connections as the stream tonic's `serve_with_incoming` takes.
    pub fn into_stream(self) -> impl futures::Stream<Item = io::Result<Connection>> {
        futures::stream::unfold(self, |mut incoming| async move {
            let (conn, _) = incoming.accepted.recv().await?;
            Some((Ok(conn), incoming))
        })
    }
}

async fn accept_loop(
    listener: TcpListener,
    tls: Option<Arc<TlsConfig>>,
    handshake_timeout: Duration,
    tx: mpsc::Sender<(Connection, SocketAddr)>,
    what: &'static str,
) {
    let handshakes = Arc::new(Semaphore::new(MAX_HANDSHAKES));
    loop {
        let accepted = tokio::select! {
            () = tx.closed() => return,
            a = listener.accept() => a,
        };
        let (tcp, peer) = match accepted {
            Ok(a) => a,
            Err(e) => {
                // Out of file descriptors and the like: wait a little, keep serving.
                tracing::warn!("accepting a {what} connection: {e}");
                tokio::time::sleep(Duration::from_millis(50)).await;
                continue;
            }
        };
        let Some(tls) = &tls else {
            if tx.send((Connection::Plain(tcp), peer)).await.is_err() {
                return;
            }
            continue;
        };
        let Ok(slot) = handshakes.clone().acquire_owned().await else {
            return;
        };
        let acceptor = tls.acceptor();
        let tx = tx.clone();
        tokio::spawn(async move {
            let _slot = slot;
            match tokio::time::timeout(handshake_timeout, acceptor.accept(tcp)).await {
                Ok(Ok(stream)) => {
                    let _ = tx.send((Connection::Tls(Box::new(stream)), peer)).await;
                }
                Ok(Err(e)) => tracing::debug!("{what} TLS handshake with {peer}: {e}"),
                Err(_) => tracing::debug!(
                    "{what} TLS handshake with {peer}: not done within {} s",
                    handshake_timeout.as_secs_f64()
                ),
            }
        });
    }
}
