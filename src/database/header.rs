//! The JSON header of a database file: what the sections mean and where they lie.

use super::format::SectionEntry;
use crate::audio_features::AudioFeatureSettings;
use serde::{Deserialize, Serialize};

/// The `format` value of every header.
pub const FORMAT_NAME: &str = "qpgesture-db";

/// How the per-position features were sampled (DESIGN.md §5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Audio window: tokens sampled at the code centres from `audio_codes_before` codes before
    /// to `audio_codes_after` codes after the position's code, every `audio_stride_codes` codes.
    pub audio_codes_before: usize,
    pub audio_codes_after: usize,
    pub audio_stride_codes: usize,
    /// Text context: the words whose centre lies within this many codes of the code centre.
    pub text_radius_codes: usize,
    /// Copies of a code decoded for its signature.
    pub signature_run: usize,
    /// Word gaps longer than this (seconds) split clips.
    pub clip_gap: f64,
    /// Mirrored copies of the takes were added.
    pub mirror: bool,
    /// Per-position continuous audio features (`build-db --audio-features`), for the cosine
    /// audio ablation: how they were made. `None`: the database has none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub audio_features: Option<AudioFeatureSettings>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            audio_codes_before: 4,
            audio_codes_after: 4,
            audio_stride_codes: 1,
            text_radius_codes: 3,
            signature_run: 30,
            clip_gap: crate::corpus::export::CLIP_GAP,
            mirror: false,
            audio_features: None,
        }
    }
}

impl Settings {
    /// Audio symbols per window.
    pub fn window(&self) -> usize {
        let stride = self.audio_stride_codes.max(1);
        self.audio_codes_before / stride + self.audio_codes_after / stride + 1
    }
}

/// One model the database was built with: its role and the sha256 its card gives.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModelHash {
    pub role: String,
    pub name: String,
    pub version: String,
    pub sha256: String,
}

/// One clip: frames `[first_frame, end_frame)` of its take (cut to whole codes) and its
/// positions `[first_position, first_position + positions)`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ClipEntry {
    pub first_frame: usize,
    pub end_frame: usize,
    pub first_position: usize,
    pub positions: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TakeEntry {
    pub name: String,
    pub mirrored: bool,
    /// Frames at 60 fps, and seconds.
    pub frames: usize,
    pub duration: f64,
    pub clips: Vec<ClipEntry>,
}

/// Sizes of the sections, as the matcher's view names them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counts {
    pub positions: usize,
    pub frames: usize,
    pub clips: usize,
    pub codebook_size: usize,
    pub sentences: usize,
    pub window: usize,
    pub text_dim: usize,
    pub velocity_dim: usize,
    pub signature_dim: usize,
    pub audio_feature_dim: usize,
    pub joints: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub format: String,
    pub fps: f64,
    /// The skeleton as a BVH file of one frame at `fps`: the corpus mean pose, the base that
    /// generated frames are written over (joints outside the 15 keep its rotations).
    pub skeleton_bvh: String,
    /// The standardisation the frames and signatures are in (the VQ-VAE's).
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
    pub settings: Settings,
    pub models: Vec<ModelHash>,
    pub takes: Vec<TakeEntry>,
    pub counts: Counts,
    /// Names of the 15 canonical joints, in `joint_heights` order.
    pub joints: Vec<String>,
    pub sections: Vec<SectionEntry>,
}
