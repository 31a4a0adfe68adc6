//! What every request handler shares: the databases, the limits, the metrics, the compute pool,
//! the stream count and the server's phase.

use super::config::Limits;
use super::metrics::Metrics;
use super::pool::ComputePool;
use super::text_batch::TextBatcher;
use crate::retarget::Rigs;
use crate::stream::ServedDatabase;
use crate::{Error, Result};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Instant;
use tokio::sync::watch;

/// Where the server is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Running,
    /// SIGTERM: no new streams; running ones may finish until the deadline.
    Draining {
        deadline: Instant,
    },
}

#[derive(Debug)]
pub struct AppState {
    pub databases: BTreeMap<String, Arc<ServedDatabase>>,
    pub default_database: String,
    pub limits: Limits,
    pub metrics: Arc<Metrics>,
    pub pool: ComputePool,
    /// Per database, the text encoder batched across its streams (none: each step embeds its
    /// own sentence on the compute pool).
    pub text: BTreeMap<String, TextBatcher>,
    /// The rigs streams may retarget to (built-in and `--rig`).
    pub rigs: Rigs,
    active: AtomicUsize,
    ready: AtomicBool,
    phase: watch::Sender<Phase>,
}

impl AppState {
    pub fn new(
        databases: BTreeMap<String, Arc<ServedDatabase>>,
        default_database: String,
        limits: Limits,
        pool: ComputePool,
        metrics: Arc<Metrics>,
        text: BTreeMap<String, TextBatcher>,
        rigs: Rigs,
    ) -> AppState {
        AppState {
            databases,
            default_database,
            limits,
            metrics,
            pool,
            text,
            rigs,
            active: AtomicUsize::new(0),
            ready: AtomicBool::new(false),
            phase: watch::channel(Phase::Running).0,
        }
    }

    /// The database of that name; the default for "".
    pub fn database(&self, name: &str) -> Result<Arc<ServedDatabase>> {
        let name = if name.is_empty() {
            self.default_database.as_str()
        } else {
            name
        };
        self.databases.get(name).cloned().ok_or_else(|| {
            let names: Vec<&str> = self.databases.keys().map(String::as_str).collect();
            Error::NotFound(format!(
                "no database {} (this server has: {})",
                crate::error::echo(name),
                names.join(", ")
            ))
        })
    }

    /// A place for one more stream, refused at once when the server is full or draining.
    pub fn admit(self: &Arc<Self>, transport: &str) -> Result<StreamPermit> {
        if self.phase() != Phase::Running {
            return Err(Error::Unavailable("the server is shutting down".into()));
        }
        let max = self.limits.max_streams;
        let taken = self
            .active
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |n| {
                (n < max).then_some(n + 1)
            });
        if taken.is_err() {
            return Err(Error::Exhausted(format!(
                "the server is at its limit of {max} concurrent streams"
            )));
        }
        self.metrics.active_streams.inc();
        self.metrics
            .streams
            .get_or_create(&super::metrics::TransportLabel {
                transport: transport.to_string(),
            })
            .inc();
        Ok(StreamPermit {
            state: self.clone(),
        })
    }

    pub fn active_streams(&self) -> usize {
        self.active.load(Ordering::Acquire)
    }

    pub fn is_ready(&self) -> bool {
        self.ready.load(Ordering::Acquire) && self.phase() == Phase::Running
    }

    pub fn set_ready(&self, ready: bool) {
        self.ready.store(ready, Ordering::Release);
    }

    pub fn phase(&self) -> Phase {
        *self.phase.borrow()
    }

    pub fn watch_phase(&self) -> watch::Receiver<Phase> {
        self.phase.subscribe()
    }

    pub fn start_draining(&self, deadline: Instant) {
        self.set_ready(false);
        self.phase.send_replace(Phase::Draining { deadline });
    }
}

/// One admitted stream; dropping it frees its place.
#[derive(Debug)]
pub struct StreamPermit {
    state: Arc<AppState>,
}

impl Drop for StreamPermit {
    fn drop(&mut self) {
        self.state.active.fetch_sub(1, Ordering::AcqRel);
        self.state.metrics.active_streams.dec();
    }
}
