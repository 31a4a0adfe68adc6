//! Decoded frames in the format a client asked for.

use super::served::ServedDatabase;
use super::session::FrameFormat;
use crate::engine::destandardize;
use crate::models::Frame;
use crate::motion::{apply_features, Quat};
use crate::retarget::Retargeter;
use crate::Result;

/// Standardised decoder frames as `format` wants them: nothing, the 135 motion features, or
/// per joint its local rotation (w, x, y, z): of the database skeleton, or of the target rig
/// when `target` retargets them.
pub fn format_frames(
    served: &ServedDatabase,
    format: FrameFormat,
    target: Option<&mut Retargeter>,
    frames: &[Frame],
) -> Result<Vec<Vec<f32>>> {
    if frames.is_empty() || format == FrameFormat::None {
        return Ok(Vec::new());
    }
    let features = destandardize(served.database(), frames)?;
    match format {
        FrameFormat::None => Ok(Vec::new()),
        FrameFormat::Matrices => Ok(features.iter().map(|f| f.to_vec()).collect()),
        FrameFormat::Quaternions => {
            let poses = apply_features(&served.skeleton, &served.map, &features, &served.base)?;
            let Some(target) = target else {
                return Ok(poses.iter().map(|p| quaternions(&p.rotations)).collect());
            };
            let mut rotations = vec![Quat::IDENTITY; target.rig().skeleton.joints.len()];
            poses
                .iter()
                .map(|p| {
                    target.retarget(p, &mut rotations)?;
                    Ok(quaternions(&rotations))
                })
                .collect()
        }
    }
}

fn quaternions(rotations: &[Quat]) -> Vec<f32> {
    rotations
        .iter()
        .flat_map(|q| [q.w as f32, q.x as f32, q.y as f32, q.z as f32])
        .collect()
}
