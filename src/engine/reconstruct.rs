//! A take through the gesture VQ-VAE and back: its codes, and the frames the stream decoder
//! makes of them. It shows what decoding keeps of a take from its own codes; generated motion
//! plays database codes of training takes instead, which may decode better than a held-out
//! take's (the own-speaker VQ-VAE on BEAT: 2.1° on its training part, 7.1° held out).

use super::frames::FrameDecoder;
use crate::models::{VqvaeDecoder, VqvaeEncoder};
use crate::motion::{apply_features, features, mean_pose, resample, JointMap, Motion};
use crate::{Error, Result};

const FPS: f64 = 60.0;

/// The codes of a take and its motion decoded from them.
pub struct Reconstruction {
    pub codes: Vec<u32>,
    /// The take at 60 fps on its own skeleton, cut to a whole number of codes; joints outside
    /// the 15 canonical ones hold the take's mean pose.
    pub motion: Motion,
}

/// Encodes `motion` (any rate; resampled to 60 fps) and decodes its codes chunk by chunk with
/// `lookahead_codes` of look-ahead, as a stream of those codes would be decoded.
pub fn reconstruct(
    encoder: &VqvaeEncoder,
    decoder: &VqvaeDecoder,
    motion: &Motion,
    lookahead_codes: usize,
) -> Result<Reconstruction> {
    let down = encoder.params().downsample;
    let map = JointMap::resolve(&motion.skeleton);
    map.check(&motion.skeleton)?;
    let at60 = resample(motion, FPS);
    let mut frames = features(&at60, &map)?;
    frames.truncate(frames.len() / down * down);
    if frames.is_empty() {
        return Err(Error::invalid(format!(
            "a take of {} frames at 60 fps is shorter than one code ({down} frames)",
            at60.frames.len()
        )));
    }
    let standardizer = encoder.params().standardizer();
    standardizer.apply_all(&mut frames)?;
    let codes = encoder.encode(&frames)?;
    let mut stream = FrameDecoder::new(decoder.clone(), lookahead_codes);
    let mut decoded = stream.push(&codes)?;
    decoded.extend(stream.finish()?);
    standardizer.invert_all(&mut decoded)?;
    let base = mean_pose(&at60.frames)
        .ok_or_else(|| Error::invalid("a take without frames cannot be reconstructed"))?;
    let poses = apply_features(&at60.skeleton, &map, &decoded, &base)?;
    Ok(Reconstruction {
        codes,
        motion: Motion {
            skeleton: at60.skeleton,
            fps: FPS,
            frames: poses,
        },
    })
}
