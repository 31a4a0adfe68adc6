//! The evaluation's motion encoder (the encoder half of a motion autoencoder): a window of
//! canonical joint positions (cm, root-relative, heading-free; `eval::positions`) to a latent
//! vector, for the Fréchet gesture distance in feature space. Normalisation is in the graph.

use super::card::Role;
use super::params::{MotionEncoderParams, Params};
use super::requirements::Requirements;
use super::runtime::SessionConfig;
use super::session::Model;
use super::tensor::Tensor;
use crate::{Error, Result};
use std::path::Path;

#[derive(Debug)]
pub struct MotionEncoder {
    model: Model,
    params: MotionEncoderParams,
}

impl MotionEncoder {
    pub fn load(card: impl AsRef<Path>, config: &SessionConfig) -> Result<Self> {
        Self::from_model(Model::load(card, config)?)
    }

    pub fn from_model(model: Model) -> Result<Self> {
        Requirements::role(Role::MotionEncoder).check(model.card())?;
        let params = match &model.card().params {
            Params::MotionEncoder(p) => p.clone(),
            _ => {
                return Err(Error::Internal(
                    "motion encoder card without its params".into(),
                ))
            }
        };
        Ok(MotionEncoder { model, params })
    }

    pub fn params(&self) -> &MotionEncoderParams {
        &self.params
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Numbers per frame: 3 per joint.
    pub fn frame_dim(&self) -> usize {
        3 * self.params.joints.len()
    }

    /// Latents of a batch of windows, each `window × frame_dim` numbers (frame-major, joint-major
    /// x, y, z within a frame).
    pub fn encode(&self, windows: &[Vec<f32>]) -> Result<Vec<Vec<f32>>> {
        if windows.is_empty() {
            return Ok(Vec::new());
        }
        let (w, d) = (self.params.window, self.frame_dim());
        if let Some((i, x)) = windows.iter().enumerate().find(|(_, x)| x.len() != w * d) {
            return Err(Error::invalid(format!(
                "motion window {i} has {} numbers, the encoder takes {w} × {d}",
                x.len()
            )));
        }
        let b = windows.len();
        let data: Vec<f32> = windows.iter().flatten().copied().collect();
        let input = Tensor::f32(vec![b, w, d], data)?;
        let mut out = self.model.run(vec![("positions", input)])?;
        let latent = out.take("latent")?;
        let n = self.params.latent_dim;
        if latent.shape != [b, n] {
            return Err(Error::mismatch(
                self.model.card().label(),
                format!("latent has shape {:?}, expected [{b}, {n}]", latent.shape),
            ));
        }
        let flat = latent.into_f32("latent")?;
        Ok(flat.chunks(n).map(<[f32]>::to_vec).collect())
    }
}
