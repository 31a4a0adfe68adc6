//! What a stream's first message tells the client.

use super::session::Session;
use crate::matching::matcher::{CODE_FRAMES, STEP_CODES};

#[derive(Debug, Clone, PartialEq)]
pub struct JointInfo {
    pub name: String,
    /// `None` for the root.
    pub parent: Option<usize>,
    pub offset: [f64; 3],
}

#[derive(Debug, Clone, PartialEq)]
pub struct StreamHeader {
    pub database: String,
    pub fps: f64,
    pub code_frames: usize,
    pub step_codes: usize,
    pub joints: Vec<JointInfo>,
    pub skeleton_bvh: String,
    /// Audio past a step's first code centre that its match needs, in seconds.
    pub match_lookahead_seconds: f64,
    /// What the frame decoder's look-ahead adds, in seconds.
    pub frame_lookahead_seconds: f64,
    pub word_wait_seconds: f64,
}

impl Session {
    pub fn header(&self) -> StreamHeader {
        let served = self.served();
        let db = served.database().header();
        let fps = db.fps;
        StreamHeader {
            database: served.name.clone(),
            fps,
            code_frames: CODE_FRAMES,
            step_codes: STEP_CODES,
            joints: served
                .skeleton
                .joints
                .iter()
                .map(|j| JointInfo {
                    name: j.name.clone(),
                    parent: j.parent,
                    offset: j.offset,
                })
                .collect(),
            skeleton_bvh: db.skeleton_bvh.clone(),
            match_lookahead_seconds: served.plan.lookahead_seconds(),
            frame_lookahead_seconds: (self.settings().lookahead_codes * CODE_FRAMES) as f64 / fps,
            word_wait_seconds: self.settings().word_wait.as_secs_f64(),
        }
    }
}
