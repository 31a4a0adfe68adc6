//! The compact (i8) text pass changes nothing: on seeded random databases with near-tied
//! sentences, every step chooses the same codes, ranks and distances as the f32 path, and a step
//! on compact sentences allocates nothing.

use qpgesture::matching::matcher::{
    pose_order_table, Ablation, CompactText, Controls, MatchData, MatchParts, Matcher, State,
    StepInput, NO_SENTENCE, PHASE_DIM,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod counting_alloc;
use counting_alloc::allocations;

const W: usize = 9;
const D: usize = 384;
const CLIP: usize = 24;

struct Db {
    c: usize,
    codes: Vec<u32>,
    clips: Vec<u32>,
    has_step: Vec<u8>,
    windows: Vec<u32>,
    sentences: Vec<u32>,
    embeddings: Vec<f32>,
    first_frames: Vec<u32>,
    phase: Vec<f32>,
    signatures: Vec<f32>,
    pose_order: Vec<u16>,
    frequency: Vec<f32>,
    heights: Vec<f32>,
}

fn unit(rng: &mut ChaCha8Rng) -> Vec<f32> {
    let v: Vec<f32> = (0..D).map(|_| rng.random_range(-1.0f32..1.0)).collect();
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    v.iter().map(|x| x / n).collect()
}

fn nudged(rng: &mut ChaCha8Rng, base: &[f32], spread: f32) -> Vec<f32> {
    let v: Vec<f32> = base
        .iter()
        .map(|x| x + spread * rng.random_range(-1.0f32..1.0))
        .collect();
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    v.iter().map(|x| x / n).collect()
}

/// Clips of 24 positions; sentences clustered round a few directions (spreads 0 to 1), so that
/// per-code text minima are often within a rounding error of each other.
fn db(seed: u64, c: usize, clips: usize, sentences: usize) -> Db {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let bases: Vec<Vec<f32>> = (0..5).map(|_| unit(&mut rng)).collect();
    let mut embeddings = Vec::with_capacity(sentences * D);
    for _ in 0..sentences {
        let base = &bases[rng.random_range(0..bases.len())];
        let spread = [0.0, 1e-7, 1e-5, 1e-3, 3e-2, 1.0][rng.random_range(0..6)];
        embeddings.extend(nudged(&mut rng, base, spread));
    }
    let signatures: Vec<f32> = (0..c * 3).map(|_| rng.random_range(-1.0f32..1.0)).collect();
    let mut db = Db {
        c,
        codes: vec![],
        clips: vec![],
        has_step: vec![],
        windows: vec![],
        sentences: vec![],
        embeddings,
        first_frames: vec![],
        phase: vec![],
        pose_order: pose_order_table(&signatures, 3).unwrap(),
        heights: signatures.chunks(3).map(|s| s[1]).collect(),
        signatures,
        frequency: vec![],
    };
    let mut counts = vec![0f32; c];
    for clip in 0..clips {
        for i in 0..CLIP {
            let code = rng.random_range(0..c as u32);
            counts[code as usize] += 1.0;
            db.codes.push(code);
            db.clips.push(clip as u32);
            db.has_step.push(u8::from(i + 4 <= CLIP));
            db.windows.extend((0..W).map(|_| rng.random_range(0..6u32)));
            db.sentences.push(if rng.random_bool(0.15) {
                NO_SENTENCE
            } else {
                rng.random_range(0..sentences as u32)
            });
            db.first_frames.push((db.phase.len() / PHASE_DIM) as u32);
            db.phase
                .extend((0..8 * PHASE_DIM).map(|_| rng.random_range(-1.0f32..1.0)));
        }
    }
    let n = db.codes.len() as f32;
    db.frequency = counts.iter().map(|k| k / n).collect();
    db
}

impl Db {
    fn data(&self) -> MatchData<'_> {
        MatchData::new(MatchParts {
            codebook_size: self.c,
            window: W,
            codes: &self.codes,
            clips: &self.clips,
            has_step: &self.has_step,
            audio_windows: &self.windows,
            audio_features: None,
            audio_feature_dim: 0,
            sentences: &self.sentences,
            sentence_embeddings: &self.embeddings,
            text_dim: D,
            first_frames: &self.first_frames,
            phase: &self.phase,
            velocity_first: None,
            velocity_last: None,
            velocity_dim: 0,
            signatures: &self.signatures,
            signature_dim: 3,
            pose_order: &self.pose_order,
            frequency: &self.frequency,
            joint_heights: &self.heights,
            joints: 1,
        })
        .unwrap()
    }
}

