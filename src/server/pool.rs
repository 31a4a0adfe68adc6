//! The compute pool: a fixed set of worker threads that run the streams' CPU work (quantizer,
//! text encoder, matcher, decoder) behind one bounded queue, so that the async front ends never
//! block and the load on the cores is bounded by the pool, not by the number of streams.

use crate::{Error, Result};
use std::sync::Arc;
use tokio::sync::{mpsc, oneshot};

type Job = Box<dyn FnOnce() + Send>;

#[derive(Debug, Clone)]
pub struct ComputePool {
    queue: mpsc::Sender<Job>,
    capacity: usize,
    workers: usize,
}

impl ComputePool {
    /// Starts `workers` threads sharing a queue of `capacity` jobs.
    pub fn new(workers: usize, capacity: usize) -> Result<ComputePool> {
        let (tx, rx) = mpsc::channel::<Job>(capacity.max(1));
        let rx = Arc::new(std::sync::Mutex::new(rx));
        for i in 0..workers.max(1) {
            let rx = rx.clone();
            std::thread::Builder::new()
                .name(format!("qpgesture-compute-{i}"))
                .spawn(move || loop {
                    let job = match rx.lock() {
                        Ok(mut rx) => rx.blocking_recv(),
                        Err(_) => None,
                    };
                    match job {
                        // A panicking job loses only its own stream (its caller gets an
                        // error); the worker lives on.
                        Some(job) => {
                            let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(job));
                        }
                        None => break,
                    }
                })
                .map_err(|e| Error::Internal(format!("cannot start a compute thread: {e}")))?;
        }
        Ok(ComputePool {
            queue: tx,
            capacity: capacity.max(1),
            workers: workers.max(1),
        })
    }

    /// Runs `f` on a worker; waits (without blocking the runtime) for room in the queue.
    pub async fn run<T: Send + 'static>(
        &self,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T> {
        let (tx, rx) = oneshot::channel();
        let job: Job = Box::new(move || {
            let _ = tx.send(f());
        });
        self.queue
            .send(job)
            .await
            .map_err(|_| Error::Unavailable("the compute pool has stopped".into()))?;
        rx.await
            .map_err(|_| Error::Internal("a compute job was lost (it panicked)".into()))
    }

    /// Jobs waiting in the queue.
    pub fn queued(&self) -> usize {
        self.capacity - self.queue.capacity()
    }

    pub fn workers(&self) -> usize {
        self.workers
    }
}
