//! The gRPC messages to and from the core's types.

use super::driver::{Inbound, Outbound};
use super::proto as pb;
use crate::corpus::Word;
use crate::engine::StepRecord;
use crate::matching::matcher::{Candidate, StepChoice};
use crate::stream::{
    ControlsRequest, Encoding, FrameFormat, HeightRequest, JointInfo, SessionEnd, StepOutput,
    StreamHeader, StreamRequest,
};
use crate::{Error, Result};

pub fn inbound(request: pb::StreamRequest) -> Result<Inbound> {
    use pb::stream_request::Event;
    match request.event {
        Some(Event::Config(c)) => Ok(Inbound::Config(Box::new(stream_request(c)?))),
        Some(Event::Audio(a)) => Ok(Inbound::Audio(a.data)),
        Some(Event::Word(w)) => Ok(Inbound::Word(word(w))),
        Some(Event::End(_)) => Ok(Inbound::End),
        None => Err(Error::invalid("a StreamRequest without an event")),
    }
}

pub fn word(w: pb::WordEvent) -> Word {
    Word {
        text: w.text,
        start: w.start,
        end: w.end,
    }
}

pub fn encoding(value: i32) -> Result<Option<Encoding>> {
    match pb::AudioEncoding::try_from(value) {
        Ok(pb::AudioEncoding::PcmS16le) => Ok(Some(Encoding::PcmS16le)),
        Ok(pb::AudioEncoding::PcmF32le) => Ok(Some(Encoding::PcmF32le)),
        Ok(pb::AudioEncoding::Unspecified) => Ok(None),
        Err(_) => Err(Error::invalid(format!("unknown audio encoding {value}"))),
    }
}

pub fn frame_format(value: i32) -> Result<FrameFormat> {
    match pb::FrameFormat::try_from(value) {
        Ok(pb::FrameFormat::None) => Ok(FrameFormat::None),
        Ok(pb::FrameFormat::Quaternions) => Ok(FrameFormat::Quaternions),
        Ok(pb::FrameFormat::Matrices) => Ok(FrameFormat::Matrices),
        Err(_) => Err(Error::invalid(format!("unknown frame format {value}"))),
    }
}

pub fn controls(c: Option<pb::Controls>) -> ControlsRequest {
    let c = c.unwrap_or_default();
    let a = c.ablation.unwrap_or_default();
    ControlsRequest {
        allowed: c.allowed_codes,
        forbidden: c.forbidden_codes,
        heights: c
            .heights
            .into_iter()
            .map(|h| HeightRequest {
                joint: h.joint,
                height: h.height,
                above: h.above,
            })
            .collect(),
        pose_weight: c.pose_weight,
        audio_weight: c.audio_weight,
        text_weight: c.text_weight,
        frequency_weight: c.frequency_weight,
        candidate_rank: c.candidate_rank,
        first_code_most_frequent: c.first_code_most_frequent,
        no_audio: a.no_audio,
        no_text: a.no_text,
        no_phase: a.no_phase,
        audio_cosine: a.audio_cosine,
        mismatched: a.mismatched,
    }
}

pub fn stream_request(c: pb::StreamConfig) -> Result<StreamRequest> {
    let latency = c.latency.unwrap_or_default();
    Ok(StreamRequest {
        database: c.database,
        sample_rate: c.sample_rate,
        encoding: encoding(c.encoding)?,
        channels: c.channels,
        frames: frame_format(c.frame_format)?,
        seed: c.seed,
        controls: controls(c.controls),
        word_wait_ms: latency.word_wait_ms,
        lookahead_codes: latency.lookahead_codes,
        without_words: c.without_words,
        target: c.target,
    })
}

pub fn outbound(o: Outbound) -> pb::StreamResponse {
    use pb::stream_response::Event;
    let event = match o {
        Outbound::Header(h) => Event::Header(header(&h)),
        Outbound::Step(s) => Event::Step(step(&s)),
        Outbound::Warning { code, message } => Event::Warning(pb::StreamWarning {
            code: code.to_string(),
            message,
        }),
        Outbound::End(e) => Event::End(end(&e)),
    };
    pb::StreamResponse { event: Some(event) }
}

pub fn header(h: &StreamHeader) -> pb::StreamHeader {
    pb::StreamHeader {
        database: h.database.clone(),
        fps: h.fps,
        code_frames: h.code_frames as u32,
        step_codes: h.step_codes as u32,
        target: h.target.clone(),
        joints: h.joints.iter().map(joint).collect(),
        skeleton_bvh: h.skeleton_bvh.clone(),
        match_lookahead_seconds: h.match_lookahead_seconds,
        frame_lookahead_seconds: h.frame_lookahead_seconds,
        word_wait_seconds: h.word_wait_seconds,
    }
}

