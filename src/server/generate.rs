//! A whole utterance at once (gRPC `Generate`, `POST /v1/generate`): the offline engine on the
//! compute pool, with a stream's admission and limits.

use super::auth::Access;
use super::state::AppState;
use crate::corpus::{read_wav_bytes, Word};
use crate::engine::{self, OfflineConfig, Speech, StepRecord};
use crate::motion::bvh;
use crate::retarget::{OutputKind, Retargeter, TargetMotion};
use crate::stream::{format_frames, ControlsRequest, FrameFormat, JointInfo};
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
            let max_seconds = state.limits.max_stream_seconds;
            state
                .pool
                .run(move || -> Result<GenerateResult> {
                    let _permits = (permit, key_permit);
                    run(&served, rig, job, max_seconds)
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

fn run(
    served: &crate::stream::ServedDatabase,
    rig: Option<Arc<crate::retarget::Rig>>,
    job: GenerateJob,
    max_seconds: f64,
) -> Result<GenerateResult> {
    if rig.is_some() && job.frames == FrameFormat::Matrices {
        return Err(Error::invalid(
            "a target rig needs quaternion frames (or none): matrices are the database's 135 motion features",
        ));
    }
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
