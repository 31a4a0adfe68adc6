//! Matching (DESIGN.md §6): the pieces of one matching step.

pub mod levenshtein;
pub mod matcher;
