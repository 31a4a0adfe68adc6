//! A limb's motion over a take: a rest pose and a time-ordered list of transitions, each a
//! minimum-jerk path in joint-rotation space from wherever the limb is to a target pose.
//!
//! Minimum jerk: `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵` for `τ ∈ [0, 1]`, so position, velocity and
//! acceleration are continuous at both ends. Between transitions the limb holds its pose. A
//! transition always starts from the pose the previous one reached, so a track can never jump.

use super::poses::{self, LimbPose};

/// The minimum-jerk profile.
pub fn min_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// Peak of `ds/dτ` for the minimum-jerk profile (at τ = ½): a transition over `Δ` degrees in
/// `T` seconds peaks at `PEAK_RATE · Δ / T` degrees per second.
pub const PEAK_RATE: f64 = 1.875;

#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    pub start: f64,
    pub end: f64,
    pub to: LimbPose,
}

#[derive(Debug, Clone)]
pub struct Track {
    rest: LimbPose,
    transitions: Vec<Transition>,
}

impl Track {
    pub fn new(rest: LimbPose) -> Track {
        Track {
            rest,
            transitions: Vec::new(),
        }
    }

    /// The time the last transition ends (0 for an empty track).
    pub fn end_time(&self) -> f64 {
        self.transitions.last().map_or(0.0, |t| t.end)
    }

    /// Appends a transition. One that would start before the previous one ends starts when it
    /// ends instead (keeping its end when it can), so transitions never overlap.
    pub fn push(&mut self, start: f64, end: f64, to: LimbPose) {
        let s = start.max(self.end_time());
        let e = end.max(s);
        self.transitions.push(Transition {
            start: s,
            end: e,
            to,
        });
    }

    pub fn pose_at(&self, t: f64) -> LimbPose {
        // The last transition that has started.
        let k = self.transitions.partition_point(|tr| tr.start <= t);
        if k == 0 {
            return self.rest;
        }
        let tr = &self.transitions[k - 1];
        let from = if k >= 2 {
            self.transitions[k - 2].to
        } else {
            self.rest
        };
        if t >= tr.end || tr.end <= tr.start {
            return tr.to;
        }
        poses::lerp(
            &from,
            &tr.to,
            min_jerk((t - tr.start) / (tr.end - tr.start)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_jerk_ends_and_middle() {
        assert_eq!(min_jerk(0.0), 0.0);
        assert_eq!(min_jerk(1.0), 1.0);
        assert!((min_jerk(0.5) - 0.5).abs() < 1e-12);
        // Numerical peak velocity matches the constant.
        let h = 1e-6;
        let v = (min_jerk(0.5 + h) - min_jerk(0.5 - h)) / (2.0 * h);
        assert!((v - PEAK_RATE).abs() < 1e-6);
    }

    #[test]
    fn track_is_continuous_and_holds() {
        let rest = [[0.0; 3]; 4];
        let mut a = rest;
        a[1][2] = 30.0;
        let mut tr = Track::new(rest);
        tr.push(1.0, 2.0, a);
        tr.push(1.5, 3.0, rest); // starts when the first ends
        assert_eq!(tr.pose_at(0.5), rest);
        assert!((tr.pose_at(1.5)[1][2] - 15.0).abs() < 1e-9);
        assert_eq!(tr.pose_at(2.0), a);
        assert!((tr.pose_at(2.5)[1][2] - 15.0).abs() < 1e-9);
        assert_eq!(tr.pose_at(9.0), rest);
        let mut prev = tr.pose_at(0.0)[1][2];
        for k in 1..400 {
            let v = tr.pose_at(k as f64 / 100.0)[1][2];
            assert!((v - prev).abs() < 30.0 * PEAK_RATE / 100.0 + 1e-9);
            prev = v;
        }
    }
}
