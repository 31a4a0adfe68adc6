//! The rules of one matching step on small hand-built databases.

use qpgesture::matching::matcher::{
    pose_order_table, Ablation, AudioMetric, Controls, FirstCode, HeightConstraint, MatchData,
    MatchIndex, MatchParts, Matcher, Modality, ModalityWeights, State, StepChoice, StepInput,
    TieOrder, NO_SENTENCE, PHASE_DIM, STEP_FRAMES,
};

mod counting_alloc;
use counting_alloc::allocations;

const W: usize = 3;
const TEXT_DIM: usize = 4;
const VEL_DIM: usize = 2;
const FEAT_DIM: usize = 2;
/// The test window most tests match against.
const QUERY: [u32; W] = [10, 11, 12];

/// An owned database that hands out a [`MatchData`] view, as a loaded file would.
struct Db {
    c: usize,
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

impl Db {
    /// Codes with 2-d signatures; the joint height of a code is its signature's second number.
    fn new(signatures: &[[f32; 2]]) -> Db {
        let flat: Vec<f32> = signatures.iter().flatten().copied().collect();
        Db {
            c: signatures.len(),
            codes: vec![],
            clips: vec![],
            has_step: vec![],
            windows: vec![],
            features: vec![],
            sentences: vec![],
            embeddings: vec![],
            first_frames: vec![],
            phase: vec![],
            vel_first: vec![],
            vel_last: vec![],
            pose_order: pose_order_table(&flat, 2).unwrap(),
            heights: signatures.iter().map(|s| s[1]).collect(),
            signatures: flat,
            frequency: vec![],
        }
    }

    /// A sentence embedding: unit vector along axis `axis`, tilted by `tilt` towards the next.
    fn sentence(&mut self, axis: usize, tilt: f32) -> u32 {
        let mut e = [0f32; TEXT_DIM];
        e[axis] = 1.0;
        e[(axis + 1) % TEXT_DIM] = tilt;
        let n = (1.0 + tilt * tilt).sqrt();
        self.embeddings.extend(e.iter().map(|x| x / n));
        (self.embeddings.len() / TEXT_DIM - 1) as u32
    }

    /// A clip of the given codes, each with its window and sentence; returns its first position.
    fn clip(&mut self, items: &[(u32, [u32; W], u32)]) -> usize {
        let start = self.codes.len();
        let clip = self.clips.last().map_or(0, |c| c + 1);
        for (i, (code, window, sentence)) in items.iter().enumerate() {
            self.codes.push(*code);
            self.clips.push(clip);
            self.has_step.push(u8::from(i + 4 <= items.len()));
            self.windows.extend_from_slice(window);
            self.features.extend([window[0] as f32, window[1] as f32]);
            self.sentences.push(*sentence);
            self.first_frames
                .push((self.phase.len() / PHASE_DIM) as u32);
            self.phase.extend([0f32; 8 * PHASE_DIM]);
            self.vel_first.extend([0f32; VEL_DIM]);
            self.vel_last.extend([0f32; VEL_DIM]);
        }
        start
    }

    /// A clip of four copies of `code`: one segment, starting at the returned position.
    fn segment(&mut self, code: u32, window: [u32; W], sentence: u32) -> usize {
        self.clip(&[
            (code, window, sentence),
            (code, [0; W], NO_SENTENCE),
            (code, [0; W], NO_SENTENCE),
            (code, [0; W], NO_SENTENCE),
        ])
    }

    fn set_phase(&mut self, frame: usize, value: [f32; PHASE_DIM]) {
        self.phase[frame * PHASE_DIM..(frame + 1) * PHASE_DIM].copy_from_slice(&value);
    }

    /// Frequencies from the positions, unless set.
    fn finish(&mut self) {
        if self.frequency.is_empty() {
            let mut f = vec![0f32; self.c];
            for &code in &self.codes {
                f[code as usize] += 1.0 / self.codes.len() as f32;
            }
            self.frequency = f;
        }
    }

