//! Evaluation of generated motion (`qpgesture eval`).

pub mod speech;
