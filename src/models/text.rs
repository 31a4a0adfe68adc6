//! The sentence encoder: `tokenizers` for the ids, the ONNX model for mean-pooled, L2-normalised
//! embeddings (all-MiniLM-L6-v2 in the default models).

use super::card::Role;
use super::params::{Params, TextParams};
use super::requirements::Requirements;
use super::runtime::SessionConfig;
use super::session::Model;
use super::tensor::Tensor;
use crate::{Error, Result};
use std::path::Path;
use std::sync::Arc;
use tokenizers::{PaddingParams, PaddingStrategy, Tokenizer, TruncationParams};

/// Cheap to clone: clones share the session and the tokenizer.
#[derive(Clone)]
pub struct TextEncoder {
    model: Arc<Model>,
    tokenizer: Arc<Tokenizer>,
    params: TextParams,
    /// Feed `token_type_ids` (all zeros for single sentences): the card lists it.
    token_types: bool,
    /// See [`TextEncoder::batch_invariant`].
    invariant: bool,
    /// The tokenizer's padding id, for the batch-invariant padding.
    pad_id: i64,
}

impl std::fmt::Debug for TextEncoder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TextEncoder")
            .field("model", &self.model)
            .field("dim", &self.params.dim)
            .finish_non_exhaustive()
    }
}

impl TextEncoder {
    pub fn load(card: impl AsRef<Path>, config: &SessionConfig) -> Result<Self> {
        Self::from_model(Model::load(card, config)?)
    }

    pub fn from_model(model: Model) -> Result<Self> {
        Requirements::role(Role::TextEncoder).check(model.card())?;
        let params = match &model.card().params {
            Params::Text(p) => p.clone(),
            _ => return Err(Error::Internal("text card without text params".into())),
        };
        let path = model.card().dir().join(&params.tokenizer);
        let tokenizer = load_tokenizer(&model.card().label(), &path, params.max_tokens)?;
        let token_types = model.card().card.input("token_type_ids").is_some();
        let pad_id = tokenizer.get_padding().map_or(0, |p| i64::from(p.pad_id));
        Ok(TextEncoder {
            model: Arc::new(model),
            tokenizer: Arc::new(tokenizer),
            params,
            token_types,
            invariant: false,
            pad_id,
        })
    }

    /// The same encoder giving every sentence the same bits in any batch: rows are padded to a
    /// multiple of 8 tokens, and a lone sentence runs as a batch of two (itself twice). ONNX
    /// Runtime's CPU kernels otherwise give a row other bits when its padding's length modulo
    /// the SIMD width changes, and in a batch of one than in a batch of more (the last bits
    /// only: up to 6e-8). A server that batches sentences across streams uses this mode, so
    /// that a stream's codes do not depend on what it was batched with; `generate
    /// --batch-invariant-text` reproduces them offline. It costs a lone sentence twice the work.
    /// `tests/models_runtime.rs` checks the property on the real encoder.
    pub fn batch_invariant(&self) -> TextEncoder {
        TextEncoder {
            invariant: true,
            ..self.clone()
        }
    }

    pub fn is_batch_invariant(&self) -> bool {
        self.invariant
    }

    pub fn params(&self) -> &TextParams {
        &self.params
    }