    fn data(&self) -> MatchData<'_> {
        MatchData::new(MatchParts {
            codebook_size: self.c,
            window: W,
            codes: &self.codes,
            clips: &self.clips,
            has_step: &self.has_step,
            audio_windows: &self.windows,
            audio_features: Some(&self.features),
            audio_feature_dim: FEAT_DIM,
            sentences: &self.sentences,
            sentence_embeddings: &self.embeddings,
            text_dim: TEXT_DIM,
            first_frames: &self.first_frames,
            phase: &self.phase,
            velocity_first: Some(&self.vel_first),
            velocity_last: Some(&self.vel_last),
            velocity_dim: VEL_DIM,
            signatures: &self.signatures,
            signature_dim: 2,
            pose_order: &self.pose_order,
            frequency: &self.frequency,
            joint_heights: &self.heights,
            joints: 1,
        })
        .unwrap()
    }
}

fn state(prev: u32) -> State {
    State {
        prev_code: prev,
        phase_tail: [[0.0; PHASE_DIM]; 8],
        velocity_tail: [0.0; 135],
        step: 0,
    }
}

fn step(
    db: &Db,
    window: &[u32],
    text: Option<&[f32]>,
    st: &State,
    controls: &Controls,
) -> StepChoice {
    let data = db.data();
    let mut m = Matcher::new(&data);
    let input = StepInput {
        audio_window: window,
        audio_features: None,
        text,
        state: st,
    };
    let choice = m.step(&data, &input, controls).unwrap();
    // The indexed data (sliding audio, compact text) must choose the same.
    let index = MatchIndex::build(&data).unwrap();
    let indexed = db.data().with_index(&index).unwrap();
    let fast = Matcher::new(&indexed)
        .step(&indexed, &input, controls)
        .unwrap();
    assert_eq!(choice, fast, "the indexed step chose otherwise");
    choice
}

/// Pose ranks: prev 0 at the origin, code k at (k, 0).
fn line(n: usize) -> Db {
    Db::new(&(0..n).map(|k| [k as f32, 0.0]).collect::<Vec<_>>())
}

/// No frequency term, and ties by id: the hand-computed ranks below assume it.
fn no_frequency() -> Controls {
    Controls {
        frequency_weight: 0.0,
        tie_order: TieOrder::LowestId,
        ..Controls::default()
    }
}

#[test]
fn random_ties_favour_no_code_and_repeat_with_the_seed_and_step() {
    // Eight codes at one pose, all windows equal: audio ties everywhere, pose weight 0 and no
    // frequency term, so the rank sum is the audio rank, set by the tie order alone.
    let mut db = Db::new(&[[0.0, 0.0]; 8]);
    for code in 0..8 {
        db.segment(code, QUERY, NO_SENTENCE);
    }
    db.finish();
    let controls = |seed, tie_order| Controls {
        weights: ModalityWeights {
            pose: 0.0,
            ..ModalityWeights::default()
        },
        frequency_weight: 0.0,
        seed,
        tie_order,
        ..Controls::default()
    };
    let at = |step: u64| State { step, ..state(0) };
    let mut wins = [0usize; 8];
    for k in 0..1600u64 {
        let c = controls(k % 4, TieOrder::Random);
        let choice = step(&db, &QUERY, None, &at(k / 4), &c);
        assert_eq!(
            choice,
            step(&db, &QUERY, None, &at(k / 4), &c),
            "seed and step repeat"
        );
        wins[choice.first.code as usize] += 1;
        let lowest = step(
            &db,
            &QUERY,
            None,
            &at(k / 4),
            &controls(k % 4, TieOrder::LowestId),
        );
        assert_eq!(lowest.first.code, 0);
    }
    // 200 each expected; ± 4.9 σ.
    assert!(wins.iter().all(|&n| (130..=270).contains(&n)), "{wins:?}");
}

#[test]
fn previous_code_ranks_last() {
    // All signatures equal and all windows equal: only the "move on" rule separates the codes,
    // and code 0 would win every tie by its id.
    let mut db = Db::new(&[[0.0, 0.0]; 3]);
    for code in 0..3 {
        db.segment(code, QUERY, NO_SENTENCE);
    }
    db.finish();
    let pose_only = Controls {
        weights: ModalityWeights {
            audio: 0.0,
            ..ModalityWeights::default()
        },
        ..no_frequency()
    };
    let choice = step(&db, &QUERY, None, &state(0), &pose_only);
    assert_eq!(choice.first.code, 1);
    assert_eq!(choice.first.pose_rank, 0);
    assert_eq!(choice.second.unwrap().code, 2);
    assert_eq!(choice.second.unwrap().pose_rank, 1);
    assert_eq!(&db.pose_order[..3], &[1, 2, 0]);
    // With audio counted too (ranks by id: 0, 1, 2), c₋₁'s last pose rank still keeps it off
    // the top: code 1 sums 0 + 1, code 0 sums 2 + 0.
    let choice = step(&db, &QUERY, None, &state(0), &no_frequency());
    assert_eq!(choice.first.code, 1);
    assert_eq!(choice.second.unwrap().pose_rank, 2);
}

