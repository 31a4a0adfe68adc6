//! Continuous audio features for the paper's "audio by cosine" ablation
//! ([`AudioMetric::Cosine`](crate::matching::matcher::AudioMetric::Cosine)).
//!
//! The paper compared WavLM features by cosine distance; we have no WavLM, so the features are
//! a log-mel spectrogram computed here (a departure: docs/FORMATS.md "Audio features").
//!
//! - [`MelConfig`]: the front end. Frame `t` is the Hann-windowed power spectrum of 16 kHz samples
//!   `[t·hop, t·hop + n_fft)` (400 / 160: 25 ms every 10 ms, no centre padding), 24 triangular
//!   filters on the HTK mel scale from 0 to 8 kHz, `ln(max(energy, 1e-6))`. A frame depends only
//!   on its own samples, as the audio quantizer's tokens do.
//! - [`mel_frames`]: the frames of a whole signal; [`MelStream`]: the same frames chunk by chunk,
//!   bit for bit, for any chunking.
//! - [`AudioFeatureSpec`]: the per-position vector, the one definition the database build and the
//!   engine share. Read from a database's settings; [`AudioFeatureSpec::vector`] gives the stored
//!   row for the same audio and centre.
//!
//! The engine, per stream:
//! ```text
//! let spec = AudioFeatureSpec::from_settings(&db.header().settings)?; // once per database
//! let mut mel = MelStream::new(spec.mel())?;
//! let mut frames = Vec::new();              // every frame so far, `spec.bands()` numbers each
//! mel.push(chunk, &mut frames);             // for each audio chunk
//! if mel.frames() >= spec.frames_needed_until(centre) || ended {
//!     spec.vector(&frames, centre, &mut query)?; // `spec.dim()` numbers
//!     // StepInput { audio_features: Some(&query), .. }
//! }
//! ```
//! To keep a long stream's memory bounded, drop the frames before
//! [`AudioFeatureSpec::first_frame_needed`] of the next centre and call
//! [`AudioFeatureSpec::vector_in`] with the index of the first frame kept.
//!
//! `centre` is the step's code centre in seconds from the stream's start, `(f + 4) / 60` for its
//! first frame `f`, as [`sampling::code_centre`](crate::sampling::code_centre).

mod analyser;
mod config;
mod filterbank;
mod spec;
mod stream;

pub use analyser::mel_frames;
pub use config::{hz_to_mel, mel_to_hz, MelConfig, MAX_BANDS};
pub use spec::{AudioFeatureSettings, AudioFeatureSpec, MIN_STD};
pub use stream::MelStream;
