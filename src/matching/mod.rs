//! Matching: the pieces of one matching step.

// No function here over 100 lines of code or 7 arguments (the thresholds are in clippy.toml).
#![warn(clippy::too_many_lines)]

pub mod levenshtein;
pub mod matcher;