/// A joint; the rest rotation is left out (empty) for the database skeleton.
pub fn joint(j: &JointInfo) -> pb::Joint {
    pb::Joint {
        name: j.name.clone(),
        parent: j.parent.map_or(-1, |p| p as i32),
        offset: j.offset.to_vec(),
        rest_rotation: j.rest_rotation.map_or_else(Vec::new, |r| r.to_vec()),
    }
}

fn candidate(c: &Candidate) -> pb::Candidate {
    pb::Candidate {
        modality: c.modality.as_str().to_string(),
        code: c.code,
        position: c.position,
        pose_rank: c.pose_rank,
        frequency_rank: c.frequency_rank,
        audio_rank: c.audio.map(|a| a.rank),
        audio_distance: c.audio.map(|a| a.distance),
        text_rank: c.text.map(|t| t.rank),
        text_distance: c.text.map(|t| t.distance),
        score: c.score,
        phase_distance: c.phase_distance,
        velocity_distance: c.velocity_distance,
    }
}

pub fn candidates(choice: &StepChoice) -> Vec<pb::Candidate> {
    std::iter::once(&choice.first)
        .chain(choice.second.as_ref())
        .map(candidate)
        .collect()
}

pub fn frames(frames: &[Vec<f32>]) -> Vec<pb::Frame> {
    frames
        .iter()
        .map(|f| pb::Frame { values: f.clone() })
        .collect()
}

/// A step as a message, its frames given separately (a stream's become final later).
pub fn step_record(r: &StepRecord) -> pb::GestureStep {
    pb::GestureStep {
        index: r.planned.index,
        first_frame: r.planned.first_frame,
        codes: r.choice.codes.to_vec(),
        modality: r.choice.winner.as_str().to_string(),
        context: r.planned.context.clone().unwrap_or_default(),
        candidates: candidates(&r.choice),
        frames_start: r.planned.first_frame,
        frames: Vec::new(),
        timings: None,
        words_late: false,
    }
}

pub fn step(s: &StepOutput) -> pb::GestureStep {
    let t = s.timings;
    pb::GestureStep {
        frames_start: s.frames_start,
        frames: frames(&s.frames),
        timings: Some(pb::StepTimings {
            match_us: t.match_us,
            text_us: t.text_us,
            decode_us: t.decode_us,
            latency_us: t.latency_us,
        }),
        words_late: s.words_late,
        ..step_record(&s.record)
    }
}

pub fn end(e: &SessionEnd) -> pb::StreamEnd {
    let s = &e.stats;
    pb::StreamEnd {
        steps: s.steps,
        total_frames: s.frames,
        audio_seconds: s.audio_seconds,
        words: s.words,
        late_steps: s.late_steps,
        dropped_words: s.dropped_words,
        compute_p50_us: s.compute_p50_us,
        compute_p99_us: s.compute_p99_us,
        winners: s.winners.iter().map(|(k, v)| (k.clone(), *v)).collect(),
        frames_start: e.frames_start,
        frames: frames(&e.frames),
    }
}

/// Every served database as `ListDatabases` (and `/v1/info`) describe it.
pub fn database_infos(state: &super::state::AppState) -> Vec<pb::DatabaseInfo> {
    state
        .databases
        .values()
        .map(|d| {
            let h = d.database().header();
            pb::DatabaseInfo {
                name: d.name.clone(),
                is_default: d.name == state.default_database,
                positions: h.counts.positions as u64,
                seconds: h.counts.frames as f64 / h.fps,
                codebook_size: h.counts.codebook_size as u32,
                sentences: h.counts.sentences as u64,
                audio_features: h.settings.audio_features.is_some(),
                file_bytes: d.database().file_size() as u64,
            }
        })
        .collect()
}

/// The steps of a whole-utterance generation, each with its own 32 frames.
pub fn generated_steps(result: &super::generate::GenerateResult) -> Vec<pb::GestureStep> {
    let per_step = crate::matching::matcher::STEP_FRAMES;
    let n = result.frames.len();
    result
        .steps
        .iter()
        .map(|s| {
            let mut m = step_record(s);
            let a = (s.planned.first_frame as usize).min(n);
            let b = (a + per_step).min(n);
            m.frames = frames(&result.frames[a..b]);
            m
        })
        .collect()
}
