//! The synthetic speaker: a deterministic corpus of takes (speech from espeak-ng with exact word
//! times, and upper-body motion on BEAT's skeleton that follows documented gesture rules), so
//! that tests and the default models have data whose structure is known.
//!
//! `docs/SYNTHETIC_SPEAKER.md` states every rule; `NAME.rules.json` records every event the
//! rules produced in a take. The pipeline for a take: [`grammar`] sentences → [`speech`]
//! (espeak-ng word by word, [`envelope`] trimming and stress peaks, `corpus::resample` to 16 kHz) →
//! [`schedule`] (the rules) → [`track`], [`idle`] and [`secondary`] → [`animate`] (60 fps frames) →
//! files
//! ([`take`], [`rules`]); [`corpus`] runs takes in parallel and writes `corpus.json`.

pub mod animate;
pub mod corpus;
pub mod envelope;
pub mod espeak;
pub mod grammar;
pub mod idle;
pub mod lexicon;
pub mod phonemes;
pub mod poses;
pub mod rules;
pub mod schedule;
pub mod secondary;
pub mod skeleton;
pub mod speech;
pub mod style;
pub mod take;
pub mod track;

pub use corpus::{generate, plan_takes, Manifest, SynthOptions, MANIFEST};
pub use lexicon::{GestureKind, KEYWORDS};
pub use style::{Handedness, Style};
