//! The fast step (sliding audio index, compact text) against the plain step (window by window,
//! f32 text): the same [`StepChoice`] at every step of advancing streams on random databases,
//! for every ablation and for restricting controls.

use super::pose::pose_order_table;
use super::{
    Ablation, AudioMetric, Controls, FirstCode, HeightConstraint, MatchData, MatchIndex,
    MatchParts, Matcher, ModalityWeights, State, StepInput, TieOrder, NO_SENTENCE, PHASE_DIM,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const TEXT_DIM: usize = 24;
/// Wider than the compact text pass takes: the indexed data falls back to f32 text.
const WIDE_TEXT_DIM: usize = 1100;
const FEAT_DIM: usize = 3;
const VEL_DIM: usize = 4;
const SIG_DIM: usize = 3;

struct Db {
    c: usize,
    w: usize,
    /// Text width.
    d: usize,
    codes: Vec<u32>,
    clips: Vec<u32>,
    has_step: Vec<u8>,
    windows: Vec<u32>,
    features: Vec<f32>,
    sentences: Vec<u32>,
    embeddings: Vec<f32>,
    first_frames: Vec<u32>,
    phase: Vec<f32>,
    vel_first: Vec<f32>,
    vel_last: Vec<f32>,
    signatures: Vec<f32>,
    pose_order: Vec<u16>,
    frequency: Vec<f32>,
    heights: Vec<f32>,
}

fn unit(rng: &mut ChaCha8Rng, d: usize) -> Vec<f32> {
    let v: Vec<f32> = (0..d).map(|_| rng.random_range(-1.0f32..1.0)).collect();
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    v.iter().map(|x| x / n).collect()
}

/// `positions` positions in clips of 1–60, `c` codes that repeat (a walk that stays put with
/// probability 0.4), windows over a small alphabet (many ties) that slide within a clip except
/// at clamped clip edges and at random breaks, sentences that repeat, positions without words.
fn db(seed: u64, c: usize, w: usize, positions: usize) -> Db {
    make_db(seed, c, w, 1, positions, TEXT_DIM)
}

fn db_with_text(seed: u64, c: usize, w: usize, positions: usize, d: usize) -> Db {
    make_db(seed, c, w, 1, positions, d)
}

/// `shift` symbols a code position: a window slides on from its predecessor by `shift`.
fn make_db(seed: u64, c: usize, w: usize, shift: usize, positions: usize, d: usize) -> Db {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let alphabet = rng.random_range(3..40u32);
    let sentence_count = 150;
    let mut embeddings = Vec::new();
    for _ in 0..sentence_count {
        embeddings.extend(unit(&mut rng, d));
    }
    // A few exact duplicates under other ids: equal distances for different sentences.
    for s in 0..10 {
        let copy = embeddings[s * d..(s + 1) * d].to_vec();
        embeddings.extend(copy);
    }
    let signatures: Vec<f32> = (0..c * SIG_DIM)
        .map(|_| rng.random_range(-1.0f32..1.0))
        .collect();
    let mut db = Db {
        c,
        w,
        d,
        codes: vec![],
        clips: vec![],
        has_step: vec![],
        windows: vec![],
        features: vec![],
        sentences: vec![],
        embeddings,
        first_frames: vec![],
        phase: vec![],
        vel_first: vec![],
        vel_last: vec![],
        pose_order: pose_order_table(&signatures, SIG_DIM).unwrap(),
        heights: signatures.iter().step_by(SIG_DIM).copied().collect(),
        signatures,
        frequency: vec![],
    };
    let mut clip = 0;
    while db.codes.len() < positions {
        let len = rng.random_range(1..=60).min(positions - db.codes.len());
        // `shift` symbols a code position; a window is the symbols around its own, clamped to
        // the clip (as the builder samples them), so the edges do not slide.
        let stream: Vec<u32> = (0..len * shift)
            .map(|_| rng.random_range(0..alphabet))
            .collect();
        let half = w / 2;
        let mut code = rng.random_range(0..c as u32);
        let mut sentence = NO_SENTENCE;
        for i in 0..len {
            if rng.random_bool(0.6) {
                code = rng.random_range(0..c as u32);
            }
            db.codes.push(code);
            db.clips.push(clip);
            db.has_step.push(u8::from(i + 4 <= len));
            if rng.random_bool(0.03) {
                db.windows
                    .extend((0..w).map(|_| rng.random_range(0..alphabet)));
            } else {
                db.windows.extend(
                    (0..w).map(|j| {
                        stream[(shift * i + j).saturating_sub(half).min(stream.len() - 1)]
                    }),
                );
            }
            db.features
                .extend((0..FEAT_DIM).map(|_| rng.random_range(-1.0f32..1.0)));
            sentence = match rng.random_range(0..10) {
                0 => NO_SENTENCE,
                1..=5 if sentence != NO_SENTENCE => sentence,
                _ => rng.random_range(0..db.embeddings.len() / d) as u32,
            };
            db.sentences.push(sentence);
            db.first_frames.push((db.phase.len() / PHASE_DIM) as u32);
            db.phase
                .extend((0..8 * PHASE_DIM).map(|_| rng.random_range(-1.0f32..1.0)));
            db.vel_first
                .extend((0..VEL_DIM).map(|_| rng.random_range(-1.0f32..1.0)));
            db.vel_last
                .extend((0..VEL_DIM).map(|_| rng.random_range(-1.0f32..1.0)));
        }
        // The frames a full step reads past the clip's last position.
        db.phase.extend([0.0; 24 * PHASE_DIM]);
        clip += 1;
    }
    let mut counts = vec![0u32; c];
    for &code in &db.codes {
        counts[code as usize] += 1;
    }
    db.frequency = counts
        .iter()
        .map(|&n| n as f32 / positions as f32)
        .collect();
    db
}

impl Db {
    fn data(&self) -> MatchData<'_> {
        MatchData::new(MatchParts {
            codebook_size: self.c,
            window: self.w,
            codes: &self.codes,
            clips: &self.clips,
            has_step: &self.has_step,
            audio_windows: &self.windows,
            audio_features: Some(&self.features),
            audio_feature_dim: FEAT_DIM,
            sentences: &self.sentences,
            sentence_embeddings: &self.embeddings,
            text_dim: self.d,
            first_frames: &self.first_frames,
            phase: &self.phase,
            velocity_first: Some(&self.vel_first),
            velocity_last: Some(&self.vel_last),
            velocity_dim: VEL_DIM,
            signatures: &self.signatures,
            signature_dim: SIG_DIM,
            pose_order: &self.pose_order,
            frequency: &self.frequency,
            joint_heights: &self.heights,
            joints: 1,
        })
        .unwrap()
    }
}

