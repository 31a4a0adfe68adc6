//! Context sentences to the unit-length embeddings the database's sentences have.

use crate::models::TextEncoder;
use crate::Result;
use std::collections::HashMap;

/// Sentences embedded so far, kept until this many; then the cache starts over.
const CACHE_LIMIT: usize = 4096;

/// Embeds context sentences one at a time, caching repeats; embeddings made elsewhere (batched
/// across streams) can be handed in. Both give a sentence the same bits when the encoder is
/// batch-invariant ([`TextEncoder::batch_invariant`]), as a batching server's is.
#[derive(Debug, Clone)]
pub struct ContextEmbedder {
    encoder: TextEncoder,
    cache: HashMap<String, Vec<f32>>,
}

impl ContextEmbedder {
    pub fn new(encoder: TextEncoder) -> ContextEmbedder {
        ContextEmbedder {
            encoder,
            cache: HashMap::new(),
        }
    }

    pub fn embed(&mut self, sentence: &str) -> Result<Vec<f32>> {
        if let Some(e) = self.cache.get(sentence) {
            return Ok(e.clone());
        }
        let raw = self.encoder.embed(&[sentence])?.into_iter().next();
        let e = unit(&raw.unwrap_or_default());
        self.remember(sentence.to_string(), e.clone());
        Ok(e)
    }

    pub fn contains(&self, sentence: &str) -> bool {
        self.cache.contains_key(sentence)
    }

    /// Caches `raw`, the encoder's output for `sentence` (normalised here, as `embed` does).
    pub fn insert(&mut self, sentence: String, raw: &[f32]) {
        self.remember(sentence, unit(raw));
    }

    fn remember(&mut self, sentence: String, e: Vec<f32>) {
        if self.cache.len() >= CACHE_LIMIT {
            self.cache.clear();
        }
        self.cache.insert(sentence, e);
    }
}

/// `e / |e|` with the norm in f64, as the database build normalises its sentences; a zero
/// vector stays zero.
pub fn unit(e: &[f32]) -> Vec<f32> {
    let norm = e.iter().map(|x| f64::from(*x).powi(2)).sum::<f64>().sqrt();
    let k = if norm > 0.0 { 1.0 / norm } else { 0.0 };
    e.iter().map(|x| (f64::from(*x) * k) as f32).collect()
}
