//! Frame-rate conversion: spherical interpolation of rotations, linear of translations.
//!
//! Frame `k` of a motion at rate `f` sits at time `k / f`, and a take of `n` frames lasts
//! `n / f` ([`Motion::duration`]). The output has `round(duration · fps)` frames, so its duration
//! is the input's within half an output frame; output frames past the last input frame's time
//! hold the last frame.

use super::{Motion, Pose};

/// `motion` at `fps` frames per second. An `fps` that is not a positive finite number, or equal
/// to the motion's own, gives the motion unchanged.
pub fn resample(motion: &Motion, fps: f64) -> Motion {
    if !(fps.is_finite() && fps > 0.0) || fps == motion.fps {
        return motion.clone();
    }
    if motion.frames.is_empty() {
        return Motion {
            fps,
            ..motion.clone()
        };
    }
    let n = motion.frames.len();
    let out_len = ((n as f64 / motion.fps * fps).round() as usize).max(1);
    let last = n - 1;
    let frames = (0..out_len)
        .map(|k| {
            // Multiply first: integer rate ratios (120 → 60, 15 → 60) then land exactly on
            // source frames or on exact fractions.
            let s = k as f64 * motion.fps / fps;
            let i = (s.floor() as usize).min(last);
            let t = s - i as f64;
            if i == last || t <= 0.0 {
                motion.frames[i].clone()
            } else {
                interpolate(&motion.frames[i], &motion.frames[i + 1], t)
            }
        })
        .collect();
    Motion {
        skeleton: motion.skeleton.clone(),
        fps,
        frames,
    }
}

/// The pose a fraction `t` of the way from `a` to `b`.
pub fn interpolate(a: &Pose, b: &Pose, t: f64) -> Pose {
    Pose {
        translations: a
            .translations
            .iter()
            .zip(&b.translations)
            .map(|(p, q)| std::array::from_fn(|k| p[k] + (q[k] - p[k]) * t))
            .collect(),
        rotations: a
            .rotations
            .iter()
            .zip(&b.rotations)
            .map(|(p, q)| p.slerp(*q, t))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::rotation::{Axis, Quat};
    use crate::motion::skeleton::{Channel, Joint, Skeleton};

    fn skeleton() -> Skeleton {
        Skeleton {
            joints: vec![Joint {
                name: "Hips".into(),
                parent: None,
                offset: [0.0; 3],
                channels: vec![
                    Channel::Position(Axis::X),
                    Channel::Position(Axis::Y),
                    Channel::Position(Axis::Z),
                    Channel::Rotation(Axis::Y),
                    Channel::Rotation(Axis::X),
                    Channel::Rotation(Axis::Z),
                ],
                end_site: None,
            }],
        }
    }

    /// Frame `k` rotates `10·k` degrees about Y and sits at x = k.
    fn ramp(n: usize, fps: f64) -> Motion {
        let frames = (0..n)
            .map(|k| Pose {
                translations: vec![[k as f64, 0.0, 0.0]],
                rotations: vec![Quat::about(Axis::Y, 10.0 * k as f64)],
            })
            .collect();
        Motion {
            skeleton: skeleton(),
            fps,
            frames,
        }
    }

    #[test]
    fn upsampling_interpolates_and_keeps_duration() {
        for (n, fps) in [(957, 15.0), (2065, 30.0), (10, 24.0), (7, 29.97)] {
            let m = ramp(n, fps);
            let r = resample(&m, 60.0);
            assert_eq!(r.fps, 60.0);
            assert!((r.duration() - m.duration()).abs() <= 0.5 / 60.0 + 1e-12);
            assert_eq!(r.frames.len(), (n as f64 / fps * 60.0).round() as usize);
            // Time k/60 is source frame k·fps/60: x and angle follow the ramp exactly.
            for (k, f) in r.frames.iter().enumerate() {
                let s = (k as f64 * fps / 60.0).min((n - 1) as f64);
                assert!((f.translations[0][0] - s).abs() < 1e-9, "{k}");
                let want = Quat::about(Axis::Y, 10.0 * s);
                assert!(f.rotations[0].angle_between(want) < 1e-6, "{k}");
            }
        }
    }

    #[test]
    fn fifteen_to_sixty_lands_on_source_frames() {
        let m = ramp(20, 15.0);
        let r = resample(&m, 60.0);
        assert_eq!(r.frames.len(), 80);
        for k in 0..20 {
            assert_eq!(r.frames[4 * k], m.frames[k]);
        }
    }

    #[test]
    fn downsampling_from_120_picks_every_other_frame() {
        let m = ramp(241, 120.0);
        let r = resample(&m, 60.0);
        assert_eq!(r.frames.len(), 121); // round(120.5)
        for k in 0..120 {
            assert_eq!(r.frames[k], m.frames[2 * k]);
        }
    }

    #[test]
    fn rotations_take_the_short_way_round() {
        let mut m = ramp(2, 30.0);
        m.frames[0].rotations[0] = Quat::about(Axis::Y, 170.0);
        m.frames[1].rotations[0] = Quat::about(Axis::Y, -170.0);
        let r = resample(&m, 60.0);
        assert_eq!(r.frames.len(), 4);
        let mid = r.frames[1].rotations[0];
        assert!(mid.angle_between(Quat::about(Axis::Y, 180.0)) < 1e-9);
    }

    #[test]
    fn same_rate_invalid_rate_and_empty_motion() {
        let m = ramp(5, 60.0);
        assert_eq!(resample(&m, 60.0).frames, m.frames);
        assert_eq!(resample(&m, 0.0).frames.len(), 5);
        assert_eq!(resample(&m, f64::NAN).fps, 60.0);
        let empty = ramp(0, 30.0);
        let r = resample(&empty, 60.0);
        assert!(r.frames.is_empty());
        assert_eq!(r.fps, 60.0);
    }
}