#[test]
fn rank_sums_pick_neither_the_best_pose_nor_the_best_audio() {
    // Pose ranks from c₋₁ = 0: code 1 → 0, 2 → 1, 3 → 2, 4 → 3.
    // Audio distances: code 4 → 0, code 2 → 1, code 3 → 2, code 1 → 3 (ranks 0, 1, 2, 3).
    // Sums: 1 → 3, 2 → 2, 3 → 4, 4 → 3.
    let mut db = line(5);
    db.segment(1, [97, 98, 99], NO_SENTENCE);
    db.segment(2, [10, 11, 99], NO_SENTENCE);
    db.segment(3, [10, 98, 99], NO_SENTENCE);
    db.segment(4, QUERY, NO_SENTENCE);
    db.finish();
    let choice = step(&db, &QUERY, None, &state(0), &no_frequency());
    assert_eq!(choice.first.code, 2);
    assert_eq!(choice.first.score, 2.0);
    let audio = choice.first.audio.unwrap();
    assert_eq!((audio.rank, audio.distance), (1, 1.0));
    // The runner-up: codes 1 and 4 tie on 3; the lower id comes first.
    assert_eq!(choice.second.unwrap().code, 1);
    assert_eq!(choice.codes, [2; 4]);

    // Weighting audio three times as much as pose makes code 4 (pose 3 + 3 × 0) win.
    let controls = Controls {
        weights: ModalityWeights {
            audio: 3.0,
            ..ModalityWeights::default()
        },
        ..no_frequency()
    };
    assert_eq!(step(&db, &QUERY, None, &state(0), &controls).first.code, 4);
}

#[test]
fn frequency_term_breaks_a_tie() {
    // Code 1: pose 0 + audio 1; code 2: pose 1 + audio 0. Code 3 is far behind.
    let mut db = line(4);
    db.segment(1, [10, 11, 99], NO_SENTENCE);
    db.segment(2, QUERY, NO_SENTENCE);
    db.segment(3, [97, 98, 99], NO_SENTENCE);
    db.frequency = vec![0.1, 0.2, 0.6, 0.1];
    db.finish();
    let tie = step(&db, &QUERY, None, &state(0), &no_frequency());
    assert_eq!(tie.first.code, 1);
    let choice = step(&db, &QUERY, None, &state(0), &Controls::default());
    assert_eq!(choice.first.code, 2);
    assert_eq!(choice.first.frequency_rank, 0);
    assert_eq!(choice.second.unwrap().frequency_rank, 1);
    assert!((choice.first.score - 1.0).abs() < 1e-9);
    assert!((choice.second.unwrap().frequency_term - 0.05).abs() < 1e-6);
}

#[test]
fn audio_keeps_the_smallest_distance_per_code_and_its_first_position() {
    let mut db = line(3);
    db.segment(2, [97, 98, 99], NO_SENTENCE);
    let best = db.segment(2, [10, 11, 99], NO_SENTENCE);
    db.segment(2, [10, 99, 12], NO_SENTENCE);
    db.segment(1, [97, 98, 99], NO_SENTENCE);
    db.finish();
    let controls = Controls {
        weights: ModalityWeights {
            pose: 0.0,
            ..ModalityWeights::default()
        },
        ..no_frequency()
    };
    let choice = step(&db, &QUERY, None, &state(0), &controls);
    assert_eq!(choice.first.code, 2);
    assert_eq!(choice.first.position as usize, best);
    assert_eq!(choice.position as usize, best);
    assert_eq!(choice.first.audio.unwrap().distance, 1.0);
    assert_eq!(choice.second.unwrap().audio.unwrap().distance, 3.0);
}

