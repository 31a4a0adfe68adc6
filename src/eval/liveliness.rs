//! Liveliness: does the motion move like a person speaking, or like a puppet?
//!
//! All measures read the canonical joints' positions (root-relative, heading-free, cm) at
//! [`FPS`] (15 fps: the real takes' common rate, and a rate at which capture jitter does not
//! pass for motion), whatever rate the report's other metrics use. The wrists are the canonical
//! `RightHand` and `LeftHand` joints, the head the `Head` joint. A wrist's speed at frame `t ≥ 1`
//! is `|p[t] − p[t−1]| · fps`.
//!
//! - `wrist_speed_mean`, `wrist_speed_p95`: both wrists' speeds pooled (cm/s; p95: the nearest
//!   rank).
//! - `idle_right`, `idle_left`: the share of frames in which that wrist moves under [`IDLE_CM_S`].
//! - `both_hands`: of the frames in which at least one wrist moves (≥ [`IDLE_CM_S`]), the share
//!   in which both do; `None` when neither ever moves.
//! - `head_speed_mean`: the Head joint's mean speed (cm/s).
//! - `gesture_space_cells`: the [`CELL_CM`] cubes (a grid from the root) that either wrist visits
//!   in the first [`SPACE_SECONDS`] s.
//! - `repeated_segments`: moving one-second windows (mean wrist speed ≥ [`IDLE_CM_S`]) that recur
//!   elsewhere in the file: another window starting at least a window away whose every frame has
//!   both wrists within [`REPEAT_CM`] of this one's; the count of such window starts.
//! - `wrist_above_head_max`: the largest height of either wrist above the Head joint (cm;
//!   negative when the wrists stay below it).
//! - `first_step`, `step_p99`, `step_max`: a frame step is the largest displacement of any of
//!   the 15 joints between consecutive frames of the file at its own rate (cm; a pop is between
//!   two of the file's frames, which resampling would hide); the first one (frames 0 → 1), its
//!   99th percentile and its maximum.
//! - `wrist_jerk_mean`: the mean over frames and both wrists of `|Δ³p| · fps³` (cm/s³).
//!
//! Between the natural and the generated files, `wrist_speed_hellinger` is the Hellinger
//! distance of their pooled wrist-speed histograms ([`SPEED_BIN_CM_S`] bins up to
//! [`SPEED_MAX_CM_S`], plus an overflow bin).

use super::positions::{distance, EvalMotion};
use serde::Serialize;

/// The rate every liveliness measure is computed at.
pub const FPS: f64 = 15.0;
/// A wrist slower than this (cm/s) is idle.
pub const IDLE_CM_S: f64 = 5.0;
/// Edge of the gesture-space grid's cubes (cm).
pub const CELL_CM: f64 = 5.0;
/// The span of the gesture-space count, from the file's start (s).
pub const SPACE_SECONDS: f64 = 60.0;
/// The length of a repeated segment (s).
pub const SEGMENT_SECONDS: f64 = 1.0;
/// How close (cm) every frame's wrists must be for a window to repeat another.
pub const REPEAT_CM: f64 = 2.0;
/// Bin width and range of the wrist-speed histograms (cm/s).
pub const SPEED_BIN_CM_S: f64 = 2.0;
pub const SPEED_MAX_CM_S: f64 = 400.0;

const HEAD: usize = 6;
const RIGHT_WRIST: usize = 10;
const LEFT_WRIST: usize = 14;
const WRISTS: [usize; 2] = [RIGHT_WRIST, LEFT_WRIST];

/// One file's liveliness (see the module documentation for each field).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Liveliness {
    pub wrist_speed_mean: f64,
    pub wrist_speed_p95: f64,
    pub idle_right: f64,
    pub idle_left: f64,
    pub both_hands: Option<f64>,
    pub head_speed_mean: f64,
    pub gesture_space_cells: usize,
    pub repeated_segments: usize,
    pub wrist_above_head_max: f64,
    pub first_step: f64,
    pub step_p99: f64,
    pub step_max: f64,
    pub wrist_jerk_mean: Option<f64>,
}

