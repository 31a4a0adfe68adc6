//! Skeletons and motion: BVH reading and writing, rotations, resampling, the canonical joints,
//! normalisation, mirroring and standardisation.

pub mod bvh;
pub mod canonical;
pub mod features;
pub mod kinematics;
pub mod mean;
pub mod mirror;
pub mod resample;
pub mod rotation;
pub mod skeleton;
pub mod standardize;

pub use canonical::{JointMap, Resolved, CANONICAL_JOINTS};
pub use features::{apply_features, features, rotational_velocity, Frame, FRAME_DIM};
pub use kinematics::{forward, GlobalPose};
pub use mean::mean_pose;
pub use mirror::{mirror, MirrorMap};
pub use resample::resample;
pub use rotation::{Axis, EulerOrder, Mat3, Quat};
pub use skeleton::{Channel, Joint, Skeleton};
pub use standardize::Standardizer;

/// One frame: per joint (in skeleton order) its local translation and local rotation.
/// A joint without position channels has its offset as translation.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    pub translations: Vec<[f64; 3]>,
    pub rotations: Vec<Quat>,
}

/// A take's motion on one skeleton at a fixed frame rate.
#[derive(Debug, Clone)]
pub struct Motion {
    pub skeleton: Skeleton,
    pub fps: f64,
    pub frames: Vec<Pose>,
}

impl Motion {
    pub fn duration(&self) -> f64 {
        self.frames.len() as f64 / self.fps
    }

    /// The rest pose: offsets as translations, identity rotations.
    pub fn rest_pose(skeleton: &Skeleton) -> Pose {
        Pose {
            translations: skeleton.joints.iter().map(|j| j.offset).collect(),
            rotations: vec![Quat::IDENTITY; skeleton.joints.len()],
        }
    }
}