#[test]
fn codes_never_seen_rank_last() {
    // Codes 0 and 1 never occur; were they ranked by id among the rest they would push the
    // seen codes' ranks up by two.
    let mut db = line(5);
    db.segment(2, QUERY, NO_SENTENCE);
    db.segment(3, [10, 11, 99], NO_SENTENCE);
    db.segment(4, [97, 98, 99], NO_SENTENCE);
    db.finish();
    let controls = Controls {
        candidate_rank: 100,
        ..no_frequency()
    };
    let choice = step(&db, &QUERY, None, &state(2), &controls);
    let ranks: Vec<u32> = [choice.first, choice.second.unwrap()]
        .iter()
        .map(|c| c.audio.unwrap().rank)
        .collect();
    let mut sorted = ranks.clone();
    sorted.sort();
    assert!(sorted.iter().all(|&r| r <= 2), "audio ranks {ranks:?}");
    for c in [choice.first, choice.second.unwrap()] {
        assert!(c.code >= 2, "an unseen code was a candidate: {c:?}");
    }
}

#[test]
fn positions_without_a_full_step_are_never_chosen() {
    let mut db = line(4);
    db.segment(2, [97, 98, 99], NO_SENTENCE);
    db.segment(3, [97, 98, 98], NO_SENTENCE);
    // A perfect match for code 1 whose clip ends before a full step.
    db.clip(&[
        (1, QUERY, NO_SENTENCE),
        (1, QUERY, NO_SENTENCE),
        (1, QUERY, NO_SENTENCE),
    ]);
    db.finish();
    let data = db.data();
    let mut m = Matcher::new(&data);
    for ablation in [
        Ablation::default(),
        Ablation {
            mismatched: true,
            ..Ablation::default()
        },
        Ablation {
            audio: false,
            ..Ablation::default()
        },
    ] {
        for seed in 0..20 {
            let controls = Controls {
                seed,
                ablation,
                ..Controls::default()
            };
            let mut st = State::initial(&data, &controls).unwrap();
            for _ in 0..5 {
                let input = StepInput {
                    audio_window: &QUERY,
                    audio_features: None,
                    text: None,
                    state: &st,
                };
                let choice = m.step(&data, &input, &controls).unwrap();
                assert!(data.has_step(choice.position as usize));
                assert_ne!(choice.first.code, 1);
                st = st.advance(&data, &choice).unwrap();
            }
        }
    }
}

/// A database for the two-candidate rules: code 1's segment matches the audio, code 2's the
/// text; codes 3 and 4 are runners-up. Returns it with the two segments' first frames.
fn audio_and_text() -> (Db, usize, usize, Vec<f32>) {
    let mut db = line(5);
    let near = db.sentence(0, 0.0);
    let far = db.sentence(1, 0.0);
    let a = db.segment(1, QUERY, far);
    let t = db.segment(2, [97, 98, 99], near);
    db.segment(3, [10, 11, 99], far);
    db.segment(4, [97, 98, 12], far);
    db.finish();
    let context = vec![1.0, 0.0, 0.0, 0.0];
    let (fa, ft) = (db.first_frames[a] as usize, db.first_frames[t] as usize);
    (db, fa, ft, context)
}

/// Speech ranks and the frequency term only: C_a = code 1, C_t = code 2 in [`audio_and_text`].
fn speech_only() -> Controls {
    Controls {
        weights: ModalityWeights {
            pose: 0.0,
            ..ModalityWeights::default()
        },
        ..Controls::default()
    }
}

/// Channel 0 of the manifold on a circle at `angle`.
fn on_circle(angle: f32) -> [f32; PHASE_DIM] {
    let mut f = [0f32; PHASE_DIM];
    f[0] = angle.sin();
    f[1] = angle.cos();
    f
}

const OMEGA: f32 = 0.2;

/// A tail moving smoothly round the circle up to frame −1.
fn smooth_tail(prev: u32) -> State {
    let mut st = state(prev);
    for (i, frame) in st.phase_tail.iter_mut().enumerate() {
        *frame = on_circle(OMEGA * (i as f32 - 8.0));
    }
    st
}

/// Frames continuing the tail from `first` (or jumping half a turn).
fn write_candidate(db: &mut Db, first: usize, smooth: bool) {
    let jump = if smooth { 0.0 } else { std::f32::consts::PI };
    for i in 0..STEP_FRAMES {
        db.set_phase(first + i, on_circle(OMEGA * i as f32 + jump));
    }
}

