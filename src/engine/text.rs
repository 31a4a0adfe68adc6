//! Context sentences to the unit-length embeddings the database's sentences have.

use crate::models::TextEncoder;
use crate::Result;
use std::collections::HashMap;

/// Sentences embedded so far, kept until this many; then the cache starts over.
const CACHE_LIMIT: usize = 4096;

/// Embeds one sentence at a time (a batch of one, so an embedding never depends on what it was
/// batched with), caching repeats.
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
        let e = self
            .encoder
            .embed(&[sentence])?
            .into_iter()
            .next()
            .map(|e| unit(&e))
            .unwrap_or_default();
        if self.cache.len() >= CACHE_LIMIT {
            self.cache.clear();
        }
        self.cache.insert(sentence.to_string(), e.clone());
        Ok(e)
    }
}

/// `e / |e|` with the norm in f64, as the database build normalises its sentences; a zero
/// vector stays zero.
pub fn unit(e: &[f32]) -> Vec<f32> {
    let norm = e.iter().map(|x| f64::from(*x).powi(2)).sum::<f64>().sqrt();
    let k = if norm > 0.0 { 1.0 / norm } else { 0.0 };
    e.iter().map(|x| (f64::from(*x) * k) as f32).collect()
}