fn controls(rng: &mut ChaCha8Rng, c: usize, variant: usize) -> Controls {
    let ablation = match variant % 7 {
        0 => Ablation::default(),
        1 => Ablation {
            text: false,
            ..Ablation::default()
        },
        2 => Ablation {
            audio: false,
            ..Ablation::default()
        },
        3 => Ablation {
            phase: false,
            ..Ablation::default()
        },
        4 => Ablation {
            audio_metric: AudioMetric::Cosine,
            ..Ablation::default()
        },
        5 => Ablation {
            audio: false,
            text: false,
            ..Ablation::default()
        },
        _ => Ablation {
            mismatched: true,
            ..Ablation::default()
        },
    };
    let mut controls = Controls {
        ablation,
        candidate_rank: [0, 0, 1, 3][rng.random_range(0..4)],
        seed: rng.random(),
        first_code: if rng.random_bool(0.5) {
            FirstCode::Random
        } else {
            FirstCode::MostFrequent
        },
        tie_order: if rng.random_bool(0.7) {
            TieOrder::Random
        } else {
            TieOrder::LowestId
        },
        ..Controls::default()
    };
    match rng.random_range(0..4) {
        0 => {}
        1 => controls.forbidden = (0..c as u32).filter(|_| rng.random_bool(0.2)).collect(),
        2 => {
            controls.allowed = Some((0..c as u32).filter(|_| rng.random_bool(0.7)).collect());
            controls.weights = ModalityWeights {
                pose: 0.5,
                audio: 2.0,
                text: 1.5,
            };
        }
        _ => {
            controls.heights = vec![HeightConstraint {
                joint: 0,
                height: -0.6,
                above: true,
            }]
        }
    }
    controls
}