#[test]
fn phase_guidance_picks_the_smaller_phase_distance() {
    for text_smooth in [true, false] {
        let (mut db, fa, ft, context) = audio_and_text();
        write_candidate(&mut db, fa, !text_smooth);
        write_candidate(&mut db, ft, text_smooth);
        let choice = step(&db, &QUERY, Some(&context), &smooth_tail(0), &speech_only());
        let (a, t) = (choice.first, choice.second.unwrap());
        assert_eq!((a.modality, a.code), (Modality::Audio, 1));
        assert_eq!((t.modality, t.code), (Modality::Text, 2));
        assert_eq!(t.text.unwrap().distance, 0.0);
        let (da, dt) = (a.phase_distance.unwrap(), t.phase_distance.unwrap());
        if text_smooth {
            assert!(dt < da, "{dt} {da}");
            assert_eq!((choice.winner, choice.codes), (Modality::Text, [2; 4]));
        } else {
            assert!(da < dt, "{da} {dt}");
            assert_eq!((choice.winner, choice.codes), (Modality::Audio, [1; 4]));
        }
        assert_eq!(choice.winning().modality, choice.winner);
    }
}

#[test]
fn without_words_the_two_best_audio_candidates_are_compared() {
    let (mut db, fa, _, context) = audio_and_text();
    // Audio order from c₋₁ = 0 (pose + audio): code 1 → 0 + 0, code 3 → 2 + 1, code 2 and 4 later.
    let runner_up = db.first_frames[8] as usize;
    write_candidate(&mut db, fa, false);
    write_candidate(&mut db, runner_up, true);
    for (text, ablation) in [
        (None, Ablation::default()),
        (
            Some(&context[..]),
            Ablation {
                text: false,
                ..Ablation::default()
            },
        ),
    ] {
        let controls = Controls {
            ablation,
            ..Controls::default()
        };
        let choice = step(&db, &QUERY, text, &smooth_tail(0), &controls);
        let (first, second) = (choice.first, choice.second.unwrap());
        assert_eq!(
            (first.modality, first.code, first.order),
            (Modality::Audio, 1, 0)
        );
        assert_eq!(
            (second.modality, second.code, second.order),
            (Modality::AudioSecond, 3, 1)
        );
        assert!(first.text.is_none());
        assert_eq!(choice.winner, Modality::AudioSecond);
        assert_eq!(choice.codes, [3; 4]);
    }
}

#[test]
fn without_audio_the_two_best_text_candidates_are_compared() {
    let (db, _, _, context) = audio_and_text();
    let controls = Controls {
        ablation: Ablation {
            audio: false,
            ..Ablation::default()
        },
        ..speech_only()
    };
    let choice = step(&db, &QUERY, Some(&context), &state(0), &controls);
    assert_eq!(
        (choice.first.modality, choice.first.code),
        (Modality::Text, 2)
    );
    assert_eq!(choice.second.unwrap().modality, Modality::TextSecond);
    assert!(choice.first.audio.is_none());
}

#[test]
fn without_phase_the_velocity_that_continues_wins() {
    let (mut db, _, _, context) = audio_and_text();
    let mut st = state(0);
    st.velocity_tail[..2].copy_from_slice(&[1.0, -1.0]);
    let controls = Controls {
        ablation: Ablation {
            phase: false,
            ..Ablation::default()
        },
        ..speech_only()
    };
    // Text candidate (position 4) continues the velocity, the audio one (position 0) does not.
    for (audio_v, text_v, winner) in [
        ([-1.0, 1.0], [0.9, -1.0], Modality::Text),
        ([1.0, -0.9], [-1.0, 1.0], Modality::Audio),
    ] {
        db.vel_first[0..2].copy_from_slice(&audio_v);
        db.vel_first[8..10].copy_from_slice(&text_v);
        let choice = step(&db, &QUERY, Some(&context), &st, &controls);
        assert_eq!(choice.winner, winner);
        assert!(choice.first.phase_distance.is_none());
        assert!(choice.first.velocity_distance.is_some());
    }
}

#[test]
fn cosine_audio_ablation_matches_continuous_features() {
    let (db, _, _, _) = audio_and_text();
    let data = db.data();
    let mut m = Matcher::new(&data);
    let controls = Controls {
        ablation: Ablation {
            audio_metric: AudioMetric::Cosine,
            ..Ablation::default()
        },
        weights: ModalityWeights {
            pose: 0.0,
            ..ModalityWeights::default()
        },
        ..no_frequency()
    };
    let st = state(0);
    // Features are (window[0], window[1]); code 4's segment has (97, 98).
    let features = [97.0, 98.0];
    let input = StepInput {
        audio_window: &[],
        audio_features: Some(&features),
        text: None,
        state: &st,
    };
    let choice = m.step(&data, &input, &controls).unwrap();
    assert!(choice.first.audio.unwrap().distance < 1e-6);
    assert!([2, 4].contains(&choice.first.code));
    let missing = StepInput {
        audio_features: None,
        ..input
    };
    assert!(m.step(&data, &missing, &controls).is_err());
}

