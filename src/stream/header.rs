//! What a stream's first message tells the client.

use super::session::Session;
use crate::matching::matcher::{CODE_FRAMES, STEP_CODES};

#[derive(Debug, Clone, PartialEq)]
pub struct JointInfo {
    pub name: String,
    /// `None` for the root.
    pub parent: Option<usize>,
    pub offset: [f64; 3],
    /// The local rotation at rest (w, x, y, z) of a target rig's joint; `None` for the
    /// database skeleton, whose rest rotations are the identity.
    pub rest_rotation: Option<[f64; 4]>,
}

impl JointInfo {
    /// A target rig's joints, in its frames' order, with their rest rotations.
    pub fn of_rig(rig: &crate::retarget::Rig) -> Vec<JointInfo> {
        rig.skeleton
            .joints
            .iter()
            .map(|j| JointInfo {
                name: j.name.clone(),
                parent: j.parent,
                offset: j.offset,
                rest_rotation: Some([j.rest.w, j.rest.x, j.rest.y, j.rest.z]),
            })
            .collect()
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct StreamHeader {
    pub database: String,
    /// The target rig's name; empty for the database's own skeleton.
    pub target: String,
    pub fps: f64,
    pub code_frames: usize,
    pub step_codes: usize,
    /// The skeleton the frames are on, in the frames' joint order.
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
        let (target, joints, skeleton_bvh) = match self.settings().target.as_deref() {
            None => (
                String::new(),
                served
                    .skeleton
                    .joints
                    .iter()
                    .map(|j| JointInfo {
                        name: j.name.clone(),
                        parent: j.parent,
                        offset: j.offset,
                        rest_rotation: None,
                    })
                    .collect(),
                db.skeleton_bvh.clone(),
            ),
            Some(rig) => (
                rig.name.clone(),
                JointInfo::of_rig(rig),
                crate::retarget::take::rest_bvh(rig),
            ),
        };
        StreamHeader {
            database: served.name.clone(),
            target,
            fps,
            code_frames: CODE_FRAMES,
            step_codes: STEP_CODES,
            joints,
            skeleton_bvh,
            match_lookahead_seconds: served.plan.lookahead_seconds(),
            frame_lookahead_seconds: (self.settings().lookahead_codes * CODE_FRAMES) as f64 / fps,
            word_wait_seconds: self.settings().word_wait.as_secs_f64(),
        }
    }
}
