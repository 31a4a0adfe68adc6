//! Generated frames to a BVH motion on the database's skeleton.

use crate::database::Database;
use crate::models::Frame;
use crate::motion::{apply_features, JointMap, Motion};
use crate::{Error, Result};

/// Undoes the database's standardisation (the VQ-VAE's mean and std).
pub fn destandardize(db: &Database, frames: &[Frame]) -> Result<Vec<Frame>> {
    let h = db.header();
    let (mean, std) = (&h.mean, &h.std);
    if mean.len() != crate::motion::FRAME_DIM || std.len() != crate::motion::FRAME_DIM {
        return Err(Error::mismatch(
            db.path().display().to_string(),
            "the header's mean/std are not one frame long",
        ));
    }
    Ok(frames
        .iter()
        .map(|f| std::array::from_fn(|i| f[i] * std[i] + mean[i]))
        .collect())
}

/// The motion of standardised `frames` at 60 fps: the database's base pose with the 15
/// canonical joints set from the frames.
pub fn motion_of(db: &Database, frames: &[Frame]) -> Result<Motion> {
    let (skeleton, base) = db.skeleton()?;
    let map = JointMap::resolve(&skeleton);
    let features = destandardize(db, frames)?;
    let poses = apply_features(&skeleton, &map, &features, &base)?;
    Ok(Motion {
        skeleton,
        fps: db.header().fps,
        frames: poses,
    })
}
