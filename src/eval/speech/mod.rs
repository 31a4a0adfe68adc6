//! The speech-dependent metrics of `qpgesture eval`.

pub mod onsets;
