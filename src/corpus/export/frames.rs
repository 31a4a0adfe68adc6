//! A take's motion as training frames: resampled to 60 fps, optionally mirrored, the 135-number
//! features (docs/FORMATS.md) and their rotational velocity.

use crate::motion::features::{features, rotational_velocity, Frame, FEATURE_FPS};
use crate::motion::mirror::mirror;
use crate::motion::resample::resample;
use crate::motion::standardize::Moments;
use crate::motion::{JointMap, Motion};
use crate::Result;

pub use crate::motion::features::FRAME_DIM;

/// The rate of the exported frames.
pub const FPS: f64 = FEATURE_FPS;

/// One take's frames: features (standardised once the corpus is fitted) and raw velocity.
pub struct TakeFrames {
    pub features: Vec<Frame>,
    pub velocity: Vec<Frame>,
}

impl TakeFrames {
    pub fn len(&self) -> usize {
        self.features.len()
    }
}

/// The unstandardised features and velocity of `motion` and, when `with_mirror`, of its mirror
/// image (both from one resampling to 60 fps).
pub fn take_frames(motion: &Motion, with_mirror: bool) -> Result<(TakeFrames, Option<TakeFrames>)> {
    let at_60 = resample(motion, FPS);
    let original = frames_of(&at_60)?;
    let mirrored = if with_mirror {
        Some(frames_of(&mirror(&at_60))?)
    } else {
        None
    };
    Ok((original, mirrored))
}

fn frames_of(motion: &Motion) -> Result<TakeFrames> {
    let map = JointMap::resolve(&motion.skeleton);
    map.check(&motion.skeleton)?;
    let features = features(motion, &map)?;
    let velocity = rotational_velocity(&features, FPS);
    Ok(TakeFrames { features, velocity })
}

/// Fits mean and clipped std over every take's features and standardises them in place.
/// Returns `(mean, std)`.
pub fn standardize(takes: &mut [&mut TakeFrames]) -> Result<(Vec<f32>, Vec<f32>)> {
    let mut moments = Moments::new();
    for take in takes.iter() {
        for frame in &take.features {
            moments.add(frame)?;
        }
    }
    let standardizer = moments.finish()?;
    for take in takes.iter_mut() {
        standardizer.apply_all(&mut take.features)?;
    }
    Ok((standardizer.mean, standardizer.std))
}

/// All takes' features and velocities, concatenated row-major.
pub fn concat(takes: impl Iterator<Item = TakeFrames>) -> (Vec<f32>, Vec<f32>) {
    let (mut frames, mut velocity) = (Vec::new(), Vec::new());
    for take in takes {
        frames.extend(take.features.iter().flatten());
        velocity.extend(take.velocity.iter().flatten());
    }
    (frames, velocity)
}
