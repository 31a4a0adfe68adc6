//! Phase guidance (`guide_by_phase`): choosing between the two candidates at the join with the
//! previous frames.
//!
//! Phase guidance, as we read the paper (§3.3) and the authors' code: with N_phase = 8 and
//! N_stride = 3, the two vectors are
//!   a = concat(prev[−(N_phase − N_stride):], cand[:N_stride])   = prev[-5:] ++ cand[:3]
//!   b = concat(prev[−N_stride:],             cand[:N_phase − N_stride]) = prev[-3:] ++ cand[:5]
//! flattened over the 16 manifold numbers of each frame, and the candidate with the smaller
//! cosine distance 1 − cos(a, b) wins. The paper prints the candidate slices as `[N_stride:]` and
//! `[(N_phase − N_stride):]`, but each vector must span N_phase frames and the authors' code
//! slices `[:3]` and `[:5]`, so we read them as the candidate's first frames. Element k of a and
//! of b are frames t and t + 2 (N_phase − 2·N_stride) of the joined trajectory prev ++ cand: the
//! distance is small when the manifold moves on smoothly across the join and large at a jump.
//! `prev` is the phase of the last 8 frames emitted; `cand` the candidate's first frames.
//!
//! Without phase (paper §4.2: "the distance in the rotational velocity space", not a random pick)
//! the candidate whose first-frame rotational velocity is nearest (Euclidean) to the velocity of
//! the last frame emitted wins: it continues the motion with the least change of speed.

use super::{N_PHASE, N_STRIDE, PHASE_DIM};

/// The cosine distance at the join (see the module's documentation). `candidate` yields the
/// candidate's frames from its first, at least `N_phase − N_stride` of them. A zero vector has
/// similarity 0, so distance 1.
pub fn phase_distance<'c>(
    prev: &[[f32; PHASE_DIM]; N_PHASE],
    candidate: impl Fn(usize) -> &'c [f32],
) -> f32 {
    let lead_a = N_PHASE - N_STRIDE;
    let lead_b = N_STRIDE;
    let frame_a = |k: usize| -> &[f32] {
        if k < lead_a {
            &prev[N_PHASE - lead_a + k]
        } else {
            candidate(k - lead_a)
        }
    };
    let frame_b = |k: usize| -> &[f32] {
        if k < lead_b {
            &prev[N_PHASE - lead_b + k]
        } else {
            candidate(k - lead_b)
        }
    };
    let (mut dot, mut na, mut nb) = (0f64, 0f64, 0f64);
    for k in 0..N_PHASE {
        for (&x, &y) in frame_a(k).iter().zip(frame_b(k)) {
            let (x, y) = (f64::from(x), f64::from(y));
            dot += x * y;
            na += x * x;
            nb += y * y;
        }
    }
    let denom = (na * nb).sqrt();
    if denom > 0.0 {
        (1.0 - dot / denom) as f32
    } else {
        1.0
    }
}

/// Euclidean distance between the last emitted frame's velocity and a candidate's first-frame
/// velocity.
pub fn velocity_distance(last: &[f32], candidate_first: &[f32]) -> f32 {
    last.iter()
        .zip(candidate_first)
        .map(|(a, b)| f64::from(a - b).powi(2))
        .sum::<f64>()
        .sqrt() as f32
}