/// The liveliness of every natural and generated file, and their wrist-speed Hellinger.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LivelinessReport {
    pub fps: f64,
    /// Per file in argument order; `None` for a file of under two frames at [`FPS`].
    pub natural: Vec<Option<Liveliness>>,
    pub generated: Vec<Option<Liveliness>>,
    pub wrist_speed_hellinger: Option<f64>,
}

/// One file's positions at [`FPS`] and at its own rate (for the frame steps).
pub struct Rates {
    pub at_fps: EvalMotion,
    pub at_source: EvalMotion,
}

/// The report over every file's [`Rates`].
pub fn report(natural: &[Rates], generated: &[Rates]) -> LivelinessReport {
    let hist = |takes: &[Rates]| {
        let mut h = SpeedHistogram::new();
        for m in takes.iter().map(|r| &r.at_fps) {
            for w in WRISTS {
                h.add_all(&joint_speeds(m, w));
            }
        }
        h
    };
    LivelinessReport {
        fps: FPS,
        natural: natural
            .iter()
            .map(|r| liveliness(&r.at_fps, &r.at_source))
            .collect(),
        generated: generated
            .iter()
            .map(|r| liveliness(&r.at_fps, &r.at_source))
            .collect(),
        wrist_speed_hellinger: hist(natural).hellinger(&hist(generated)),
    }
}

/// One motion's liveliness: `m` at its rate (the report gives it [`FPS`]), the frame steps
/// from `source` (the same motion at the file's own rate); `None` under two frames in either.
pub fn liveliness(m: &EvalMotion, source: &EvalMotion) -> Option<Liveliness> {
    if m.len() < 2 || source.len() < 2 {
        return None;
    }
    let right = joint_speeds(m, RIGHT_WRIST);
    let left = joint_speeds(m, LEFT_WRIST);
    let pooled: Vec<f64> = right.iter().chain(&left).copied().collect();
    let steps = frame_steps(source);
    Some(Liveliness {
        wrist_speed_mean: mean(&pooled),
        wrist_speed_p95: percentile(&pooled, 0.95),
        idle_right: share(&right, |v| v < IDLE_CM_S),
        idle_left: share(&left, |v| v < IDLE_CM_S),
        both_hands: both_hands(&right, &left),
        head_speed_mean: mean(&joint_speeds(m, HEAD)),
        gesture_space_cells: gesture_space_cells(m),
        repeated_segments: repeated_segments(m),
        wrist_above_head_max: wrist_above_head_max(m),
        first_step: steps[0],
        step_p99: percentile(&steps, 0.99),
        step_max: steps.iter().copied().fold(0.0, f64::max),
        wrist_jerk_mean: wrist_jerk_mean(m),
    })
}

/// `|p[t] − p[t−1]| · fps` of joint `j` for `t = 1 … T−1`.
fn joint_speeds(m: &EvalMotion, j: usize) -> Vec<f64> {
    m.positions
        .windows(2)
        .map(|w| distance(w[1][j], w[0][j]) * m.fps)
        .collect()
}

/// Per consecutive frame pair, the largest displacement of any joint (cm).
fn frame_steps(m: &EvalMotion) -> Vec<f64> {
    m.positions
        .windows(2)
        .map(|w| {
            (0..15)
                .map(|j| distance(w[1][j], w[0][j]))
                .fold(0.0, f64::max)
        })
        .collect()
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.iter().sum::<f64>() / v.len() as f64
}

/// The nearest-rank `q`-quantile (the smallest value with at least `q` of the values at or
/// below it); 0 for no values.
fn percentile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let rank = (q * s.len() as f64).ceil() as usize;
    s[rank.clamp(1, s.len()) - 1]
}

fn share(v: &[f64], pred: impl Fn(f64) -> bool) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.iter().filter(|&&x| pred(x)).count() as f64 / v.len() as f64
}

