//! Clip boundaries: a take is split where the gap between consecutive words exceeds
//! [`CLIP_GAP`], at the middle of the gap (paper §3.2; docs/FORMATS.md). A take without words is
//! one clip.
//!
//! With overlapping words the gap is measured from the latest end so far, so an overlap never
//! counts as a gap. Split points are rounded to the nearest frame; clips that come out empty
//! (split points past the motion's end) are dropped.

use crate::corpus::words::Word;

/// Gaps between words longer than this (seconds) split a take into clips.
pub const CLIP_GAP: f64 = 0.5;

/// The split times (seconds) of a take, ascending. `words` must be sorted by start.
pub fn split_times(words: &[Word]) -> Vec<f64> {
    let mut splits = Vec::new();
    let mut latest_end = f64::NEG_INFINITY;
    for w in words {
        if latest_end.is_finite() && w.start - latest_end > CLIP_GAP {
            splits.push(0.5 * (latest_end + w.start));
        }
        latest_end = latest_end.max(w.end);
    }
    splits
}

/// The clips of a take of `frames` frames at `fps`, as `[first, end)` frame ranges relative to
/// the take.
pub fn clip_ranges(words: &[Word], frames: usize, fps: f64) -> Vec<(usize, usize)> {
    let mut bounds = vec![0];
    for t in split_times(words) {
        bounds.push(((t * fps).round().max(0.0) as usize).min(frames));
    }
    bounds.push(frames);
    bounds
        .windows(2)
        .filter(|b| b[1] > b[0])
        .map(|b| (b[0], b[1]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn w(start: f64, end: f64) -> Word {
        Word {
            text: "w".into(),
            start,
            end,
        }
    }

    #[test]
    fn splits_at_the_middle_of_long_gaps() {
        let words = [
            w(0.5, 1.0),
            w(1.4, 2.0),
            w(3.0, 3.5),
            w(3.2, 5.0),
            w(5.4, 6.0),
        ];
        // Gaps: 0.4 (no), 1.0 (split at 2.5), overlap, 0.4 (no).
        assert_eq!(split_times(&words), [2.5]);
        assert_eq!(clip_ranges(&words, 600, 60.0), [(0, 150), (150, 600)]);
    }

    #[test]
    fn exactly_half_a_second_does_not_split() {
        assert!(split_times(&[w(0.0, 1.0), w(1.5, 2.0)]).is_empty());
        assert_eq!(split_times(&[w(0.0, 1.0), w(1.6, 2.0)]), [1.3]);
    }

    #[test]
    fn no_words_one_clip_and_late_splits_dropped() {
        assert_eq!(clip_ranges(&[], 100, 60.0), [(0, 100)]);
        assert_eq!(
            clip_ranges(&[w(0.0, 1.0), w(9.0, 10.0)], 60, 60.0),
            [(0, 60)]
        );
        assert!(clip_ranges(&[], 0, 60.0).is_empty());
    }

    #[test]
    fn overlap_is_measured_from_the_latest_end() {
        // The second word ends before the first: the gap to the third runs from 4.0.
        let words = [w(0.0, 4.0), w(1.0, 2.0), w(4.3, 5.0)];
        assert!(split_times(&words).is_empty());
    }
}
