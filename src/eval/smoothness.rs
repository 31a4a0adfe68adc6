//! Smoothness at step joins: is the motion rougher where one played segment gives way to the
//! next?
//!
//! The generator plays motion in steps (32 frames at 60 fps by default, from frame 0). Per frame
//! `t` with both neighbours, the acceleration magnitude `a[t]` is the mean over the 15 joints of
//! `|p[t+1] − 2 p[t] + p[t−1]| · fps²` (cm/s²). The central differences at `j − 1` and `j`
//! straddle the join before a step's first frame `j`; those are the join frames, every other
//! frame is within a step. The ratio is mean `a` at join frames over mean `a` within steps:
//! about 1 for motion that does not notice the joins (natural motion on the same grid is the
//! reference), above 1 where joins jerk.

use super::positions::EvalMotion;
use serde::Serialize;

/// The default step length: 32 frames at 60 fps.
pub const STEP_SECONDS: f64 = 32.0 / 60.0;

/// First frames of the steps after the first on a time grid: `round(k · step_seconds · fps)`
/// for k ≥ 1, below `frames`.
pub fn time_grid(frames: usize, fps: f64, step_seconds: f64) -> Vec<usize> {
    if !(step_seconds > 0.0 && fps > 0.0) {
        return Vec::new();
    }
    (1..)
        .map(|k| (k as f64 * step_seconds * fps).round() as usize)
        .take_while(|&j| j < frames)
        .collect()
}

/// Per frame `t` in `1..T−1` its acceleration magnitude (index `t − 1`).
fn acceleration(motion: &EvalMotion) -> Vec<f64> {
    let p = &motion.positions;
    let scale = motion.fps * motion.fps;
    (1..p.len().saturating_sub(1))
        .map(|t| {
            let sum: f64 = (0..15)
                .map(|j| {
                    let d: [f64; 3] =
                        std::array::from_fn(|k| p[t + 1][j][k] - 2.0 * p[t][j][k] + p[t - 1][j][k]);
                    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
                })
                .sum();
            sum / 15.0 * scale
        })
        .collect()
}

/// Mean acceleration at join frames, within steps, and their ratio.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct JoinSmoothness {
    pub at_joins: f64,
    pub within_steps: f64,
    pub ratio: Option<f64>,
    pub joins: usize,
}

/// `joins`: the first frames of steps (frame 0 and frames past the end are ignored). `None`
/// when no join frame or no within-step frame has an acceleration.
pub fn join_smoothness(motion: &EvalMotion, joins: &[usize]) -> Option<JoinSmoothness> {
    let acc = acceleration(motion);
    let n = motion.len();
    let mut at_join = vec![false; n];
    let mut count = 0;
    for &j in joins.iter().filter(|&&j| j > 0 && j < n) {
        at_join[j - 1] = true;
        at_join[j] = true;
        count += 1;
    }
    let (mut js, mut jn, mut ws, mut wn) = (0.0, 0usize, 0.0, 0usize);
    for (i, a) in acc.iter().enumerate() {
        if at_join[i + 1] {
            js += a;
            jn += 1;
        } else {
            ws += a;
            wn += 1;
        }
    }
    if jn == 0 || wn == 0 {
        return None;
    }
    let (at_joins, within_steps) = (js / jn as f64, ws / wn as f64);
    Some(JoinSmoothness {
        at_joins,
        within_steps,
        ratio: (within_steps > 0.0).then(|| at_joins / within_steps),
        joins: count,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 0.5 s steps at 10 fps: joins at frames 5 and 10, for 12 frames only 5 and 10.
    #[test]
    fn grid_by_hand() {
        assert_eq!(time_grid(12, 10.0, 0.5), vec![5, 10]);
        assert_eq!(time_grid(10, 10.0, 0.5), vec![5]);
        // The default grid at 60 fps: every 32 frames.
        assert_eq!(time_grid(100, 60.0, STEP_SECONDS), vec![32, 64, 96]);
    }

    /// Joint 0 moves at 1 cm/frame for frames 0..=4 (x = t), then stays at 4 (a stop at the
    /// join before step frame 5). 1 fps, 8 frames: central second differences are 0 except at
    /// t = 4 (4 − 2·4 + 3 = −1), so a[4] = 1/15 (mean over 15 joints). Join frames: 4 and 5 →
    /// mean (1/15 + 0) / 2 = 1/30; within: frames 1, 2, 3, 6 all 0 → ratio undefined (None),
    /// and with a constant background shake the ratio is finite (second case).
    #[test]
    fn join_ratio_by_hand() {
        let frames: Vec<_> = (0..8)
            .map(|t| {
                let mut p = [[0.0; 3]; 15];
                p[0][0] = (t.min(4)) as f64;
                p
            })
            .collect();
        let m = EvalMotion {
            fps: 1.0,
            positions: frames.clone(),
        };
        let s = join_smoothness(&m, &[5]).unwrap();
        assert!((s.at_joins - 1.0 / 30.0).abs() < 1e-12, "{s:?}");
        assert_eq!((s.within_steps, s.ratio, s.joins), (0.0, None, 1));
        // Joint 1 alternates y = 0, 1, 0, 1…: |second difference| = 2 at every frame, so a
        // gains 2/15 everywhere: at joins (1/15 + 2/15 + 2/15) / 2 = 1/6, within 2/15,
        // ratio (1/6) / (2/15) = 1.25.
        let shaken: Vec<_> = frames
            .iter()
            .enumerate()
            .map(|(t, f)| {
                let mut f = *f;
                f[1][1] = (t % 2) as f64;
                f
            })
            .collect();
        let m = EvalMotion {
            fps: 1.0,
            positions: shaken,
        };
        let s = join_smoothness(&m, &[5]).unwrap();
        assert!((s.ratio.unwrap() - 1.25).abs() < 1e-12, "{s:?}");
    }
}
