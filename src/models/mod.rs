//! ONNX models through `ort`: cards, sessions, the tokenizer, the probe check.
//!
//! - [`runtime`]: finding and loading the ONNX Runtime shared library, session options.
//! - [`card`], [`params`], [`contract`]: model cards (docs/FORMATS.md) and their validation.
//! - [`session`]: [`Model`], a validated card with its session; [`requirements`] for callers.
//! - [`audio`], [`text`], [`vqvae`], [`phase`], [`motion_encoder`]: typed wrappers, one per role.
//! - [`set`]: the default models directory and [`ModelSet`]; [`probe`] and [`check`] for
//!   `qpgesture models check`.

pub mod audio;
pub mod card;
pub mod check;
pub mod contract;
pub mod motion_encoder;
pub mod params;
pub mod phase;
pub mod probe;
pub mod requirements;
pub mod runtime;
pub mod session;
pub mod set;
pub mod tensor;
pub mod text;
pub mod vqvae;

pub use audio::{symbol, AudioQuantizer, StreamingQuantizer, Token};
pub use card::{Card, DType, Dim, ModelCard, Role, TensorSpec};
pub use motion_encoder::MotionEncoder;
pub use params::{
    AudioParams, MotionEncoderParams, Params, PhaseParams, TextParams, VqvaeParams, DOWNSAMPLE,
    FPS, FRAME_DIM, PHASE_CHANNELS, PHASE_WINDOW, SAMPLE_RATE,
};
pub use phase::{Phase, PhaseEncoder, Velocity, MANIFOLD_DIM};
pub use requirements::Requirements;
pub use runtime::{GraphOptimization, SessionConfig};
pub use session::Model;
pub use set::{default_dir, ModelSet};
pub use tensor::Tensor;
pub use text::{cosine, TextEncoder};
pub use vqvae::{Frame, VqvaeDecoder, VqvaeEncoder};
