//! A whole utterance at once (gRPC `Generate`, `POST /v1/generate`): the offline engine on the
//! compute pool, with a stream's admission and limits.

use super::state::AppState;
use crate::corpus::{read_wav_bytes, Word};
use crate::engine::{self, OfflineConfig, Speech, StepRecord};
use crate::motion::bvh;
use crate::stream::{format_frames, ControlsRequest, FrameFormat};
use crate::{Error, ErrorKind, Result};
use std::path::Path;
use std::sync::Arc;

#[derive(Debug, Clone, Default)]
pub struct GenerateJob {
    pub database: String,
    pub wav: Vec<u8>,
    pub words: Vec<Word>,
    pub seed: u64,
    pub controls: ControlsRequest,
    pub frames: FrameFormat,
    pub bvh: bool,
}

#[derive(Debug, Clone)]
pub struct GenerateResult {
    pub database: String,
    pub steps: Vec<StepRecord>,
    /// In the job's format, one per frame of the audio (empty for [`FrameFormat::None`]).
    pub frames: Vec<Vec<f32>>,
    pub total_frames: u64,
    pub fps: f64,
    pub bvh: Option<String>,
}

pub async fn generate(
    state: &Arc<AppState>,
    job: GenerateJob,
    transport: &str,
) -> Result<GenerateResult> {
    let permit = state.admit(transport)?;
    let served = state.database(&job.database)?;
    let max_seconds = state.limits.max_stream_seconds;
    let result = state
        .pool
        .run(move || -> Result<GenerateResult> {
            let _permit = permit;
            let (samples, info) =
                read_wav_bytes(Path::new("request body"), &job.wav).map_err(body_error)?;
            if info.duration() > max_seconds {
                return Err(Error::invalid(format!(
                    "{:.1} s of audio: at most {max_seconds} s",
                    info.duration()
                )));
            }
            let db = served.database();
            let controls = job.controls.to_controls(job.seed, &db.header().joints)?;
            let speech = Speech {
                samples,
                seconds: info.duration(),
                words: job.words,
            };
            let config = OfflineConfig {
                controls,
                ..OfflineConfig::default()
            };
            let generation = engine::generate(db, &served.models, &speech, &config)?;
            let bvh = if job.bvh {
                Some(bvh::to_string(&engine::motion_of(db, &generation.frames)?))
            } else {
                None
            };
            Ok(GenerateResult {
                database: served.name.clone(),
                total_frames: generation.frames.len() as u64,
                frames: format_frames(&served, job.frames, &generation.frames)?,
                steps: generation.steps,
                fps: db.header().fps,
                bvh,
            })
        })
        .await?;
    if let Err(e) = &result {
        state.metrics.error(e.kind());
    }
    result
}

/// An in-memory WAV fails to read with an I/O error only when it is cut short: the caller's
/// error, not the server's.
fn body_error(e: Error) -> Error {
    if e.kind() == ErrorKind::Io {
        Error::invalid(format!("{e} (a truncated WAV)"))
    } else {
        e
    }
}
