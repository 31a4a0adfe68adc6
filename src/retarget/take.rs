//! A whole motion on a target rig, and the files it is written as: BVH, glTF binary, and the
//! AMASS-style `.npz` of the `smplx` rig.

use super::gltf::{glb, RigAnimation};
use super::rig::{Rig, RigSkeleton};
use super::smplx::{amass_arrays, SmplxTake, SMPLX_JOINTS};
use super::solver::Retargeter;
use crate::motion::{bvh, JointMap, Motion, Pose, Quat};
use crate::{Error, Result};
use std::path::Path;
use std::sync::Arc;

/// A rig's rest pose as a one-frame BVH (its hierarchy depth-first, the hips with position
/// channels).
pub fn rest_bvh(rig: &Rig) -> String {
    let skeleton = &rig.skeleton;
    let order = skeleton.depth_first();
    let motion = Motion {
        skeleton: skeleton.bvh_skeleton(Some(rig.bones.hips)),
        fps: crate::motion::features::FEATURE_FPS,
        frames: vec![Pose {
            translations: order.iter().map(|&i| skeleton.joints[i].offset).collect(),
            rotations: order.iter().map(|&i| skeleton.joints[i].rest).collect(),
        }],
    };
    bvh::to_string(&motion)
}

/// What a file's extension asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    Bvh,
    Glb,
    Npz,
}

impl OutputKind {
    pub fn of(path: &Path) -> Result<OutputKind> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("bvh") => Ok(OutputKind::Bvh),
            Some("glb") => Ok(OutputKind::Glb),
            Some("npz") => Ok(OutputKind::Npz),
            _ => Err(Error::invalid(format!(
                "{}: the output must end in .bvh, .glb or .npz",
                path.display()
            ))),
        }
    }
}

/// Frames on a rig: per frame every joint's local rotation and the hips' local translation.
#[derive(Debug, Clone)]
pub struct TargetMotion {
    /// The rig's name, or `database`.
    pub target: String,
    pub skeleton: RigSkeleton,
    pub hips: usize,
    pub metres_per_unit: f64,
    pub fps: f64,
    pub rotations: Vec<Vec<Quat>>,
    pub hips_translations: Vec<[f64; 3]>,
    rig: Option<Arc<Rig>>,
}

impl TargetMotion {
    /// `motion` (on the database skeleton, canonical joints by `map`) on `rig`; `None` keeps
    /// the database's skeleton (taken to be in centimetres, as BEAT's and ZEGGS's are).
    pub fn new(motion: &Motion, map: &JointMap, rig: Option<Arc<Rig>>) -> Result<TargetMotion> {
        let Some(rig) = rig else {
            let hips = motion
                .skeleton
                .joints
                .iter()
                .position(|j| j.parent.is_none())
                .unwrap_or(0);
            return Ok(TargetMotion {
                target: super::DATABASE_TARGET.to_string(),
                skeleton: RigSkeleton::from_skeleton(&motion.skeleton),
                hips,
                metres_per_unit: 0.01,
                fps: motion.fps,
                rotations: motion.frames.iter().map(|p| p.rotations.clone()).collect(),
                hips_translations: motion.frames.iter().map(|p| p.translations[hips]).collect(),
                rig: None,
            });
        };
        let mut retargeter = Retargeter::new(&motion.skeleton, map, rig.clone())?;
        let n = rig.skeleton.joints.len();
        let mut rotations = Vec::with_capacity(motion.frames.len());
        let mut hips_translations = Vec::with_capacity(motion.frames.len());
        for pose in &motion.frames {
            let mut out = vec![Quat::IDENTITY; n];
            hips_translations.push(retargeter.retarget(pose, &mut out)?);
            rotations.push(out);
        }
        Ok(TargetMotion {
            target: rig.name.clone(),
            skeleton: rig.skeleton.clone(),
            hips: rig.bones.hips,
            metres_per_unit: rig.metres_per_unit,
            fps: motion.fps,
            rotations,
            hips_translations,
            rig: Some(rig),
        })
    }

    /// The motion as a BVH motion on the rig's hierarchy in depth-first order (the hips with
    /// position channels), local rotations as they are (rest rotations included).
    pub fn to_bvh_motion(&self) -> Motion {
        let order = self.skeleton.depth_first();
        let skeleton = self.skeleton.bvh_skeleton(Some(self.hips));
        let frames = self
            .rotations
            .iter()
            .zip(&self.hips_translations)
            .map(|(rotations, hips)| Pose {
                translations: order
                    .iter()
                    .map(|&i| {
                        if i == self.hips {
                            *hips
                        } else {
                            self.skeleton.joints[i].offset
                        }
                    })
                    .collect(),
                rotations: order.iter().map(|&i| rotations[i]).collect(),
            })
            .collect();
        Motion {
            skeleton,
            fps: self.fps,
            frames,
        }
    }

    pub fn to_glb(&self) -> Result<Vec<u8>> {
        glb(&RigAnimation {
            skeleton: &self.skeleton,
            hips: self.hips,
            rotations: &self.rotations,
            hips_translations: &self.hips_translations,
            fps: self.fps,
            metres_per_unit: self.metres_per_unit,
        })
    }

    /// The AMASS-style `.npz`; only for the `smplx` rig.
    pub fn to_npz(&self) -> Result<Vec<u8>> {
        let rig = self
            .rig
            .as_ref()
            .filter(|r| r.name == "smplx" && r.skeleton.joints.len() == SMPLX_JOINTS)
            .ok_or_else(|| {
                Error::invalid(format!(
                    "an .npz holds SMPL-X poses: use the smplx target (this is {})",
                    self.target
                ))
            })?;
        let take = SmplxTake {
            rotations: &self.rotations,
            pelvis: &self.hips_translations,
            fps: self.fps,
        };
        amass_arrays(&take, rig)?.to_bytes()
    }

    /// Writes the file `path`'s extension names.
    pub fn write(&self, path: &Path) -> Result<OutputKind> {
        let kind = OutputKind::of(path)?;
        let bytes = match kind {
            OutputKind::Bvh => bvh::to_string(&self.to_bvh_motion()).into_bytes(),
            OutputKind::Glb => self.to_glb()?,
            OutputKind::Npz => self.to_npz()?,
        };
        std::fs::write(path, bytes).map_err(|e| Error::io(path, e))?;
        Ok(kind)
    }
}
