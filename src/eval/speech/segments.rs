//! What each generated step played: the codes JSON of `qpgesture generate --codes` (per step its
//! first output frame and the database position its segment starts at) and the database's take
//! list, which maps a position back to the source take and its time span.
//!
//! A database clip holds frames `[first_frame, end_frame)` of its take (60 fps) and positions
//! `[first_position, first_position + positions)`; position `p` is the code over the take's
//! frames `first_frame + 8·(p − first_position)` onwards (`database::build::add_variant`), and a
//! step plays 4 codes (32 frames) from its position, all in one clip.

use crate::database::TakeEntry;
use crate::matching::matcher::{CODE_FRAMES, STEP_CODES};
use crate::{Error, Result};
use serde::Deserialize;
use std::path::Path;

/// One generated step, as the codes JSON gives it.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub struct Step {
    /// Its first frame in the generated motion.
    pub first_frame: u64,
    /// The database position its segment starts at.
    pub position: u32,
}

/// The parts of a codes JSON the metrics use.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Codes {
    /// The generated motion's frame rate.
    pub fps: f64,
    pub steps: Vec<Step>,
}

impl Codes {
    /// Frames a step plays in the output.
    pub fn step_frames(&self) -> u64 {
        (STEP_CODES * CODE_FRAMES) as u64
    }

    /// The step whose frames `[first_frame, first_frame + 32)` hold time `t` (seconds).
    pub fn step_at(&self, t: f64) -> Option<&Step> {
        if t.is_nan() || t < 0.0 {
            return None;
        }
        let frame = (t * self.fps).floor() as u64;
        self.steps
            .iter()
            .find(|s| s.first_frame <= frame && frame < s.first_frame + self.step_frames())
    }
}

/// Reads a codes JSON (`generate --codes`).
pub fn read_codes(path: &Path) -> Result<Codes> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let codes: Codes = serde_json::from_str(&text).map_err(|e| {
        Error::parse(
            path,
            e.line(),
            format!("not a codes JSON of `qpgesture generate --codes`: {e}"),
        )
    })?;
    if !(codes.fps.is_finite() && codes.fps > 0.0) {
        return Err(Error::parse(path, 1, format!("fps {}", codes.fps)));
    }
    Ok(codes)
}

/// A step's segment in its source: the take (an index into the database's take list) and the
/// seconds it covers there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub take: usize,
    pub start: f64,
    pub end: f64,
}

/// The source of `STEP_CODES` codes from `position`, at the database's `fps`; `None` when the
/// position lies in no clip or its step would leave the clip.
pub fn segment(takes: &[TakeEntry], fps: f64, position: usize) -> Option<Segment> {
    takes.iter().enumerate().find_map(|(t, take)| {
        take.clips.iter().find_map(|c| {
            let inside = c.first_position <= position
                && position + STEP_CODES <= c.first_position + c.positions;
            inside.then(|| {
                let frame = c.first_frame + CODE_FRAMES * (position - c.first_position);
                Segment {
                    take: t,
                    start: frame as f64 / fps,
                    end: (frame + STEP_CODES * CODE_FRAMES) as f64 / fps,
                }
            })
        })
    })
}

/// Every position a step can start at (its 4 codes in one clip), with its segment.
pub fn all_segments(takes: &[TakeEntry], fps: f64) -> Vec<Segment> {
    let mut out = Vec::new();
    for (t, take) in takes.iter().enumerate() {
        for c in &take.clips {
            for i in 0..(c.positions + 1).saturating_sub(STEP_CODES) {
                let frame = c.first_frame + CODE_FRAMES * i;
                out.push(Segment {
                    take: t,
                    start: frame as f64 / fps,
                    end: (frame + STEP_CODES * CODE_FRAMES) as f64 / fps,
                });
            }
        }
    }
    out
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::database::ClipEntry;

    /// Take `a` (clips of 6 and 4 positions) and its mirror image.
    pub(crate) fn takes() -> Vec<TakeEntry> {
        let clips = vec![
            ClipEntry {
                first_frame: 60,
                end_frame: 108,
                first_position: 0,
                positions: 6,
            },
            ClipEntry {
                first_frame: 240,
                end_frame: 272,
                first_position: 6,
                positions: 4,
            },
        ];
        let mirrored = clips
            .iter()
            .map(|c| ClipEntry {
                first_position: c.first_position + 10,
                ..c.clone()
            })
            .collect();
        vec![
            TakeEntry {
                name: "a".into(),
                mirrored: false,
                frames: 300,
                duration: 5.0,
                clips,
            },
            TakeEntry {
                name: "a".into(),
                mirrored: true,
                frames: 300,
                duration: 5.0,
                clips: mirrored,
            },
        ]
    }

    #[test]
    fn positions_map_to_their_take_frames() {
        let t = takes();
        // Position 2: frame 60 + 8·2 = 76 → 76/60 .. 108/60 s.
        let s = segment(&t, 60.0, 2).unwrap();
        assert_eq!(s.take, 0);
        assert!((s.start - 76.0 / 60.0).abs() < 1e-12 && (s.end - 1.8).abs() < 1e-12);
        // Position 3's step would need positions 3..7, past the clip's 6.
        assert_eq!(segment(&t, 60.0, 3), None);
        // Position 6: the second clip's first, frame 240 = 4 s.
        assert_eq!(segment(&t, 60.0, 6).unwrap().start, 4.0);
        // Position 12: the mirror's first clip, position 2 there.
        let m = segment(&t, 60.0, 12).unwrap();
        assert_eq!((m.take, m.start), (1, 76.0 / 60.0));
        // Step starts: 3 + 1 per take, 8 in all.
        assert_eq!(all_segments(&t, 60.0).len(), 8);
    }

    #[test]
    fn the_step_at_a_time() {
        let codes = Codes {
            fps: 60.0,
            steps: vec![
                Step {
                    first_frame: 0,
                    position: 0,
                },
                Step {
                    first_frame: 32,
                    position: 6,
                },
            ],
        };
        // 0.55 s = frame 33 → the second step; 64 frames = 1.0667 s is past both.
        assert_eq!(codes.step_at(0.55).unwrap().position, 6);
        assert_eq!(codes.step_at(0.5).unwrap().position, 0);
        assert!(codes.step_at(1.07).is_none());
        assert!(codes.step_at(-0.1).is_none());
    }
}
