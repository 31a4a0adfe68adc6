//! Each role's `params` (docs/FORMATS.md, "Roles and their params"), typed and checked.
//!
//! Values that FORMATS.md fixes for the whole project (16 kHz audio, 135-number frames at 60 fps,
//! an 8× VQ-VAE, a 240-frame phase window with 8 channels) are refused when a card says
//! otherwise: no code path here could use such a model.

use super::card::Role;
use crate::{Error, Result};
use serde::{de::DeserializeOwned, Deserialize, Serialize};
use std::path::Path;

/// Numbers per motion frame (15 joints × a 3×3 matrix).
pub const FRAME_DIM: usize = 135;
/// Motion frames per second.
pub const FPS: u32 = 60;
/// Audio samples per second.
pub const SAMPLE_RATE: u32 = 16_000;
/// Frames per VQ-VAE code.
pub const DOWNSAMPLE: usize = 8;
/// Frames in a phase encoder window (4 s), centred on the frame it describes.
pub const PHASE_WINDOW: usize = 240;
/// Phase channels; the manifold has twice as many numbers.
pub const PHASE_CHANNELS: usize = 8;
/// Audio quantizer kinds a card may name.
pub const AUDIO_KINDS: [&str; 3] = ["mel-pq", "oww-kmeans", "vq-wav2vec"];

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AudioParams {
    pub kind: String,
    pub sample_rate: u32,
    /// Size of each group's codebook.
    pub groups: Vec<u32>,
    /// Samples per token.
    pub hop: usize,
    /// Samples in the window a token depends on.
    pub receptive_field: usize,
    /// Tokens per second.
    pub token_rate: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reference {
    pub sentences: Vec<String>,
    /// sentence-transformers' embedding of each sentence.
    pub embeddings: Vec<Vec<f32>>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TextParams {
    pub dim: usize,
    pub max_tokens: usize,
    /// File name of the `tokenizers` JSON, beside the card.
    pub tokenizer: String,
    pub pooling: String,
    pub normalized: bool,
    pub reference: Reference,
}

/// Shared by the VQ-VAE encoder and decoder cards.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VqvaeParams {
    pub frame_dim: usize,
    pub downsample: usize,
    pub codebook_size: u32,
    pub code_dim: usize,
    pub fps: u32,
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
    /// How many preceding codes a decode needs so that a code's frames equal those of a longer
    /// decode.
    pub context_codes: usize,
}

impl VqvaeParams {
    /// The standardisation the VQ-VAE's frames are in (its card's mean and std).
    pub fn standardizer(&self) -> crate::motion::Standardizer {
        crate::motion::Standardizer {
            mean: self.mean.clone(),
            std: self.std.clone(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhaseParams {
    pub window: usize,
    pub channels: usize,
    pub fps: u32,
    pub input_dim: usize,
}

/// The evaluation's motion encoder: windows of canonical joint positions to a latent vector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionEncoderParams {
    /// Frames per window.
    pub window: usize,
    /// The rate of the windows' frames.
    pub fps: u32,
    /// Frames between the starts of consecutive windows.
    pub stride: usize,
    pub latent_dim: usize,
    /// The joints of each frame, in order: the 15 canonical joints.
    pub joints: Vec<String>,
    /// The positions' unit: `cm`.
    pub units: String,
}

/// A card's typed `params`, by role.
#[derive(Debug, Clone, PartialEq)]
pub enum Params {
    Audio(AudioParams),
    Text(TextParams),
    VqvaeEncoder(VqvaeParams),
    VqvaeDecoder(VqvaeParams),
    Phase(PhaseParams),
    MotionEncoder(MotionEncoderParams),
}

fn typed<T: DeserializeOwned>(what: &str, role: Role, value: &serde_json::Value) -> Result<T> {
    serde_json::from_value(value.clone())
        .map_err(|e| Error::mismatch(what, format!("params of the {role} role: {e}")))
}

fn ensure(what: &str, ok: bool, message: impl FnOnce() -> String) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(Error::mismatch(what, message()))
    }
}

impl Params {
    /// Parse and check `value` as the params of `role`; `what` names the card in errors.
    pub fn parse(what: &str, role: Role, value: &serde_json::Value) -> Result<Params> {
        let params = match role {
            Role::AudioQuantizer => Params::Audio(typed(what, role, value)?),
            Role::TextEncoder => Params::Text(typed(what, role, value)?),
            Role::VqvaeEncoder => Params::VqvaeEncoder(typed(what, role, value)?),
            Role::VqvaeDecoder => Params::VqvaeDecoder(typed(what, role, value)?),
            Role::PhaseEncoder => Params::Phase(typed(what, role, value)?),
            Role::MotionEncoder => Params::MotionEncoder(typed(what, role, value)?),
        };
        params.check(what)?;
        Ok(params)
    }

    fn check(&self, what: &str) -> Result<()> {
        match self {
            Params::Audio(p) => check_audio(what, p),
            Params::Text(p) => check_text(what, p),
            Params::VqvaeEncoder(p) | Params::VqvaeDecoder(p) => check_vqvae(what, p),
            Params::Phase(p) => check_phase(what, p),
            Params::MotionEncoder(p) => check_motion_encoder(what, p),
        }
    }

    /// Files the params name, beside the card (the text encoder's tokenizer).
    pub fn check_files(&self, what: &str, dir: &Path) -> Result<()> {
        if let Params::Text(p) = self {
            let tok = dir.join(&p.tokenizer);
            if !tok.is_file() {
                return Err(Error::NotFound(format!(
                    "{what}: tokenizer {} (params.tokenizer) does not exist",
                    tok.display()
                )));
            }
        }
        Ok(())
    }
}

fn check_audio(what: &str, p: &AudioParams) -> Result<()> {
    ensure(what, AUDIO_KINDS.contains(&p.kind.as_str()), || {
        format!(
            "params.kind is `{}`, expected one of {AUDIO_KINDS:?}",
            p.kind
        )
    })?;
    ensure(what, p.sample_rate == SAMPLE_RATE, || {
        format!(
            "params.sample_rate is {}, expected {SAMPLE_RATE}",
            p.sample_rate
        )
    })?;
    ensure(what, !p.groups.is_empty(), || {
        "params.groups is empty".into()
    })?;
    ensure(what, p.groups.iter().all(|&g| g > 0), || {
        format!("params.groups {:?} has an empty group", p.groups)
    })?;
    ensure(what, p.hop > 0, || "params.hop is 0".into())?;
    ensure(what, p.hop <= p.receptive_field, || {
        format!(
            "params.hop {} exceeds params.receptive_field {} (samples between windows would be \
             ignored)",
            p.hop, p.receptive_field
        )
    })?;
    let rate = f64::from(p.sample_rate) / p.hop as f64;
    ensure(
        what,
        (p.token_rate - rate).abs() <= 1e-6 * rate.max(1.0),
        || {
            format!(
                "params.token_rate is {}, but sample_rate / hop = {rate}",
                p.token_rate
            )
        },
    )
}

fn check_text(what: &str, p: &TextParams) -> Result<()> {
    ensure(what, p.dim > 0, || "params.dim is 0".into())?;
    ensure(what, p.max_tokens >= 2, || {
        format!(
            "params.max_tokens is {}, too few for [CLS] and [SEP]",
            p.max_tokens
        )
    })?;
    ensure(what, p.pooling == "mean", || {
        format!("params.pooling is `{}`, expected `mean`", p.pooling)
    })?;
    ensure(what, p.normalized, || {
        "params.normalized is false, expected true".into()
    })?;
    let r = &p.reference;
    ensure(what, r.sentences.len() == r.embeddings.len(), || {
        format!(
            "params.reference has {} sentences but {} embeddings",
            r.sentences.len(),
            r.embeddings.len()
        )
    })?;
    match r.embeddings.iter().position(|e| e.len() != p.dim) {
        None => Ok(()),
        Some(i) => Err(Error::mismatch(
            what,
            format!(
                "params.reference.embeddings[{i}] has {} numbers, params.dim is {}",
                r.embeddings[i].len(),
                p.dim
            ),
        )),
    }
}

fn check_vqvae(what: &str, p: &VqvaeParams) -> Result<()> {
    ensure(what, p.frame_dim == FRAME_DIM, || {
        format!("params.frame_dim is {}, expected {FRAME_DIM}", p.frame_dim)
    })?;
    ensure(what, p.downsample == DOWNSAMPLE, || {
        format!(
            "params.downsample is {}, expected {DOWNSAMPLE}",
            p.downsample
        )
    })?;
    ensure(what, p.fps == FPS, || {
        format!("params.fps is {}, expected {FPS}", p.fps)
    })?;
    ensure(what, p.codebook_size > 0, || {
        "params.codebook_size is 0".into()
    })?;
    ensure(what, p.code_dim > 0, || "params.code_dim is 0".into())?;
    ensure(
        what,
        p.mean.len() == FRAME_DIM && p.std.len() == FRAME_DIM,
        || {
            format!(
                "params.mean and params.std have {} and {} numbers, expected {FRAME_DIM} each",
                p.mean.len(),
                p.std.len()
            )
        },
    )?;
    ensure(
        what,
        p.std.iter().all(|s| s.is_finite() && *s > 0.0),
        || "params.std holds a value that is not a positive number".into(),
    )
}

fn check_phase(what: &str, p: &PhaseParams) -> Result<()> {
    ensure(what, p.window == PHASE_WINDOW, || {
        format!("params.window is {}, expected {PHASE_WINDOW}", p.window)
    })?;
    ensure(what, p.channels == PHASE_CHANNELS, || {
        format!(
            "params.channels is {}, expected {PHASE_CHANNELS}",
            p.channels
        )
    })?;
    ensure(what, p.fps == FPS, || {
        format!("params.fps is {}, expected {FPS}", p.fps)
    })?;
    ensure(what, p.input_dim == FRAME_DIM, || {
        format!("params.input_dim is {}, expected {FRAME_DIM}", p.input_dim)
    })
}

fn check_motion_encoder(what: &str, p: &MotionEncoderParams) -> Result<()> {
    use crate::motion::canonical::CANONICAL_JOINTS;
    ensure(what, p.window >= 2, || {
        format!("params.window is {}, expected at least 2", p.window)
    })?;
    ensure(what, p.fps > 0, || "params.fps is 0".into())?;
    ensure(what, p.stride > 0, || "params.stride is 0".into())?;
    ensure(what, p.latent_dim > 0, || "params.latent_dim is 0".into())?;
    ensure(what, p.joints == CANONICAL_JOINTS, || {
        format!(
            "params.joints is {:?}, expected the canonical joints {CANONICAL_JOINTS:?}",
            p.joints
        )
    })?;
    ensure(what, p.units == "cm", || {
        format!("params.units is `{}`, expected `cm`", p.units)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn audio() -> serde_json::Value {
        json!({"kind": "mel-pq", "sample_rate": 16000, "groups": [320, 320], "hop": 160,
               "receptive_field": 400, "token_rate": 100.0})
    }

    fn message(r: Result<Params>) -> String {
        r.err().map(|e| e.to_string()).unwrap_or_default()
    }

    #[test]
    fn audio_params_are_checked() {
        assert!(Params::parse("aq", Role::AudioQuantizer, &audio()).is_ok());
        let mut v = audio();
        v["groups"] = json!([]);
        assert!(message(Params::parse("aq", Role::AudioQuantizer, &v)).contains("groups is empty"));
        let mut v = audio();
        v["hop"] = json!(480);
        v["token_rate"] = json!(16000.0 / 480.0);
        assert!(message(Params::parse("aq", Role::AudioQuantizer, &v)).contains("exceeds"));
        let mut v = audio();
        v["token_rate"] = json!(50);
        assert!(message(Params::parse("aq", Role::AudioQuantizer, &v)).contains("token_rate"));
        let mut v = audio();
        v.as_object_mut().map(|o| o.remove("hop"));
        assert!(message(Params::parse("aq", Role::AudioQuantizer, &v)).contains("hop"));
    }

    #[test]
    fn fixed_constants_are_enforced() {
        let vq = json!({"frame_dim": 134, "downsample": 8, "codebook_size": 16, "code_dim": 4,
                        "fps": 60, "mean": [], "std": [], "context_codes": 0});
        let m = message(Params::parse("enc", Role::VqvaeEncoder, &vq));
        assert!(m.contains("frame_dim is 134, expected 135"), "{m}");
        let ph = json!({"window": 120, "channels": 8, "fps": 60, "input_dim": 135});
        let m = message(Params::parse("ph", Role::PhaseEncoder, &ph));
        assert!(m.contains("window is 120, expected 240"), "{m}");
    }

    #[test]
    fn motion_encoder_params_are_checked() {
        let joints = crate::motion::canonical::CANONICAL_JOINTS;
        let good = json!({"window": 64, "fps": 30, "stride": 8, "latent_dim": 32,
                          "joints": joints, "units": "cm"});
        assert!(Params::parse("me", Role::MotionEncoder, &good).is_ok());
        let mut v = good.clone();
        v["units"] = json!("m");
        let m = message(Params::parse("me", Role::MotionEncoder, &v));
        assert!(m.contains("units is `m`"), "{m}");
        let mut v = good;
        v["joints"] = json!(["Spine"]);
        let m = message(Params::parse("me", Role::MotionEncoder, &v));
        assert!(m.contains("params.joints"), "{m}");
    }
}