fn both_hands(right: &[f64], left: &[f64]) -> Option<f64> {
    let (mut either, mut both) = (0usize, 0usize);
    for (&r, &l) in right.iter().zip(left) {
        let (r, l) = (r >= IDLE_CM_S, l >= IDLE_CM_S);
        either += usize::from(r || l);
        both += usize::from(r && l);
    }
    (either > 0).then(|| both as f64 / either as f64)
}

fn gesture_space_cells(m: &EvalMotion) -> usize {
    let frames = ((SPACE_SECONDS * m.fps).round() as usize).min(m.len());
    let mut cells: Vec<[i64; 3]> = m.positions[..frames]
        .iter()
        .flat_map(|p| WRISTS.map(|w| p[w].map(|c| (c / CELL_CM).floor() as i64)))
        .collect();
    cells.sort_unstable();
    cells.dedup();
    cells.len()
}

fn wrist_above_head_max(m: &EvalMotion) -> f64 {
    m.positions
        .iter()
        .flat_map(|p| WRISTS.map(|w| p[w][1] - p[HEAD][1]))
        .fold(f64::NEG_INFINITY, f64::max)
}

fn wrist_jerk_mean(m: &EvalMotion) -> Option<f64> {
    if m.len() < 4 {
        return None;
    }
    let p = &m.positions;
    let mut sum = 0.0;
    for t in 3..p.len() {
        for w in WRISTS {
            let d: [f64; 3] = std::array::from_fn(|k| {
                p[t][w][k] - 3.0 * p[t - 1][w][k] + 3.0 * p[t - 2][w][k] - p[t - 3][w][k]
            });
            sum += distance(d, [0.0; 3]) * m.fps.powi(3);
        }
    }
    Some(sum / (2 * (p.len() - 3)) as f64)
}

/// See the module documentation. Windows are compared through a sweep over their first frame's
/// right-wrist x, so only windows starting within [`REPEAT_CM`] of each other are checked
/// frame by frame.
fn repeated_segments(m: &EvalMotion) -> usize {
    let len = (SEGMENT_SECONDS * m.fps).round().max(1.0) as usize;
    if m.len() < 2 * len {
        return 0;
    }
    let p = &m.positions;
    let starts = m.len() - len + 1;
    let moving = |s: usize| {
        let speeds: f64 = (s + 1..s + len)
            .flat_map(|t| WRISTS.map(|w| distance(p[t][w], p[t - 1][w]) * m.fps))
            .sum();
        len > 1 && speeds / (2 * (len - 1)) as f64 >= IDLE_CM_S
    };
    let mut order: Vec<usize> = (0..starts).filter(|&s| moving(s)).collect();
    order.sort_by(|&a, &b| p[a][RIGHT_WRIST][0].total_cmp(&p[b][RIGHT_WRIST][0]));
    let same = |a: usize, b: usize| {
        (0..len).all(|k| {
            WRISTS
                .iter()
                .all(|&w| distance(p[a + k][w], p[b + k][w]) < REPEAT_CM)
        })
    };
    let mut repeated = vec![false; starts];
    for (i, &a) in order.iter().enumerate() {
        for &b in &order[i + 1..] {
            if p[b][RIGHT_WRIST][0] - p[a][RIGHT_WRIST][0] >= REPEAT_CM {
                break;
            }
            if a.abs_diff(b) >= len && same(a, b) {
                repeated[a] = true;
                repeated[b] = true;
            }
        }
    }
    repeated.iter().filter(|&&r| r).count()
}

/// Counts of wrist speeds in [`SPEED_BIN_CM_S`] bins up to [`SPEED_MAX_CM_S`], plus overflow.
struct SpeedHistogram(Vec<u64>);

impl SpeedHistogram {
    fn new() -> SpeedHistogram {
        SpeedHistogram(vec![0; (SPEED_MAX_CM_S / SPEED_BIN_CM_S) as usize + 1])
    }

