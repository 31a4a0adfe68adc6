//! Per code: its signature, pose order, frequency and joint heights.

use crate::models::VqvaeDecoder;
use crate::motion::{apply_features, Frame, JointMap, Pose, Quat, Skeleton, Standardizer};
use crate::{Error, Result};

/// The signature of each code: the mean of the decoder's output frames for a run of `run`
/// copies of the code, in standardised space (C × 135).
pub fn signatures(decoder: &VqvaeDecoder, codes: usize, run: usize) -> Result<Vec<f32>> {
    let mut out = Vec::with_capacity(codes * crate::motion::FRAME_DIM);
    for c in 0..codes {
        let code = u32::try_from(c).map_err(|_| Error::Internal("code beyond u32".into()))?;
        let frames = decoder.decode(&vec![code; run.max(1)])?;
        let n = frames.len().max(1) as f64;
        let mut sum = [0f64; crate::motion::FRAME_DIM];
        for f in &frames {
            for (s, &x) in sum.iter_mut().zip(f) {
                *s += f64::from(x);
            }
        }
        out.extend(sum.iter().map(|s| (s / n) as f32));
    }
    Ok(out)
}

/// Per code the share of positions holding it.
pub fn frequency(codes: &[u32], codebook: usize) -> Vec<f32> {
    let mut count = vec![0u64; codebook];
    for &c in codes {
        if let Some(n) = count.get_mut(c as usize) {
            *n += 1;
        }
    }
    let total = codes.len().max(1) as f64;
    count.iter().map(|&n| (n as f64 / total) as f32).collect()
}

/// Per code the global height (Y) of each of the 15 canonical joints in its signature pose:
/// the signature de-standardised, written over the corpus mean pose, forward kinematics. A
/// canonical joint the skeleton lacks gets NaN (no height constraint on it can hold).
pub fn joint_heights(
    signatures: &[f32],
    standardizer: &Standardizer,
    skeleton: &Skeleton,
    map: &JointMap,
    base: &Pose,
) -> Result<Vec<f32>> {
    let mut frames: Vec<Frame> = signatures
        .chunks_exact(crate::motion::FRAME_DIM)
        .map(|s| {
            let mut f = [0f32; crate::motion::FRAME_DIM];
            f.copy_from_slice(s);
            f
        })
        .collect();
    standardizer.invert_all(&mut frames)?;
    let poses = apply_features(skeleton, map, &frames, base)?;
    let mut out = Vec::with_capacity(poses.len() * 15);
    for pose in &poses {
        let heights = global_heights(skeleton, pose);
        for slot in 0..15 {
            out.push(map.index(slot).map_or(f32::NAN, |j| heights[j] as f32));
        }
    }
    Ok(out)
}

/// Global Y of every joint (joints come after their parents).
fn global_heights(skeleton: &Skeleton, pose: &Pose) -> Vec<f64> {
    let n = skeleton.joints.len();
    let mut rot: Vec<Quat> = Vec::with_capacity(n);
    let mut pos: Vec<[f64; 3]> = Vec::with_capacity(n);
    for (j, joint) in skeleton.joints.iter().enumerate() {
        let local_t = pose.translations.get(j).copied().unwrap_or(joint.offset);
        let local_r = pose.rotations.get(j).copied().unwrap_or(Quat::IDENTITY);
        match joint.parent.filter(|&p| p < j) {
            Some(p) => {
                let o = rot[p].rotate(local_t);
                pos.push([pos[p][0] + o[0], pos[p][1] + o[1], pos[p][2] + o[2]]);
                rot.push(rot[p] * local_r);
            }
            None => {
                pos.push(local_t);
                rot.push(local_r);
            }
        }
    }
    pos.iter().map(|p| p[1]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frequency_is_the_share_of_positions() {
        assert_eq!(frequency(&[0, 1, 1, 3], 4), [0.25, 0.5, 0.0, 0.25]);
    }

    #[test]
    fn heights_follow_the_chain() {
        let sk = crate::corpus::synth::skeleton::skeleton();
        let rest = crate::motion::Motion::rest_pose(&sk);
        let h = global_heights(&sk, &rest);
        // At rest a child's height is its parent's plus its offset's Y.
        for (j, joint) in sk.joints.iter().enumerate() {
            if let Some(p) = joint.parent {
                assert!((h[j] - h[p] - joint.offset[1]).abs() < 1e-9);
            }
        }
    }
}