/// Codes 0..6 with heights 0..6; several segments mixing codes.
fn mixed() -> Db {
    let mut db = Db::new(&(0..6).map(|k| [k as f32, k as f32]).collect::<Vec<_>>());
    let q = QUERY;
    db.clip(&[
        (1, q, NO_SENTENCE),
        (2, q, NO_SENTENCE),
        (3, q, NO_SENTENCE),
        (4, q, NO_SENTENCE),
        (5, q, NO_SENTENCE),
    ]);
    db.clip(&[
        (5, q, NO_SENTENCE),
        (4, [10, 11, 99], NO_SENTENCE),
        (5, q, NO_SENTENCE),
        (4, q, NO_SENTENCE),
        (3, q, NO_SENTENCE),
    ]);
    db.clip(&[
        (0, q, NO_SENTENCE),
        (1, [1, 2, 3], NO_SENTENCE),
        (0, q, NO_SENTENCE),
        (1, q, NO_SENTENCE),
        (0, q, NO_SENTENCE),
    ]);
    db.clip(&[
        (3, [1, 2, 3], NO_SENTENCE),
        (4, q, NO_SENTENCE),
        (5, q, NO_SENTENCE),
        (4, q, NO_SENTENCE),
        (3, q, NO_SENTENCE),
        (2, q, NO_SENTENCE),
    ]);
    db.finish();
    db
}

/// Which codes a control lets through.
type CodeRule = fn(u32) -> bool;

#[test]
fn allowed_forbidden_and_height_constraints_hold_for_every_emitted_code() {
    let db = mixed();
    let data = db.data();
    let mut m = Matcher::new(&data);
    let cases: Vec<(Controls, CodeRule)> = vec![
        (
            Controls {
                allowed: Some(vec![3, 4, 5]),
                ..Controls::default()
            },
            (|c: u32| (3..=5).contains(&c)) as CodeRule,
        ),
        (
            Controls {
                forbidden: vec![1, 2],
                ..Controls::default()
            },
            (|c: u32| c != 1 && c != 2) as CodeRule,
        ),
        (
            Controls {
                heights: vec![HeightConstraint {
                    joint: 0,
                    height: 2.5,
                    above: true,
                }],
                ..Controls::default()
            },
            (|c: u32| c >= 3) as CodeRule,
        ),
        (
            Controls {
                heights: vec![HeightConstraint {
                    joint: 0,
                    height: 1.5,
                    above: false,
                }],
                ..Controls::default()
            },
            (|c: u32| c <= 1) as CodeRule,
        ),
    ];
    for (mut controls, ok) in cases {
        for mismatched in [false, true] {
            controls.ablation.mismatched = mismatched;
            for prev in 0..6 {
                let st = state(prev);
                let input = StepInput {
                    audio_window: &QUERY,
                    audio_features: None,
                    text: None,
                    state: &st,
                };
                let choice = m.step(&data, &input, &controls).unwrap();
                assert!(
                    choice.codes.iter().all(|&c| ok(c)),
                    "{controls:?}: {:?}",
                    choice.codes
                );
            }
        }
    }
    let impossible = Controls {
        allowed: Some(vec![2]),
        ..Controls::default()
    };
    let st = state(0);
    let input = StepInput {
        audio_window: &QUERY,
        audio_features: None,
        text: None,
        state: &st,
    };
    assert!(m.step(&data, &input, &impossible).is_err());
    let bad_code = Controls {
        forbidden: vec![6],
        ..Controls::default()
    };
    assert!(m.step(&data, &input, &bad_code).is_err());
}