fn random_state(rng: &mut ChaCha8Rng, c: usize) -> State {
    State {
        prev_code: rng.random_range(0..c as u32),
        phase_tail: std::array::from_fn(|_| {
            std::array::from_fn(|_| rng.random_range(-1.0f32..1.0))
        }),
        velocity_tail: [0.0; 135],
        step: rng.random_range(0..1000),
    }
}

/// A text context: a stored sentence, one nudged (spreads 10⁻⁷ to 10⁻²) or a fresh direction.
fn context(rng: &mut ChaCha8Rng, db: &Db) -> Vec<f32> {
    let s = rng.random_range(0..db.embeddings.len() / D);
    let stored = &db.embeddings[s * D..(s + 1) * D];
    match rng.random_range(0..3) {
        0 => stored.to_vec(),
        1 => {
            let spread = [1e-7, 1e-4, 1e-2][rng.random_range(0..3)];
            nudged(rng, stored, spread)
        }
        _ => unit(rng),
    }
}

fn controls(rng: &mut ChaCha8Rng, c: usize) -> Controls {
    let mut controls = Controls {
        candidate_rank: rng.random_range(0..3),
        seed: rng.random(),
        ..Controls::default()
    };
    match rng.random_range(0..4) {
        0 => {
            controls.ablation = Ablation {
                audio: false,
                ..Ablation::default()
            }
        }
        1 => controls.forbidden = (0..c as u32).filter(|_| rng.random_bool(0.3)).collect(),
        _ => {}
    }
    controls
}

fn same_steps(seed: u64, c: usize, clips: usize, sentences: usize, steps: usize) {
    let db = db(seed, c, clips, sentences);
    let data = db.data();
    let compact = CompactText::build(&db.embeddings, D).unwrap();
    let fast = data.with_compact_text(compact.parts()).unwrap();
    let (mut m32, mut m8) = (Matcher::new(&data), Matcher::new(&fast));
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut texts = 0;
    for _ in 0..steps {
        let state = random_state(&mut rng, c);
        let window: Vec<u32> = (0..W).map(|_| rng.random_range(0..6u32)).collect();
        let text = context(&mut rng, &db);
        let controls = controls(&mut rng, c);
        let input = StepInput {
            audio_window: &window,
            audio_features: None,
            text: Some(&text),
            state: &state,
        };
        let a = m32.step(&data, &input, &controls);
        let b = m8.step(&fast, &input, &controls);
        match (a, b) {
            (Ok(a), Ok(b)) => {
                assert_eq!(a, b);
                texts += usize::from(a.first.text.is_some());
            }
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
            (a, b) => panic!("{a:?} against {b:?}"),
        }
    }
    assert!(
        texts > steps / 2,
        "text took part in {texts} of {steps} steps"
    );
}

#[test]
fn compact_text_steps_equal_f32_steps() {
    same_steps(1, 64, 120, 700, 2500);
    same_steps(2, 16, 40, 301, 2000);
}

#[test]
fn a_compact_step_allocates_nothing() {
    let db = db(3, 32, 40, 200);
    let data = db.data();
    let compact = CompactText::build(&db.embeddings, D).unwrap();
    let fast = data.with_compact_text(compact.parts()).unwrap();
    let mut m = Matcher::new(&fast);
    let capacity = m.scratch_capacity();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let states: Vec<State> = (0..20).map(|_| random_state(&mut rng, 32)).collect();
    let texts: Vec<Vec<f32>> = (0..20).map(|_| context(&mut rng, &db)).collect();
    let window = [1u32; W];
    let controls = Controls::default();
    let input = |i: usize| StepInput {
        audio_window: &window,
        audio_features: None,
        text: Some(&texts[i]),
        state: &states[i],
    };
    m.step(&fast, &input(0), &controls).unwrap();
    let before = allocations();
    for i in 0..20 {
        m.step(&fast, &input(i), &controls).unwrap();
    }
    let after = allocations();
    assert_eq!(after - before, 0, "allocations during 20 steps");
    assert_eq!(m.scratch_capacity(), capacity);
}
