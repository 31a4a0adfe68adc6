//! A whole utterance at once (gRPC `Generate`, `POST /v1/generate`): the offline engine on the
//! compute pool, with a stream's admission and limits.

use super::auth::Access;
use super::state::AppState;
use crate::corpus::{read_wav_bytes, wav_bytes_info, Word};
use crate::engine::{self, OfflineConfig, Speech, StepRecord};
use crate::motion::bvh;
use crate::retarget::{OutputKind, Retargeter, TargetMotion};
use crate::stream::limits::check_words;
use crate::stream::{format_frames, ControlsRequest, FrameFormat, InputLimits, JointInfo};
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
    /// The motion as a file too: BVH, GLB or (for `smplx`) NPZ.
    pub file: Option<OutputKind>,
    /// The target rig; empty for the database's skeleton.
    pub target: String,
}

#[derive(Debug, Clone)]
pub struct GenerateResult {
    pub database: String,
    pub steps: Vec<StepRecord>,
    /// In the job's format, one per frame of the audio (empty for [`FrameFormat::None`]).
    pub frames: Vec<Vec<f32>>,
    pub total_frames: u64,
    pub fps: f64,
    pub file: Option<Vec<u8>>,
    /// The target rig's name and skeleton; empty without a target.
    pub target: String,
    pub joints: Vec<JointInfo>,
}

/// Runs `job` for a caller with `access`: its key must allow the database and have a stream
/// free, as the server must.
pub async fn generate(
    state: &Arc<AppState>,
    access: &Access,
    job: GenerateJob,
    transport: &str,
) -> Result<GenerateResult> {
    let admitted = access
        .check_database(&job.database, &state.default_database)
        .and_then(|()| Ok((access.admit()?, state.admit(transport)?)));
    let (key_permit, permit) = match admitted {
        Ok(p) => p,
        Err(e) => {
            state.metrics.error(e.kind());
            return Err(e);
        }
    };
    let result = match (state.database(&job.database), state.rigs.get(&job.target)) {
        (Ok(served), Ok(rig)) => {
            let bounds = AudioBounds {
                max_seconds: state.limits.max_stream_seconds,
                input: state.limits.input,
            };
            state
                .pool
                .run(move || -> Result<GenerateResult> {
                    let _permits = (permit, key_permit);
                    run(&served, rig, job, bounds)
                })
                .await?
        }
        (Err(e), _) | (_, Err(e)) => Err(e),
    };
    if let Err(e) = &result {
        state.metrics.error(e.kind());
    }
    result
}

/// What a request's audio and words are checked against.
#[derive(Debug, Clone, Copy)]
struct AudioBounds {
    max_seconds: f64,
    input: InputLimits,
}

/// Refuses, from the WAV header alone and before any sample is resampled, a rate below the
/// minimum and more audio than a stream may have; then reads the audio at 16 kHz.
fn read_audio(wav: &[u8], bounds: AudioBounds) -> Result<(Vec<f32>, f64)> {
    let name = Path::new("request body");
    let declared = wav_bytes_info(name, wav).map_err(body_error)?;
    bounds
        .input
        .check_sample_rate(declared.sample_rate, crate::stream::MAX_SAMPLE_RATE)
        .map_err(|e| e.context("the WAV"))?;
    let max = bounds.max_seconds;
    if declared.duration() > max {
        return Err(Error::invalid(format!(
            "{:.1} s of audio: at most {max} s",
            declared.duration()
        )));
    }
    let (samples, info) = read_wav_bytes(name, wav).map_err(body_error)?;
    Ok((samples, info.duration()))
}

fn run(
    served: &crate::stream::ServedDatabase,
    rig: Option<Arc<crate::retarget::Rig>>,
    job: GenerateJob,
    bounds: AudioBounds,
) -> Result<GenerateResult> {
    if rig.is_some() && job.frames == FrameFormat::Matrices {
        return Err(Error::invalid(
            "a target rig needs quaternion frames (or none): matrices are the database's 135 motion features",
        ));
    }
    check_words(&job.words, bounds.input, served.plan.text_radius())?;
    let (samples, seconds) = read_audio(&job.wav, bounds)?;
    let db = served.database();
    let controls = job.controls.to_controls(job.seed, &db.header().joints)?;
    let speech = Speech {
        samples,
        seconds,
        words: job.words,
    };
    let config = OfflineConfig {
        controls,
        ..OfflineConfig::default()
    };
    let generation = engine::generate(db, &served.models, &speech, &config)?;
    let file = match (job.file, &rig) {
        (None, _) => None,
        // Without a target, the BVH exactly as before.
        (Some(OutputKind::Bvh), None) => {
            Some(bvh::to_string(&engine::motion_of(db, &generation.frames)?).into_bytes())
        }
        (Some(kind), _) => {
            let motion = engine::motion_of(db, &generation.frames)?;
            let take = TargetMotion::new(&motion, &served.map, rig.clone())?;
            Some(match kind {
                OutputKind::Bvh => bvh::to_string(&take.to_bvh_motion()).into_bytes(),
                OutputKind::Glb => take.to_glb()?,
                OutputKind::Npz => take.to_npz()?,
            })
        }
    };
    let mut retarget = match &rig {
        Some(r) => Some(Retargeter::new(&served.skeleton, &served.map, r.clone())?),
        None => None,
    };
    let joints = rig.as_deref().map_or_else(Vec::new, JointInfo::of_rig);
    Ok(GenerateResult {
        database: served.name.clone(),
        total_frames: generation.frames.len() as u64,
        frames: format_frames(served, job.frames, retarget.as_mut(), &generation.frames)?,
        steps: generation.steps,
        fps: db.header().fps,
        file,
        target: rig.map_or_else(String::new, |r| r.name.clone()),
        joints,
    })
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