#[test]
fn candidate_rank_takes_the_kth_best() {
    let mut db = line(6);
    db.segment(1, [97, 98, 99], NO_SENTENCE);
    db.segment(2, [10, 11, 99], NO_SENTENCE);
    db.segment(3, [10, 98, 99], NO_SENTENCE);
    db.segment(4, QUERY, NO_SENTENCE);
    db.segment(5, [10, 99, 12], NO_SENTENCE);
    db.finish();
    let best = step(&db, &QUERY, None, &state(0), &no_frequency());
    let k1 = step(
        &db,
        &QUERY,
        None,
        &state(0),
        &Controls {
            candidate_rank: 1,
            ..no_frequency()
        },
    );
    assert_eq!(k1.first.order, 1);
    assert_eq!(k1.first.code, best.second.unwrap().code);
    assert_eq!(k1.second.unwrap().order, 2);
    assert!(k1.first.score >= best.first.score);
}

fn run(db: &Db, controls: &Controls, steps: usize) -> (u32, Vec<[u32; 4]>) {
    let data = db.data();
    let mut m = Matcher::new(&data);
    let mut st = State::initial(&data, controls).unwrap();
    let first = st.prev_code;
    let windows = [QUERY, [1, 2, 3], [10, 11, 99], [5, 6, 7]];
    let mut out = vec![];
    for i in 0..steps {
        let input = StepInput {
            audio_window: &windows[i % windows.len()],
            audio_features: None,
            text: None,
            state: &st,
        };
        let choice = m.step(&data, &input, controls).unwrap();
        out.push(choice.codes);
        st = st.advance(&data, &choice).unwrap();
        assert_eq!(st.prev_code, choice.codes[3]);
        assert_eq!(st.step, i as u64 + 1);
    }
    (first, out)
}

#[test]
fn same_seed_same_codes_and_different_seeds_differ() {
    let db = mixed();
    for mismatched in [false, true] {
        let controls = |seed| Controls {
            seed,
            ablation: Ablation {
                mismatched,
                ..Ablation::default()
            },
            ..Controls::default()
        };
        assert_eq!(run(&db, &controls(7), 12), run(&db, &controls(7), 12));
        let firsts: std::collections::BTreeSet<u32> =
            (0..16).map(|s| run(&db, &controls(s), 1).0).collect();
        assert!(firsts.len() > 1, "first codes {firsts:?}");
        let runs: std::collections::BTreeSet<Vec<[u32; 4]>> =
            (0..16).map(|s| run(&db, &controls(s), 6).1).collect();
        assert!(runs.len() > 1);
    }
}

#[test]
fn first_code_most_frequent() {
    let db = mixed();
    let controls = Controls {
        first_code: FirstCode::MostFrequent,
        ..Controls::default()
    };
    let data = db.data();
    let st = State::initial(&data, &controls).unwrap();
    // Code 4 occurs 5 times, codes 3 and 5 four times.
    assert_eq!(st.prev_code, 4);
    assert_eq!(
        State::initial(
            &data,
            &Controls {
                seed: 99,
                ..controls
            }
        )
        .unwrap(),
        st
    );
}

#[test]
fn a_step_allocates_nothing() {
    let (db, _, _, context) = audio_and_text();
    let index = MatchIndex::build(&db.data()).unwrap();
    for data in [db.data(), db.data().with_index(&index).unwrap()] {
        steps_allocate_nothing(&data, &context);
    }
}

fn steps_allocate_nothing(data: &MatchData, context: &[f32]) {
    let data = *data;
    let mut m = Matcher::new(&data);
    let capacity = m.scratch_capacity();
    let variants = [
        Controls::default(),
        Controls {
            allowed: Some(vec![1, 2, 3]),
            forbidden: vec![3],
            heights: vec![HeightConstraint {
                joint: 0,
                height: -1.0,
                above: true,
            }],
            candidate_rank: 1,
            ..Controls::default()
        },
        Controls {
            ablation: Ablation {
                phase: false,
                ..Ablation::default()
            },
            ..Controls::default()
        },
        Controls {
            ablation: Ablation {
                mismatched: true,
                ..Ablation::default()
            },
            ..Controls::default()
        },
    ];
    let mut st = smooth_tail(0);
    // One warm-up step, then none may allocate.
    let input = StepInput {
        audio_window: &QUERY,
        audio_features: None,
        text: Some(context),
        state: &st,
    };
    m.step(&data, &input, &variants[0]).unwrap();
    let before = allocations();
    for i in 0..40 {
        let controls = &variants[i % variants.len()];
        let text = if i % 3 == 0 { None } else { Some(context) };
        let input = StepInput {
            audio_window: &QUERY,
            audio_features: None,
            text,
            state: &st,
        };
        let choice = m.step(&data, &input, controls).unwrap();
        st = st.advance(&data, &choice).unwrap();
    }
    let after = allocations();
    assert_eq!(after - before, 0, "allocations during 40 steps");
    assert_eq!(m.scratch_capacity(), capacity);
}

