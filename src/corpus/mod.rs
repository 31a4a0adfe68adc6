//! Corpora of recorded takes: discovery, transcripts, audio, checking and training-tensor
//! export.

pub mod audio;
pub mod check;
pub mod discover;
pub mod export;
pub mod problem;
pub mod resample;
pub mod synth;
pub mod usable;
pub mod words;

pub use audio::{read_wav, read_wav_bytes, wav_bytes_info, WavInfo, SAMPLE_RATE};
pub use discover::{discover, Discovery, TakeFiles};
pub use problem::{Problem, Severity};
pub use words::{read_words, Word};
