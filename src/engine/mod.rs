//! The step engine: speech in, gesture steps and frames out, incrementally.
//!
//! - [`plan`]: which tokens and words each step matches, and when a step is ready.
//! - [`generator`]: the matcher driven step after step, its state carried along.
//! - [`text`]: context sentences to embeddings.
//! - [`frames`]: the chosen codes to frames through the VQ-VAE decoder, chunk by chunk.
//! - [`motion`]: frames to a BVH motion on the database's skeleton.
//! - [`step_engine`]: all of the above as one object, which offline generation and a stream
//!   session both drive.
//! - [`offline`]: a whole utterance through a step engine (`qpgesture generate`).
//! - [`record`]: the codes JSON.
//! - [`reconstruct`]: a take through the VQ-VAE and back (the decoding ceiling).
//!
//! Offline generation and a stream use the same parts in the same order, so for the same audio,
//! words and seed they give the same codes and frames.

// No function here over 100 lines of code or 7 arguments (the thresholds are in clippy.toml).
#![warn(clippy::too_many_lines)]

pub mod frames;
pub mod generator;
pub mod motion;
pub mod offline;
pub mod plan;
pub mod reconstruct;
pub mod record;
pub mod step_engine;
pub mod text;

pub use frames::{FrameDecoder, DEFAULT_LOOKAHEAD_CODES, JOIN_CROSSFADE_FRAMES};
pub use generator::{Generator, StepRecord};
pub use motion::{destandardize, motion_of};
pub use offline::{generate, Generation, OfflineConfig, Speech};
pub use plan::{frames_for, PlanConfig, PlannedStep, StepPlanner};
pub use reconstruct::{reconstruct, Reconstruction};
pub use record::StepJson;
pub use step_engine::{EngineConfig, EngineStep, StepDurations, StepEngine};
pub use text::{unit, ContextEmbedder};