fn input<'a>(window: &'a [u32], text: Option<&'a [f32]>, st: &'a State) -> StepInput<'a> {
    StepInput {
        audio_window: window,
        audio_features: None,
        text,
        state: st,
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let (db, _, _, _) = audio_and_text();
    let data = db.data();
    let mut m = Matcher::new(&data);
    let st = state(0);
    let controls = Controls::default();
    assert!(m
        .step(&data, &input(&[1, 2], None, &st), &controls)
        .is_err());
    assert!(m
        .step(&data, &input(&QUERY, Some(&[1.0, 0.0]), &st), &controls)
        .is_err());
    assert!(m
        .step(&data, &input(&QUERY, Some(&[0.0; 4]), &st), &controls)
        .is_err());
    assert!(m
        .step(&data, &input(&QUERY, None, &state(99)), &controls)
        .is_err());
    let no_velocity = MatchData::new(MatchParts {
        velocity_first: None,
        velocity_last: None,
        ..*data.parts()
    })
    .unwrap();
    let no_phase = Controls {
        ablation: Ablation {
            phase: false,
            ..Ablation::default()
        },
        ..Controls::default()
    };
    assert!(m
        .step(&no_velocity, &input(&QUERY, None, &st), &no_phase)
        .is_err());
    let truncated = MatchParts {
        has_step: &db.has_step[1..],
        ..*data.parts()
    };
    assert!(MatchData::new(truncated).is_err());
    let one_sided = MatchParts {
        velocity_last: None,
        ..*data.parts()
    };
    assert!(MatchData::new(one_sided).is_err());
}

#[test]
fn advance_keeps_the_last_code_and_the_last_frames_of_the_segment() {
    let (mut db, _, ft, context) = audio_and_text();
    for i in 0..STEP_FRAMES {
        db.set_phase(ft + i, on_circle(i as f32));
    }
    db.vel_last[2 * 7..2 * 8].copy_from_slice(&[3.0, 4.0]);
    let data = db.data();
    let mut m = Matcher::new(&data);
    // Without phase and with equal (zero) velocities the first text candidate wins its tie.
    let controls = Controls {
        ablation: Ablation {
            audio: false,
            phase: false,
            ..Ablation::default()
        },
        ..speech_only()
    };
    let st = state(0);
    let choice = m
        .step(&data, &input(&QUERY, Some(&context), &st), &controls)
        .unwrap();
    assert_eq!((choice.winner, choice.position), (Modality::Text, 4));
    let next = st.advance(&data, &choice).unwrap();
    assert_eq!(next.prev_code, choice.codes[3]);
    for (i, frame) in next.phase_tail.iter().enumerate() {
        assert_eq!(frame, &on_circle((STEP_FRAMES - 8 + i) as f32));
    }
    // The velocity of the segment's last position (4 + 3).
    assert_eq!(&next.velocity_tail[..2], &[3.0, 4.0]);
    assert_eq!(next.step, 1);
}

#[test]
fn the_mismatched_baseline_plays_seeded_random_segments() {
    let db = mixed();
    let data = db.data();
    let mut m = Matcher::new(&data);
    let controls = |seed| Controls {
        seed,
        ablation: Ablation {
            mismatched: true,
            ..Ablation::default()
        },
        ..Controls::default()
    };
    let mut positions = std::collections::BTreeSet::new();
    for seed in 0..32 {
        let st = state(0);
        let choice = m
            .step(&data, &input(&QUERY, None, &st), &controls(seed))
            .unwrap();
        assert_eq!(choice.winner, Modality::Random);
        assert!(choice.second.is_none());
        let again = m
            .step(&data, &input(&QUERY, None, &st), &controls(seed))
            .unwrap();
        assert_eq!(choice, again);
        positions.insert(choice.position);
    }
    assert!(positions.len() > 2, "positions {positions:?}");
}

#[test]
fn the_allocation_counter_counts() {
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 64]);
    assert!(
        allocations() > before,
        "a Vec of {} bytes was not counted",
        v.len()
    );
}
