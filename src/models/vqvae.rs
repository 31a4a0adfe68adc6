//! The gesture VQ-VAE: standardised 60 fps frames to codes (one per 8 frames) and back.

use super::card::Role;
use super::params::{Params, VqvaeParams, FRAME_DIM};
use super::requirements::Requirements;
use super::runtime::SessionConfig;
use super::session::Model;
use super::tensor::Tensor;
use crate::{Error, Result};
use std::path::Path;
use std::sync::Arc;

/// One standardised motion frame (FORMATS.md, "Motion features").
pub type Frame = [f32; FRAME_DIM];

fn vqvae_params(model: &Model, role: Role) -> Result<VqvaeParams> {
    Requirements::role(role)
        .frame_dim(FRAME_DIM)
        .check(model.card())?;
    match &model.card().params {
        Params::VqvaeEncoder(p) | Params::VqvaeDecoder(p) => Ok(p.clone()),
        _ => Err(Error::Internal("VQ-VAE card without VQ-VAE params".into())),
    }
}

fn check_codes(what: &str, codes: &[i64], codebook_size: u32) -> Result<Vec<u32>> {
    codes
        .iter()
        .map(|&c| {
            u32::try_from(c)
                .ok()
                .filter(|&v| v < codebook_size)
                .ok_or_else(|| {
                    Error::mismatch(what, format!("code {c} is outside 0..{codebook_size}"))
                })
        })
        .collect()
}

/// A VQ-VAE half (encoder or decoder): its shared session and its card's parameters.
macro_rules! vqvae_half {
    ($name:ident, $role:expr) => {
        /// Cheap to clone: clones share the session.
        #[derive(Debug, Clone)]
        pub struct $name {
            model: Arc<Model>,
            params: VqvaeParams,
        }

        impl $name {
            pub fn load(card: impl AsRef<Path>, config: &SessionConfig) -> Result<Self> {
                Self::from_model(Model::load(card, config)?)
            }

            pub fn from_model(model: Model) -> Result<Self> {
                let params = vqvae_params(&model, $role)?;
                Ok($name {
                    model: Arc::new(model),
                    params,
                })
            }

            pub fn params(&self) -> &VqvaeParams {
                &self.params
            }

            pub fn model(&self) -> &Model {
                &self.model
            }
        }
    };
}

vqvae_half!(VqvaeEncoder, Role::VqvaeEncoder);
vqvae_half!(VqvaeDecoder, Role::VqvaeDecoder);

impl VqvaeEncoder {
    /// Codes of standardised frames; the frame count must be a multiple of `downsample` (8),
    /// and gives that many times fewer codes.
    pub fn encode(&self, frames: &[Frame]) -> Result<Vec<u32>> {
        let down = self.params.downsample;
        if frames.is_empty() || !frames.len().is_multiple_of(down) {
            return Err(Error::invalid(format!(
                "VQ-VAE encode needs a positive multiple of {down} frames, got {}",
                frames.len()
            )));
        }
        let what = self.model.card().label();
        let data: Vec<f32> = frames.iter().flatten().copied().collect();
        let input = Tensor::f32(vec![1, frames.len(), FRAME_DIM], data)?;
        let codes = self.model.run(vec![("motion", input)])?.take("codes")?;
        let k = frames.len() / down;
        if codes.shape != [1, k] {
            return Err(Error::mismatch(
                what,
                format!(
                    "codes of {} frames have shape {:?}, expected [1, {k}]",
                    frames.len(),
                    codes.shape
                ),
            ));
        }
        check_codes(&what, &codes.into_i64("codes")?, self.params.codebook_size)
    }
}

impl VqvaeDecoder {
    /// Standardised frames of codes: `downsample` (8) frames per code.
    pub fn decode(&self, codes: &[u32]) -> Result<Vec<Frame>> {
        if codes.is_empty() {
            return Ok(Vec::new());
        }
        let what = self.model.card().label();
        if let Some(&c) = codes.iter().find(|&&c| c >= self.params.codebook_size) {
            return Err(Error::invalid(format!(
                "{what}: code {c} is outside 0..{}",
                self.params.codebook_size
            )));
        }
        let ids = codes.iter().map(|&c| i64::from(c)).collect();
        let input = Tensor::i64(vec![1, codes.len()], ids)?;
        let motion = self.model.run(vec![("codes", input)])?.take("motion")?;
        let n = codes.len() * self.params.downsample;
        if motion.shape != [1, n, FRAME_DIM] {
            return Err(Error::mismatch(
                what,
                format!(
                    "motion of {} codes has shape {:?}, expected [1, {n}, {FRAME_DIM}]",
                    codes.len(),
                    motion.shape
                ),
            ));
        }
        let data = motion.into_f32("motion")?;
        Ok(data
            .chunks_exact(FRAME_DIM)
            .map(|c| {
                let mut f = [0f32; FRAME_DIM];
                f.copy_from_slice(c);
                f
            })
            .collect())
    }

    /// Frames of `codes` as they come out when decoded after `context` (the codes before them):
    /// only the last `context_codes` of `context` are decoded with them, which by the card's
    /// promise gives the frames a decode of the whole sequence gives.
    pub fn decode_with_context(&self, context: &[u32], codes: &[u32]) -> Result<Vec<Frame>> {
        if codes.is_empty() {
            return Ok(Vec::new());
        }
        let ctx = &context[context.len().saturating_sub(self.params.context_codes)..];
        let all: Vec<u32> = ctx.iter().chain(codes).copied().collect();
        let mut frames = self.decode(&all)?;
        frames.drain(..ctx.len() * self.params.downsample);
        Ok(frames)
    }
}