/// `steps` steps of one stream through the plain data and the indexed data; both must choose the
/// same, and both streams advance by that choice. Returns the steps compared.
fn same_stream(db: &Db, seed: u64, variant: usize, steps: usize) -> usize {
    let plain = db.data();
    let index = MatchIndex::build(&plain).unwrap();
    assert_eq!(index.audio.is_some(), db.w <= super::MAX_SLIDING_WINDOW);
    let fast = db.data().with_index(&index).unwrap();
    // What `Database::match_data` hands out: the same index attached without the checks.
    let own = db.data().with_own_index(&index);
    let mut own_matcher = Matcher::new(&own);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let controls = controls(&mut rng, db.c, variant);
    let (mut slow_matcher, mut fast_matcher) = (Matcher::new(&plain), Matcher::new(&fast));
    let Ok(mut state) = State::initial(&plain, &controls) else {
        return 0;
    };
    assert_eq!(State::initial(&fast, &controls).ok(), Some(state));
    let positions = db.codes.len();
    let (d, sentences) = (db.d, db.embeddings.len() / db.d);
    for step in 0..steps {
        // Queries: a stored window or a random one; a stored sentence (exact ties), a fresh
        // direction, or none.
        let at = rng.random_range(0..positions);
        let window: Vec<u32> = if rng.random_bool(0.3) {
            db.windows[at * db.w..(at + 1) * db.w].to_vec()
        } else {
            let top = 1 + *db.windows.iter().max().unwrap();
            (0..db.w).map(|_| rng.random_range(0..top + 1)).collect()
        };
        let text: Option<Vec<f32>> = match rng.random_range(0..4) {
            0 => None,
            1 => {
                let s = rng.random_range(0..sentences);
                Some(db.embeddings[s * d..(s + 1) * d].to_vec())
            }
            _ => Some(unit(&mut rng, d)),
        };
        let features: Vec<f32> = (0..FEAT_DIM)
            .map(|_| rng.random_range(-1.0f32..1.0))
            .collect();
        let input = StepInput {
            audio_window: &window,
            audio_features: Some(&features),
            text: text.as_deref(),
            state: &state,
        };
        let slow = slow_matcher.step(&plain, &input, &controls);
        let quick = fast_matcher.step(&fast, &input, &controls);
        match (slow, quick) {
            (Ok(slow), Ok(quick)) => {
                assert_eq!(slow, quick, "seed {seed} variant {variant} step {step}");
                if step % 10 == 0 {
                    let again = own_matcher.step(&own, &input, &controls).unwrap();
                    assert_eq!(again, quick, "seed {seed} variant {variant} step {step}");
                }
                state = state.advance(&plain, &slow).unwrap();
            }
            (Err(_), Err(_)) => return step,
            (slow, quick) => panic!("seed {seed} step {step}: {slow:?} against {quick:?}"),
        }
    }
    steps
}

#[test]
fn the_fast_step_chooses_what_the_plain_step_chooses() {
    let mut compared = 0;
    for seed in 0..14u64 {
        let db = db(seed, [12, 40, 97][seed as usize % 3], 9, 3000);
        compared += same_stream(&db, 1000 + seed, seed as usize, 300);
    }
    assert!(compared > 3000, "only {compared} steps compared");
}

#[test]
fn the_fast_step_chooses_the_same_at_other_window_widths() {
    let mut compared = 0;
    for (seed, w) in [
        (20u64, 1usize),
        (21, 2),
        (22, 5),
        (23, 16),
        (24, 17),
        (25, 4),
        // The authors' window: 11 code starts.
        (26, 11),
    ] {
        let db = db(seed, 30, w, 1500);
        compared += same_stream(&db, 2000 + seed, seed as usize, 150);
    }
    assert!(compared > 500, "only {compared} steps compared");
}

#[test]
fn the_fast_step_chooses_the_same_when_windows_slide_by_two_or_three() {
    let mut compared = 0;
    for (seed, w, shift) in [
        (40u64, 16usize, 2usize),
        (41, 9, 2),
        (42, 15, 3),
        (43, 2, 2),
    ] {
        let db = make_db(seed, 30, w, shift, 1500, TEXT_DIM);
        if shift < w {
            // Stored once per run, not window by window.
            let index = super::audio_index::AudioIndex::build(&db.data()).unwrap();
            assert_eq!(index.shift(), shift);
            assert!(index.sequence().len() < db.windows.len() / 2);
        }
        compared += same_stream(&db, 4000 + seed, seed as usize, 150);
    }
    assert!(compared > 400, "only {compared} steps compared");
}

#[test]
fn the_fast_step_chooses_the_same_with_text_too_wide_for_the_compact_pass() {
    let mut compared = 0;
    for seed in 30..33u64 {
        let db = db_with_text(seed, 20, 9, 800, WIDE_TEXT_DIM);
        compared += same_stream(&db, 3000 + seed, [0, 2, 1][seed as usize % 3], 60);
    }
    assert!(compared > 100, "only {compared} steps compared");
}
