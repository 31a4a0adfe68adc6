//! Dynamic batching of the text encoder across streams.
//!
//! Streams hand in the sentences of their coming steps as soon as their words are settled
//! ([`crate::stream::Session::contexts_to_embed`]); one thread per batcher takes whatever
//! requests are waiting, up to `max_batch` sentences, and runs them through the encoder at once.
//! Nothing waits for a batch to fill: a request alone runs alone, and under load the requests
//! that arrive while a batch runs make up the next one, so the batches grow with the load.
//! Batching changes no result: the server then runs the encoder in its batch-invariant mode
//! ([`crate::models::TextEncoder::batch_invariant`]), in which a sentence gets the same bits in
//! any batch, so a stream's codes never depend on what it was batched with.

use super::metrics::Metrics;
use crate::models::TextEncoder;
use crate::{Error, Result};
use std::sync::Arc;
use tokio::sync::{mpsc, oneshot};

struct Request {
    sentences: Vec<String>,
    reply: oneshot::Sender<Result<Vec<Vec<f32>>>>,
}

#[derive(Debug, Clone)]
pub struct TextBatcher {
    queue: mpsc::Sender<Request>,
}

impl TextBatcher {
    /// Starts the batching thread for `encoder` (batch-invariant, or refused), with room for
    /// `queue` waiting requests.
    pub fn start(
        name: &str,
        encoder: TextEncoder,
        max_batch: usize,
        queue: usize,
        metrics: Arc<Metrics>,
    ) -> Result<TextBatcher> {
        if !encoder.is_batch_invariant() {
            return Err(Error::Internal(
                "the text batcher needs the batch-invariant text encoder".into(),
            ));
        }
        let (tx, rx) = mpsc::channel(queue.max(1));
        std::thread::Builder::new()
            .name(format!("qpgesture-text-{name}"))
            .spawn(move || serve(rx, &encoder, max_batch.max(1), &metrics))
            .map_err(|e| Error::Internal(format!("cannot start the text batching thread: {e}")))?;
        Ok(TextBatcher { queue: tx })
    }

    /// The encoder's raw outputs for `sentences`, in order.
    pub async fn embed(&self, sentences: Vec<String>) -> Result<Vec<Vec<f32>>> {
        if sentences.is_empty() {
            return Ok(Vec::new());
        }
        let (reply, answer) = oneshot::channel();
        self.queue
            .send(Request { sentences, reply })
            .await
            .map_err(|_| Error::Unavailable("the text batcher has stopped".into()))?;
        answer
            .await
            .map_err(|_| Error::Internal("a text batch was lost".into()))?
    }
}

fn serve(mut rx: mpsc::Receiver<Request>, encoder: &TextEncoder, max_batch: usize, m: &Metrics) {
    while let Some(first) = rx.blocking_recv() {
        let mut batch = vec![first];
        let mut sentences = batch[0].sentences.len();
        while sentences < max_batch {
            match rx.try_recv() {
                Ok(r) => {
                    sentences += r.sentences.len();
                    batch.push(r);
                }
                Err(_) => break,
            }
        }
        m.text_queue_depth.set(rx.len() as i64);
        run(batch, encoder, m);
    }
}

/// Embeds every distinct sentence of the batch once and answers each request.
fn run(batch: Vec<Request>, encoder: &TextEncoder, m: &Metrics) {
    let mut distinct: Vec<&str> = Vec::new();
    let rows: Vec<Vec<usize>> = batch
        .iter()
        .map(|r| {
            r.sentences
                .iter()
                .map(|s| match distinct.iter().position(|d| d == s) {
                    Some(i) => i,
                    None => {
                        distinct.push(s);
                        distinct.len() - 1
                    }
                })
                .collect()
        })
        .collect();
    m.text_batch_sentences.observe(distinct.len() as f64);
    let result =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| encoder.embed(&distinct)))
            .unwrap_or_else(|_| Err(Error::Internal("the text encoder panicked".into())));
    for (request, rows) in batch.into_iter().zip(rows) {
        let answer = match &result {
            Ok(embeddings) => rows
                .iter()
                .map(|&i| {
                    embeddings.get(i).cloned().ok_or_else(|| {
                        Error::Internal("the text encoder gave too few embeddings".into())
                    })
                })
                .collect(),
            Err(e) => Err(Error::Internal(format!("text encoder: {e}"))),
        };
        // A stream that left no longer waits for its answer.
        let _ = request.reply.send(answer);
    }
}
