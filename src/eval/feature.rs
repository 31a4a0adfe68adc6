//! FGD in feature space: the Fréchet distance ([`super::frechet`]) between Gaussians fitted to
//! motion-encoder latents of natural and generated windows.
//!
//! Each take's eval positions at the encoder's `fps` are cut into windows of `window` frames
//! starting every `stride` frames (from frame 0, whole windows only), fed to the encoder in
//! batches, and every window's latent is one sample. A take shorter than one window gives no
//! sample and a note; when a side has fewer than two samples the metric is skipped.

use super::frechet::{compare, FrechetReport};
use super::positions::EvalMotion;
use crate::models::MotionEncoder;
use crate::Result;
use serde::Serialize;

/// Windows per encoder run.
const BATCH: usize = 64;

/// The encoder's settings, as the report states them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FeatureParams {
    pub encoder: String,
    pub window: usize,
    pub fps: u32,
    pub stride: usize,
    pub latent_dim: usize,
}

/// FGD in feature space, or why it was not computed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FeatureFgd {
    /// `computed` or `skipped`.
    pub status: String,
    pub distance: Option<f64>,
    pub reason: Option<String>,
    pub params: Option<FeatureParams>,
    pub natural_windows: usize,
    pub generated_windows: usize,
}

impl FeatureFgd {
    pub fn skipped(reason: impl Into<String>, params: Option<FeatureParams>) -> FeatureFgd {
        FeatureFgd {
            status: "skipped".into(),
            distance: None,
            reason: Some(reason.into()),
            params,
            natural_windows: 0,
            generated_windows: 0,
        }
    }
}

/// The windows of one take (frame-major, joint-major x, y, z), as f32.
pub fn windows(motion: &EvalMotion, window: usize, stride: usize) -> Vec<Vec<f32>> {
    let n = motion.len();
    if window == 0 || stride == 0 || n < window {
        return Vec::new();
    }
    (0..=n - window)
        .step_by(stride)
        .map(|s| {
            (s..s + window)
                .flat_map(|t| motion.flat(t))
                .map(|x| x as f32)
                .collect()
        })
        .collect()
}

/// Latents of all windows of `takes` (each already at the encoder's rate).
pub fn latents(encoder: &MotionEncoder, takes: &[EvalMotion]) -> Result<Vec<Vec<f64>>> {
    let p = encoder.params();
    let mut out = Vec::new();
    for take in takes {
        let w = windows(take, p.window, p.stride);
        for batch in w.chunks(BATCH) {
            for latent in encoder.encode(batch)? {
                out.push(latent.into_iter().map(f64::from).collect());
            }
        }
    }
    Ok(out)
}

/// The Fréchet distance of the two sets of latents, skipped (with the reason) when a side has
/// fewer than two.
pub fn fgd(natural: &[Vec<f64>], generated: &[Vec<f64>], params: FeatureParams) -> FeatureFgd {
    if natural.len() < 2 || generated.len() < 2 {
        let mut s = FeatureFgd::skipped(
            format!(
                "too few encoder windows ({} natural, {} generated; at least 2 each): takes \
                 shorter than the {}-frame window at {} fps give none",
                natural.len(),
                generated.len(),
                params.window,
                params.fps
            ),
            Some(params),
        );
        s.natural_windows = natural.len();
        s.generated_windows = generated.len();
        return s;
    }
    match compare(natural, generated) {
        Ok(FrechetReport {
            distance,
            natural_samples,
            generated_samples,
            ..
        }) => FeatureFgd {
            status: "computed".into(),
            distance: Some(distance),
            reason: None,
            params: Some(params),
            natural_windows: natural_samples,
            generated_windows: generated_samples,
        },
        Err(e) => FeatureFgd::skipped(e.to_string(), Some(params)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 10 frames, window 4, stride 3: windows start at 0, 3, 6 (6 + 4 = 10 fits); frame t holds
    /// joint 0's x = t, so a window's first number is its start.
    #[test]
    fn windows_by_hand() {
        let frames = (0..10)
            .map(|t| {
                let mut p = [[0.0; 3]; 15];
                p[0][0] = t as f64;
                p
            })
            .collect();
        let m = EvalMotion {
            fps: 30.0,
            positions: frames,
        };
        let w = windows(&m, 4, 3);
        assert_eq!(w.len(), 3);
        assert_eq!(w[0].len(), 4 * 45);
        assert_eq!((w[1][0], w[2][0], w[2][45]), (3.0, 6.0, 7.0));
        assert!(windows(&m, 11, 1).is_empty());
    }

    #[test]
    fn too_few_latents_skip() {
        let params = FeatureParams {
            encoder: "e".into(),
            window: 64,
            fps: 30,
            stride: 8,
            latent_dim: 1,
        };
        let f = fgd(&[vec![1.0]], &[vec![1.0], vec![2.0]], params);
        assert_eq!(f.status, "skipped");
        assert!(f.reason.unwrap().contains("too few"));
    }
}
