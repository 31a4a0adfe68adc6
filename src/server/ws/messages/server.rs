//! What the server sends: `StreamResponse`'s events as JSON, from the gRPC messages.

use crate::server::proto as pb;
use crate::Error;
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct JointJson {
    pub name: String,
    pub parent: i32,
    pub offset: Vec<f64>,
    /// (w, x, y, z); only for a target rig's joints.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub rest_rotation: Vec<f64>,
}

impl From<pb::Joint> for JointJson {
    fn from(j: pb::Joint) -> JointJson {
        JointJson {
            name: j.name,
            parent: j.parent,
            offset: j.offset,
            rest_rotation: j.rest_rotation,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct HeaderJson {
    pub database: String,
    /// Only with a target rig.
    #[serde(skip_serializing_if = "String::is_empty")]
    pub target: String,
    pub fps: f64,
    pub code_frames: u32,
    pub step_codes: u32,
    pub joints: Vec<JointJson>,
    pub skeleton_bvh: String,
    pub match_lookahead_seconds: f64,
    pub frame_lookahead_seconds: f64,
    pub word_wait_seconds: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct CandidateJson {
    pub modality: String,
    pub code: u32,
    pub position: u32,
    pub pose_rank: u32,
    pub frequency_rank: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub audio_rank: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub audio_distance: Option<f32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub text_rank: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub text_distance: Option<f32>,
    pub score: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase_distance: Option<f32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_distance: Option<f32>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct TimingsJson {
    pub match_us: u64,
    pub text_us: u64,
    pub decode_us: u64,
    pub latency_us: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct StepJson {
    pub index: u64,
    pub first_frame: u64,
    pub codes: Vec<u32>,
    pub modality: String,
    pub context: String,
    pub candidates: Vec<CandidateJson>,
    pub frames_start: u64,
    pub frames: Vec<Vec<f32>>,
    /// Absent from `POST /v1/generate`'s steps.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timings: Option<TimingsJson>,
    pub words_late: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WarningJson {
    pub code: String,
    pub message: String,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct StreamEndJson {
    pub steps: u64,
    pub total_frames: u64,
    pub audio_seconds: f64,
    pub words: u64,
    pub late_steps: u64,
    pub dropped_words: u64,
    pub compute_p50_us: u64,
    pub compute_p99_us: u64,
    pub winners: BTreeMap<String, u64>,
    pub frames_start: u64,
    pub frames: Vec<Vec<f32>>,
}

/// `code` is the error kind's stable name (`invalid_input`, `not_found`, ...).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ErrorJson {
    pub code: String,
    pub message: String,
}

/// A server text frame: `{"type": "header" | "step" | "warning" | "end" | "error", ...}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum ServerMessage {
    Header(HeaderJson),
    Step(StepJson),
    Warning(WarningJson),
    End(StreamEndJson),
    Error(ErrorJson),
}

impl ServerMessage {
    pub fn error(e: &Error) -> ServerMessage {
        ServerMessage::Error(ErrorJson {
            code: crate::server::errors::kind_name(e.kind()).to_string(),
            message: e.to_string(),
        })
    }
}

fn frames(frames: Vec<pb::Frame>) -> Vec<Vec<f32>> {
    frames.into_iter().map(|f| f.values).collect()
}

impl From<pb::stream_response::Event> for ServerMessage {
    fn from(event: pb::stream_response::Event) -> ServerMessage {
        use pb::stream_response::Event;
        match event {
            Event::Header(h) => ServerMessage::Header(HeaderJson {
                database: h.database,
                target: h.target,
                fps: h.fps,
                code_frames: h.code_frames,
                step_codes: h.step_codes,
                joints: h.joints.into_iter().map(JointJson::from).collect(),
                skeleton_bvh: h.skeleton_bvh,
                match_lookahead_seconds: h.match_lookahead_seconds,
                frame_lookahead_seconds: h.frame_lookahead_seconds,
                word_wait_seconds: h.word_wait_seconds,
            }),
            Event::Step(s) => ServerMessage::Step(s.into()),
            Event::Warning(w) => ServerMessage::Warning(WarningJson {
                code: w.code,
                message: w.message,
            }),
            Event::End(e) => ServerMessage::End(StreamEndJson {
                steps: e.steps,
                total_frames: e.total_frames,
                audio_seconds: e.audio_seconds,
                words: e.words,
                late_steps: e.late_steps,
                dropped_words: e.dropped_words,
                compute_p50_us: e.compute_p50_us,
                compute_p99_us: e.compute_p99_us,
                winners: e.winners.into_iter().collect(),
                frames_start: e.frames_start,
                frames: frames(e.frames),
            }),
        }
    }
}

impl From<pb::GestureStep> for StepJson {
    fn from(s: pb::GestureStep) -> StepJson {
        StepJson {
            index: s.index,
            first_frame: s.first_frame,
            codes: s.codes,
            modality: s.modality,
            context: s.context,
            candidates: s
                .candidates
                .into_iter()
                .map(|c| CandidateJson {
                    modality: c.modality,
                    code: c.code,
                    position: c.position,
                    pose_rank: c.pose_rank,
                    frequency_rank: c.frequency_rank,
                    audio_rank: c.audio_rank,
                    audio_distance: c.audio_distance,
                    text_rank: c.text_rank,
                    text_distance: c.text_distance,
                    score: c.score,
                    phase_distance: c.phase_distance,
                    velocity_distance: c.velocity_distance,
                })
                .collect(),
            frames_start: s.frames_start,
            frames: frames(s.frames),
            timings: s.timings.map(|t| TimingsJson {
                match_us: t.match_us,
                text_us: t.text_us,
                decode_us: t.decode_us,
                latency_us: t.latency_us,
            }),
            words_late: s.words_late,
        }
    }
}