    pub fn dim(&self) -> usize {
        self.params.dim
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Embeddings of a batch of sentences, in order; each has [`dim`](Self::dim) numbers.
    /// Sentences longer than `max_tokens` tokens (special tokens included) are truncated.
    ///
    /// See [`TextEncoder::batch_invariant`] for how the batch can matter.
    pub fn embed(&self, sentences: &[&str]) -> Result<Vec<Vec<f32>>> {
        match sentences {
            [] => Ok(Vec::new()),
            [one] if self.invariant => {
                let mut rows = self.run_batch(&[one, one])?;
                rows.truncate(1);
                Ok(rows)
            }
            _ => self.run_batch(sentences),
        }
    }

    fn run_batch(&self, sentences: &[&str]) -> Result<Vec<Vec<f32>>> {
        let what = self.model.card().label();
        let encodings = self
            .tokenizer
            .encode_batch(sentences.to_vec(), true)
            .map_err(|e| Error::invalid(format!("{what}: tokenizer: {e}")))?;
        let b = encodings.len();
        let longest = encodings.iter().map(|e| e.len()).max().unwrap_or(0);
        let l = if self.invariant {
            longest.div_ceil(PAD_MULTIPLE) * PAD_MULTIPLE
        } else {
            longest
        };
        let mut ids = Vec::with_capacity(b * l);
        let mut mask = Vec::with_capacity(b * l);
        let mut types = Vec::with_capacity(b * l);
        for e in &encodings {
            if e.len() != longest {
                return Err(Error::Internal(format!(
                    "{what}: tokenizer padding gave rows of {} and {longest} tokens",
                    e.len()
                )));
            }
            ids.extend(e.get_ids().iter().map(|&x| i64::from(x)));
            mask.extend(e.get_attention_mask().iter().map(|&x| i64::from(x)));
            types.extend(e.get_type_ids().iter().map(|&x| i64::from(x)));
            ids.extend(std::iter::repeat_n(self.pad_id, l - longest));
            mask.extend(std::iter::repeat_n(0, l - longest));
            types.extend(std::iter::repeat_n(0, l - longest));
        }
        let mut inputs = vec![
            ("input_ids", Tensor::i64(vec![b, l], ids)?),
            ("attention_mask", Tensor::i64(vec![b, l], mask)?),
        ];
        if self.token_types {
            inputs.push(("token_type_ids", Tensor::i64(vec![b, l], types)?));
        }
        let out = self.model.run(inputs)?.take("sentence_embedding")?;
        if out.shape != [b, self.params.dim] {
            return Err(Error::mismatch(
                what,
                format!(
                    "sentence_embedding has shape {:?} for {b} sentences, expected [{b}, {}]",
                    out.shape, self.params.dim
                ),
            ));
        }
        let data = out.into_f32("sentence_embedding")?;
        Ok(data.chunks(self.params.dim).map(<[f32]>::to_vec).collect())
    }
}

/// Batch-invariant rows are padded to a multiple of this many tokens.
const PAD_MULTIPLE: usize = 8;

/// The tokenizer with truncation to `max_tokens` and padding to the longest in each batch (the
/// file's own pad token and id are kept when it has them).
fn load_tokenizer(what: &str, path: &Path, max_tokens: usize) -> Result<Tokenizer> {
    let mut tok = Tokenizer::from_file(path).map_err(|e| {
        Error::mismatch(
            what,
            format!("tokenizer {} cannot be read: {e}", path.display()),
        )
    })?;
    let truncation = TruncationParams {
        max_length: max_tokens,
        ..tok.get_truncation().cloned().unwrap_or_default()
    };
    tok.with_truncation(Some(truncation))
        .map_err(|e| Error::mismatch(what, format!("tokenizer truncation: {e}")))?;
    let padding = match tok.get_padding().cloned() {
        Some(p) => PaddingParams {
            strategy: PaddingStrategy::BatchLongest,
            pad_to_multiple_of: None,
            ..p
        },
        None => {
            let mut p = PaddingParams::default();
            if let Some(id) = tok.token_to_id(&p.pad_token) {
                p.pad_id = id;
            }
            p
        }
    };
    tok.with_padding(Some(padding));
    Ok(tok)
}

/// Cosine similarity of two vectors of the same length (0 when either is zero).
pub fn cosine(a: &[f32], b: &[f32]) -> f64 {
    let (mut dot, mut na, mut nb) = (0f64, 0f64, 0f64);
    for (&x, &y) in a.iter().zip(b) {
        let (x, y) = (f64::from(x), f64::from(y));
        dot += x * y;
        na += x * x;
        nb += y * y;
    }
    if na == 0.0 || nb == 0.0 {
        0.0
    } else {
        dot / (na.sqrt() * nb.sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::cosine;

    #[test]
    fn cosine_of_parallel_and_orthogonal_vectors() {
        assert!((cosine(&[1.0, 2.0], &[2.0, 4.0]) - 1.0).abs() < 1e-12);
        assert!(cosine(&[1.0, 0.0], &[0.0, 3.0]).abs() < 1e-12);
        assert_eq!(cosine(&[0.0, 0.0], &[1.0, 1.0]), 0.0);
    }
}
