//! The phase encoder (DeepPhase-style autoencoder, encoder half): a 240-frame window of raw
//! rotational velocity, centred on a frame, to that frame's phase manifold and parameters.

use super::card::Role;
use super::params::{Params, PhaseParams, FRAME_DIM, PHASE_CHANNELS, PHASE_WINDOW};
use super::requirements::Requirements;
use super::runtime::SessionConfig;
use super::session::Model;
use super::tensor::Tensor;
use crate::{Error, Result};
use std::path::Path;
use std::sync::Arc;

/// Numbers in the phase manifold: `[A·sin 2πS; A·cos 2πS]` over the channels.
pub const MANIFOLD_DIM: usize = 2 * PHASE_CHANNELS;

/// One velocity frame (unstandardised, per second).
pub type Velocity = [f32; FRAME_DIM];

/// Everything the encoder says about one window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    pub manifold: [f32; MANIFOLD_DIM],
    pub amplitude: [f32; PHASE_CHANNELS],
    pub frequency: [f32; PHASE_CHANNELS],
    pub offset: [f32; PHASE_CHANNELS],
    pub shift: [f32; PHASE_CHANNELS],
}

/// Cheap to clone: clones share the session.
#[derive(Debug, Clone)]
pub struct PhaseEncoder {
    model: Arc<Model>,
    params: PhaseParams,
}

impl PhaseEncoder {
    pub fn load(card: impl AsRef<Path>, config: &SessionConfig) -> Result<Self> {
        Self::from_model(Model::load(card, config)?)
    }

    pub fn from_model(model: Model) -> Result<Self> {
        Requirements::role(Role::PhaseEncoder)
            .frame_dim(FRAME_DIM)
            .check(model.card())?;
        let params = match &model.card().params {
            Params::Phase(p) => p.clone(),
            _ => return Err(Error::Internal("phase card without phase params".into())),
        };
        Ok(PhaseEncoder {
            model: Arc::new(model),
            params,
        })
    }

    pub fn params(&self) -> &PhaseParams {
        &self.params
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Phase manifolds of a batch of windows, each exactly 240 velocity frames.
    pub fn manifold(&self, windows: &[&[Velocity]]) -> Result<Vec<[f32; MANIFOLD_DIM]>> {
        Ok(self
            .phase(windows)?
            .into_iter()
            .map(|p| p.manifold)
            .collect())
    }

    /// All outputs for a batch of windows, each exactly 240 velocity frames.
    pub fn phase(&self, windows: &[&[Velocity]]) -> Result<Vec<Phase>> {
        if windows.is_empty() {
            return Ok(Vec::new());
        }
        if let Some((i, w)) = windows
            .iter()
            .enumerate()
            .find(|(_, w)| w.len() != PHASE_WINDOW)
        {
            return Err(Error::invalid(format!(
                "phase window {i} has {} frames, the encoder takes {PHASE_WINDOW}",
                w.len()
            )));
        }
        let b = windows.len();
        let data: Vec<f32> = windows
            .iter()
            .flat_map(|w| w.iter().flatten())
            .copied()
            .collect();
        let input = Tensor::f32(vec![b, PHASE_WINDOW, FRAME_DIM], data)?;
        let mut out = self.model.run(vec![("velocity", input)])?;
        let what = self.model.card().label();
        let mut take = |name: &str, width: usize| -> Result<Vec<f32>> {
            let t = out.take(name)?;
            if t.shape != [b, width] {
                return Err(Error::mismatch(
                    &what,
                    format!("{name} has shape {:?}, expected [{b}, {width}]", t.shape),
                ));
            }
            t.into_f32(name)
        };
        let manifold = take("manifold", MANIFOLD_DIM)?;
        let amplitude = take("amplitude", PHASE_CHANNELS)?;
        let frequency = take("frequency", PHASE_CHANNELS)?;
        let offset = take("offset", PHASE_CHANNELS)?;
        let shift = take("shift", PHASE_CHANNELS)?;
        Ok((0..b)
            .map(|i| Phase {
                manifold: row(&manifold, i),
                amplitude: row(&amplitude, i),
                frequency: row(&frequency, i),
                offset: row(&offset, i),
                shift: row(&shift, i),
            })
            .collect())
    }
}

fn row<const N: usize>(data: &[f32], i: usize) -> [f32; N] {
    let mut r = [0f32; N];
    r.copy_from_slice(&data[i * N..(i + 1) * N]);
    r
}
