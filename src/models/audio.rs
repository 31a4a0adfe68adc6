//! The audio quantizer: 16 kHz speech to per-group token ids, in one go or chunk by chunk.
//!
//! FORMATS.md's rule: for `N ≥ receptive_field` samples the model gives
//! `T = ⌊(N − receptive_field) / hop⌋ + 1` tokens, and token `t` depends only on samples
//! `[t·hop, t·hop + receptive_field)`. [`StreamingQuantizer`] relies on it: it keeps the samples
//! from the next token's window start on, runs the model on the longest prefix that holds whole
//! windows and drops what no later token needs, so that any chunking gives the batch tokens.

use super::card::Role;
use super::params::AudioParams;
use super::requirements::Requirements;
use super::runtime::SessionConfig;
use super::session::Model;
use super::tensor::Tensor;
use crate::{Error, Result};
use std::path::Path;
use std::sync::Arc;

/// The most samples one run of the model takes in [`StreamingQuantizer::push`]: 10 s at
/// 16 kHz.
pub const MAX_RUN_SAMPLES: usize = 160_000;

/// One token: a code id per group.
pub type Token = Vec<u32>;

/// Cheap to clone: clones share the session.
#[derive(Debug, Clone)]
pub struct AudioQuantizer {
    model: Arc<Model>,
    params: AudioParams,
}

impl AudioQuantizer {
    pub fn load(card: impl AsRef<Path>, config: &SessionConfig) -> Result<Self> {
        Self::from_model(Model::load(card, config)?)
    }

    pub fn from_model(model: Model) -> Result<Self> {
        Requirements::role(Role::AudioQuantizer).check(model.card())?;
        let params = match &model.card().params {
            super::params::Params::Audio(p) => p.clone(),
            _ => return Err(Error::Internal("audio card without audio params".into())),
        };
        Ok(AudioQuantizer {
            model: Arc::new(model),
            params,
        })
    }

