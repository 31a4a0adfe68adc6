//! qpgesture: a real-time co-speech gesture server built on QPGesture (Yang et al., CVPR 2023).
//!
//! The core (motion, corpus, models, and later the database, matcher and stream session) knows
//! nothing of its front ends; `cli` is a thin adapter over it.

// Every `unsafe` block says why it holds.
#![warn(clippy::undocumented_unsafe_blocks)]

pub mod audio_features;
pub mod cli;
pub mod corpus;
pub mod database;
pub mod engine;
pub mod error;
pub mod eval;
pub mod loadtest;
pub mod matching;
pub mod models;
pub mod motion;
pub mod retarget;
pub mod sampling;
pub mod server;
pub mod stream;

pub use error::{Error, ErrorKind, Result};