    fn add_all(&mut self, speeds: &[f64]) {
        let last = self.0.len() - 1;
        for &v in speeds {
            let bin = if v.is_finite() && v >= 0.0 {
                ((v / SPEED_BIN_CM_S).floor() as usize).min(last)
            } else {
                last
            };
            self.0[bin] += 1;
        }
    }

    fn hellinger(&self, other: &SpeedHistogram) -> Option<f64> {
        let (na, nb) = (self.0.iter().sum::<u64>(), other.0.iter().sum::<u64>());
        if na == 0 || nb == 0 {
            return None;
        }
        let bc: f64 = self
            .0
            .iter()
            .zip(&other.0)
            .map(|(&a, &b)| ((a as f64 / na as f64) * (b as f64 / nb as f64)).sqrt())
            .sum();
        Some((1.0 - bc).max(0.0).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::positions::Positions;

    /// A still pose: the head at (0, 60, 0), the right wrist at (−20, 30, 20), the left at
    /// (20, 30, 20), everything else at the origin.
    fn pose() -> Positions {
        let mut p = [[0.0; 3]; 15];
        p[HEAD] = [0.0, 60.0, 0.0];
        p[RIGHT_WRIST] = [-20.0, 30.0, 20.0];
        p[LEFT_WRIST] = [20.0, 30.0, 20.0];
        p
    }

    fn motion(frames: Vec<Positions>) -> EvalMotion {
        EvalMotion {
            fps: FPS,
            positions: frames,
        }
    }

    /// 5 frames at 15 fps. The right wrist moves +1 cm in x each frame (15 cm/s); the left is
    /// still but for frame 4, where it jumps 3 cm up (45 cm/s). The head moves 0.2 cm in x in
    /// frame 1 (3 cm/s), then stays.
    ///   right speeds 15, 15, 15, 15; left 0, 0, 0, 45 → pooled mean 105/8 = 13.125, p95: the
    ///   8th of 8 sorted = 45; idle right 0/4, left 3/4; either moves in 4 frames, both in 1:
    ///   1/4; head mean 3/4 = 0.75.
    ///   Frame steps: 1, 1, 1, 3 (the largest joint) → first 1, p99 3, max 3.
    ///   Wrist above head: 33 − 60 = −27 at most.
    ///   Cells: right x −20…−16 → cells −4, −4, −4, −4 (x = −17 → −3.4 → −4), −16/5 = −3.2 → −4;
    ///   so one right cell; the left is at y 30 (cell 6) then 33 (cell 6): one cell; 2 in all.
    #[test]
    fn measures_by_hand() {
        let frames: Vec<Positions> = (0..5)
            .map(|t| {
                let mut p = pose();
                p[RIGHT_WRIST][0] += t as f64;
                if t == 4 {
                    p[LEFT_WRIST][1] += 3.0;
                }
                if t >= 1 {
                    p[HEAD][0] = 0.2;
                }
                p
            })
            .collect();
        let m = motion(frames);
        let l = liveliness(&m, &m).unwrap();
        assert!((l.wrist_speed_mean - 13.125).abs() < 1e-9, "{l:?}");
        assert!((l.wrist_speed_p95 - 45.0).abs() < 1e-9);
        assert_eq!((l.idle_right, l.idle_left), (0.0, 0.75));
        assert_eq!(l.both_hands, Some(0.25));
        assert!((l.head_speed_mean - 0.75).abs() < 1e-9);
        assert!((l.first_step - 1.0).abs() < 1e-9);
        assert!((l.step_p99 - 3.0).abs() < 1e-9 && (l.step_max - 3.0).abs() < 1e-9);
        assert!((l.wrist_above_head_max + 27.0).abs() < 1e-9);
        assert_eq!(l.gesture_space_cells, 2);
        assert_eq!(l.repeated_segments, 0);
    }

    /// The right wrist at x = t³ cm: third differences 6 cm, times 15³ → 20,250 cm/s³; the left
    /// wrist still: mean over both wrists 10,125.
    #[test]
    fn wrist_jerk_by_hand() {
        let frames: Vec<Positions> = (0..6)
            .map(|t| {
                let mut p = pose();
                p[RIGHT_WRIST][0] = (t * t * t) as f64;
                p
            })
            .collect();
        let m = motion(frames);
        let j = liveliness(&m, &m).unwrap().wrist_jerk_mean.unwrap();
        assert!((j - 10_125.0).abs() < 1e-6, "{j}");
    }

    /// A still take is all idle, with no both-hands share and no repeats (still windows do not
    /// count); a take of one frame has no liveliness.
    #[test]
    fn still_and_short_takes() {
        let still = motion(vec![pose(); 40]);
        let l = liveliness(&still, &still).unwrap();
        assert_eq!((l.idle_right, l.idle_left, l.both_hands), (1.0, 1.0, None));
        assert_eq!((l.wrist_speed_mean, l.repeated_segments), (0.0, 0));
        assert_eq!(l.gesture_space_cells, 2);
        let one = motion(vec![pose()]);
        assert_eq!(liveliness(&one, &one), None);
    }

    /// Both wrists circle with radius 10 cm, one turn every 2 s (31.4 cm/s); the whole
    /// 4-second take is the same turn twice, so a window starting at frame `s` has a twin at
    /// `s ± 30` where that one fits: of the starts 0 … 45, the 16 of 0 … 15 and the 16 of
    /// 30 … 45 repeat, 32 in all (16 … 29 have no twin inside the take). Breaking the periodicity
    /// (a 5 cm offset to every frame of the second turn) leaves none.
    #[test]
    fn repeated_segments_by_hand() {
        let circle = |t: usize, shift: f64| {
            let a = std::f64::consts::TAU * t as f64 / 30.0;
            let mut p = pose();
            p[RIGHT_WRIST] = [-20.0 + 10.0 * a.cos() + shift, 30.0 + 10.0 * a.sin(), 20.0];
            p[LEFT_WRIST] = [20.0 - 10.0 * a.cos(), 30.0 + 10.0 * a.sin(), 20.0];
            p
        };
        let periodic = motion((0..60).map(|t| circle(t, 0.0)).collect());
        assert_eq!(
            liveliness(&periodic, &periodic).unwrap().repeated_segments,
            32
        );
        let varied = motion(
            (0..60)
                .map(|t| circle(t, if t >= 30 { 5.0 } else { 0.0 }))
                .collect(),
        );
        assert_eq!(liveliness(&varied, &varied).unwrap().repeated_segments, 0);
    }

    /// The 70 s take's gesture space counts only its first 60 s (900 frames): the right wrist
    /// steps into a new 5 cm cell every 10 frames for 70 s (at a height of its own, y = 36), so
    /// 90 cells in 60 s plus the left wrist's one.
    #[test]
    fn gesture_space_counts_the_first_minute() {
        let frames: Vec<Positions> = (0..1050)
            .map(|t| {
                let mut p = pose();
                p[RIGHT_WRIST] = [0.5 * t as f64 + 0.25, 36.0, 20.0];
                p
            })
            .collect();
        assert_eq!(gesture_space_cells(&motion(frames)), 91);
    }

    /// Equal histograms are at distance 0; disjoint ones at 1.
    #[test]
    fn hellinger_of_wrist_speeds() {
        let slow = motion((0..10).map(|_| pose()).collect());
        let fast = motion(
            (0..10)
                .map(|t| {
                    let mut p = pose();
                    p[RIGHT_WRIST][0] += 10.0 * t as f64;
                    p[LEFT_WRIST][0] += 10.0 * t as f64;
                    p
                })
                .collect(),
        );
        let rates = |m: &EvalMotion| Rates {
            at_fps: m.clone(),
            at_source: m.clone(),
        };
        let same = report(&[rates(&slow)], &[rates(&slow)]);
        assert_eq!(same.wrist_speed_hellinger, Some(0.0));
        let apart = report(&[rates(&slow)], &[rates(&fast)]);
        assert!((apart.wrist_speed_hellinger.unwrap() - 1.0).abs() < 1e-12);
    }
}