    pub fn params(&self) -> &AudioParams {
        &self.params
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Tokens the model gives for `n` samples.
    pub fn token_count(&self, n: usize) -> usize {
        token_count(n, self.params.hop, self.params.receptive_field)
    }

    /// Tokens (T × G) of a whole 16 kHz mono signal; none when it is shorter than one window.
    pub fn quantize(&self, samples: &[f32]) -> Result<Vec<Token>> {
        let expected = self.token_count(samples.len());
        if expected == 0 {
            return Ok(Vec::new());
        }
        let what = self.model.card().label();
        let input = Tensor::f32(vec![1, samples.len()], samples.to_vec())?;
        let mut out = self.model.run(vec![("waveform", input)])?;
        let tokens = out.take("tokens")?;
        let g = self.params.groups.len();
        if tokens.shape != [1, expected, g] {
            return Err(Error::mismatch(
                what,
                format!(
                    "tokens of {} samples have shape {:?}; hop {} and receptive_field {} give \
                     [1, {expected}, {g}]",
                    samples.len(),
                    tokens.shape,
                    self.params.hop,
                    self.params.receptive_field
                ),
            ));
        }
        let ids = tokens.into_i64("tokens")?;
        ids.chunks(g)
            .map(|t| {
                t.iter()
                    .zip(&self.params.groups)
                    .enumerate()
                    .map(|(i, (&id, &size))| {
                        u32::try_from(id).ok().filter(|&v| v < size).ok_or_else(|| {
                            Error::mismatch(
                                &what,
                                format!("token id {id} of group {i} is outside 0..{size}"),
                            )
                        })
                    })
                    .collect()
            })
            .collect()
    }

    /// A stream that gives exactly [`quantize`](Self::quantize)'s tokens, whatever the chunks.
    pub fn stream(&self) -> StreamingQuantizer {
        StreamingQuantizer {
            quantizer: self.clone(),
            buffer: Vec::new(),
            emitted: 0,
        }
    }

    /// Number of distinct folded symbols (the product of the group sizes).
    pub fn symbol_count(&self) -> u64 {
        self.params.groups.iter().map(|&g| u64::from(g)).product()
    }

    /// One token folded into one symbol: `g0·|G1| + g1` for two groups (mixed radix in general).
    pub fn symbol(&self, token: &[u32]) -> Result<u64> {
        symbol(&self.params.groups, token)
    }
}

/// `⌊(n − receptive_field) / hop⌋ + 1` for `n ≥ receptive_field`, else 0.
pub fn token_count(n: usize, hop: usize, receptive_field: usize) -> usize {
    if n < receptive_field || hop == 0 {
        0
    } else {
        (n - receptive_field) / hop + 1
    }
}

/// Fold a token (one id per group, group sizes `groups`) into one number, first group most
/// significant: `g0·|G1| + g1` for two groups.
pub fn symbol(groups: &[u32], token: &[u32]) -> Result<u64> {
    if token.len() != groups.len() {
        return Err(Error::invalid(format!(
            "token has {} ids, the quantizer has {} groups",
            token.len(),
            groups.len()
        )));
    }
    let mut s = 0u64;
    for (i, (&id, &size)) in token.iter().zip(groups).enumerate() {
        if id >= size {
            return Err(Error::invalid(format!(
                "token id {id} of group {i} is outside 0..{size}"
            )));
        }
        s = s * u64::from(size) + u64::from(id);
    }
    Ok(s)
}

/// Chunk-by-chunk quantization (see the module documentation).
#[derive(Debug, Clone)]
pub struct StreamingQuantizer {
    quantizer: AudioQuantizer,
    /// Samples from the next token's window start on.
    buffer: Vec<f32>,
    emitted: u64,
}

impl StreamingQuantizer {
    /// Add samples; returns the tokens that became complete (possibly none). The model runs on
    /// at most [`MAX_RUN_SAMPLES`] samples at a time however long the chunk, so what one run
    /// holds is bounded. On an error the chunk is not consumed and the stream is as before.
    pub fn push(&mut self, chunk: &[f32]) -> Result<Vec<Token>> {
        let (hop, rf) = (
            self.quantizer.params.hop,
            self.quantizer.params.receptive_field,
        );
        let old_len = self.buffer.len();
        self.buffer.extend_from_slice(chunk);
        let k = token_count(self.buffer.len(), hop, rf);
        if k == 0 {
            return Ok(Vec::new());
        }
        // Tokens per run: whole windows within the bound (at least one).
        let per_run = token_count(MAX_RUN_SAMPLES.max(rf), hop, rf).max(1);
        let mut tokens = Vec::with_capacity(k);
        let mut done = 0usize;
        while done < k {
            let n = per_run.min(k - done);
            let start = done * hop;
            match self
                .quantizer
                .quantize(&self.buffer[start..start + (n - 1) * hop + rf])
            {
                Ok(t) => tokens.extend(t),
                Err(e) => {
                    self.buffer.truncate(old_len);
                    return Err(e);
                }
            }
            done += n;
        }
        self.buffer.drain(..k * hop);
        self.emitted += k as u64;
        Ok(tokens)
    }

    /// Tokens given so far.
    pub fn emitted(&self) -> u64 {
        self.emitted
    }

    /// Samples held for tokens not yet complete.
    pub fn buffered(&self) -> usize {
        self.buffer.len()
    }

    /// Forget everything: the next sample is the start of a new signal.
    pub fn reset(&mut self) {
        self.buffer.clear();
        self.emitted = 0;
    }

    pub fn quantizer(&self) -> &AudioQuantizer {
        &self.quantizer
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn token_count_follows_the_receptive_field_rule() {
        assert_eq!(token_count(399, 160, 400), 0);
        assert_eq!(token_count(400, 160, 400), 1);
        assert_eq!(token_count(559, 160, 400), 1);
        assert_eq!(token_count(560, 160, 400), 2);
        assert_eq!(token_count(16000, 160, 400), 98);
    }

    #[test]
    fn symbols_fold_first_group_most_significant() {
        assert_eq!(symbol(&[320, 320], &[0, 0]).unwrap(), 0);
        assert_eq!(symbol(&[320, 320], &[2, 5]).unwrap(), 2 * 320 + 5);
        assert_eq!(symbol(&[5, 3], &[4, 2]).unwrap(), 14);
        assert!(symbol(&[5, 3], &[5, 0]).is_err());
        assert!(symbol(&[5, 3], &[1]).is_err());
    }
}
