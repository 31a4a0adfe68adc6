//! Matching: the pieces of one matching step.

pub mod levenshtein;
pub mod matcher;
