//! One full matching step on a synthetic 4-hour database of the paper's sizes:
//! 108,000 code positions in clips of 20–80, 512 codes, 384-d text over deduplicated sentences,
//! 16-d phase per frame, 135-d signatures, and audio windows laid out as
//! `QPGESTURE_BENCH_AUDIO` says ([`AudioLayout`]): `default` (the default database's 16 tokens
//! half a code apart, over 16 × 16 folded symbols) or `paper` (the authors' 9 code-centre tokens
//! over 320 × 320 = 102,400 symbols).
//! `QPGESTURE_BENCH_HOURS=H` (default 4) generates H hours instead: 27,000 positions per hour,
//! the clips and the distinct sentences growing with it, everything else as at 4 hours; each size
//! is deterministic, and 4 hours is the database of docs/PERFORMANCE.md's matching figures.
//!
//! The matcher runs on the data as `Database::match_data` hands it out: with the
//! [`MatchIndex`] (sliding audio index, compact text) built once. Before timing, the first 100
//! steps of each variant are checked to choose what the plain data (no index) chooses.
//!
//! Besides criterion's estimates it times 2,000 single steps itself (a stream advancing through
//! varied queries) and prints p50 / p99 per step for the full step (audio + text + phase, the
//! default controls), audio only and text only. The matcher is single-threaded: one core.
//! `QPGESTURE_BENCH_STEPS=N` times N steps instead; `QPGESTURE_BENCH_PLAIN=1` also times the
//! plain data (the path without an index), for a before/after in one run.
//!
//! With `QPGESTURE_BENCH_EXPORT=DIR` (layout `paper` only) it writes the database, the queries, the states the stream
//! passed through, Rust's choices and its timings to DIR as `.npy` / JSON, for
//! `bench/authors_loop.py` (see bench/README.md). `bash bench/run_step_comparison.sh` runs both.
//!
//! With `QPGESTURE_BENCH_JSON=FILE` it also writes what it printed as one JSON object (the
//! database's counts, generation and index times, memory, every timing), for
//! `scripts/performance.sh`.
//!
//! Run: `cargo bench --bench matching_step` (`-- NAME` runs criterion only on the variants whose
//! name contains NAME; `-- none` skips it).

use criterion::Criterion;
use qpgesture::database::{DEFAULT_SAMPLES_PER_CODE, DEFAULT_WINDOW_SAMPLES};
use qpgesture::matching::matcher::{
    pose_order_table, Ablation, Controls, MatchData, MatchIndex, MatchParts, Matcher, Modality,
    State, StepChoice, StepInput, CODE_FRAMES, NO_SENTENCE, PHASE_DIM, STEP_CODES,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::io::Write;
use std::path::Path;
use std::time::{Duration, Instant};

/// Code positions per hour of motion: 60 fps, 8 frames a code.
const POSITIONS_PER_HOUR: f64 = 3600.0 * 60.0 / CODE_FRAMES as f64;
/// The default size, in hours: the database of bench/README.md.
const DEFAULT_HOURS: f64 = 4.0;
const CODES: usize = 512;
const TEXT_DIM: usize = 384;
const JOINTS: usize = 45;
const SIGNATURE_DIM: usize = JOINTS * 3;
const TOPICS: usize = 64;
const COMMON_SENTENCES: usize = 2_000;
const QUERIES: usize = 256;
const TIMED_STEPS: usize = 2_000;

/// How the audio windows are laid out.
#[derive(Debug, Clone, Copy)]
struct AudioLayout {
    name: &'static str,
    /// Symbols per window.
    window: usize,
    /// Symbols between the windows of neighbouring positions (tokens a code).
    shift: usize,
    /// Codes per token group.
    group: u32,
}

impl AudioLayout {
    /// The layout of a database `build-db` writes with the default quantizer (16 × 16).
    const DEFAULT: AudioLayout = AudioLayout {
        name: "default",
        window: DEFAULT_WINDOW_SAMPLES,
        shift: DEFAULT_SAMPLES_PER_CODE,
        group: 16,
    };
    const PAPER: AudioLayout = AudioLayout {
        name: "paper",
        window: 9,
        shift: 1,
        group: 320,
    };

    fn from_env() -> AudioLayout {
        match std::env::var("QPGESTURE_BENCH_AUDIO").as_deref() {
            Err(_) | Ok("default") => AudioLayout::DEFAULT,
            Ok("paper") => AudioLayout::PAPER,
            Ok(other) => panic!("QPGESTURE_BENCH_AUDIO must be default or paper, not {other:?}"),
        }
    }
}

/// A draw from a Zipf-like law over `0..n` (weight 1 / (i + 1)^s), by inverse CDF.
struct Zipf {
    cdf: Vec<f64>,
}

impl Zipf {
    fn new(n: usize, s: f64) -> Zipf {
        let mut acc = 0.0;
        let mut cdf: Vec<f64> = (0..n)
            .map(|i| {
                acc += 1.0 / ((i + 1) as f64).powf(s);
                acc
            })
            .collect();
        for x in &mut cdf {
            *x /= acc;
        }
        Zipf { cdf }
    }
    fn sample(&self, rng: &mut ChaCha8Rng) -> usize {
        let u: f64 = rng.random();
        self.cdf.partition_point(|&c| c < u).min(self.cdf.len() - 1)
    }
}

/// Roughly normal noise (sum of four uniforms, centred).
fn noise(rng: &mut ChaCha8Rng) -> f32 {
    (0..4).map(|_| rng.random::<f32>()).sum::<f32>() - 2.0
}

/// Audio symbols: each group's index drawn from a Zipf law over a shuffled group (skewed, as
/// real token usage is), folded `g0 · group + g1`; with probability 0.2 the previous symbol
/// repeats (slow speech, silence).
struct Tokens {
    zipf: Zipf,
    group: u32,
    perm0: Vec<u32>,
    perm1: Vec<u32>,
}

impl Tokens {
    /// The law, from its own seed (the database and the queries share it).
    fn new(group: u32) -> Tokens {
        let rng = &mut ChaCha8Rng::seed_from_u64(320);
        let perm = |rng: &mut ChaCha8Rng| {
            let mut p: Vec<u32> = (0..group).collect();
            for i in (1..p.len()).rev() {
                p.swap(i, rng.random_range(0..=i));
            }
            p
        };
        let perm0 = perm(rng);
        let perm1 = perm(rng);
        Tokens {
            zipf: Zipf::new(group as usize, 1.0),
            group,
            perm0,
            perm1,
        }
    }
    /// A token stream of `len` symbols.
    fn stream(&self, rng: &mut ChaCha8Rng, len: usize) -> Vec<u32> {
        let mut out: Vec<u32> = Vec::with_capacity(len);
        for _ in 0..len {
            let repeat = rng.random::<f32>() < 0.2;
            let s = match out.last() {
                Some(&last) if repeat => last,
                _ => {
                    let g0 = self.perm0[self.zipf.sample(rng)];
                    let g1 = self.perm1[self.zipf.sample(rng)];
                    g0 * self.group + g1
                }
            };
            out.push(s);
        }
        out
    }
}

/// Text embeddings: a topic centroid plus noise, L2-normalised (MiniLM-like: sentences of one
/// topic are close, all share some direction).
fn embedding(rng: &mut ChaCha8Rng, topics: &[f32], out: &mut [f32]) {
    let t = rng.random_range(0..TOPICS);
    let centre = &topics[t * TEXT_DIM..(t + 1) * TEXT_DIM];
    for (o, &c) in out.iter_mut().zip(centre) {
        *o = c + 0.8 * noise(rng);
    }
    let n = out.iter().map(|x| x * x).sum::<f32>().sqrt();
    for o in out.iter_mut() {
        *o /= n;
    }
}

/// The synthetic database, owned; [`Db::parts`] lends it to the matcher.
struct Db {
    codes: Vec<u32>,
    clips: Vec<u32>,
    has_step: Vec<u8>,
    audio: AudioLayout,
    audio_windows: Vec<u32>,
    sentences: Vec<u32>,
    sentence_embeddings: Vec<f32>,
    first_frames: Vec<u32>,
    phase: Vec<f32>,
    signatures: Vec<f32>,
    pose_order: Vec<u16>,
    frequency: Vec<f32>,
    joint_heights: Vec<f32>,
    clip_count: usize,
    /// The text topic centroids (TOPICS × 384), for queries from the same law.
    topics: Vec<f32>,
}

/// The test speech of one step.
struct Query {
    audio: Vec<u32>,
    text: Vec<f32>,
}

/// Generation of `positions` positions (108,000 for 4 hours), deterministic from seed 2023
/// (documented in bench/README.md):
/// 1. Clips of 20–80 positions (uniform) until `positions` (a short remainder joins the
///    last clip).
/// 2. Codes: per clip a walk that stays on its code with probability 0.3 and otherwise draws
///    from a Zipf law (s = 0.8) over the shuffled 512 codes; frequencies are the code counts.
/// 3. Audio: per clip a token stream of `shift` symbols a position ([`Tokens`]); the window of
///    position p is the stream from `shift·p` on, `window` symbols, as the builder slides it.
/// 4. Text: per position no words with probability 0.05; else the previous position's sentence
///    with probability 0.6; else one of 2,000 common sentences (Zipf, s = 1) with probability
///    0.25, else a new sentence. Embeddings as [`embedding`].
/// 5. Phase: per clip and channel an amplitude (0.2–1.2, slowly varying) and a frequency
///    (0.5–3 Hz at 60 fps); frame values A·sin(2πS), A·cos(2πS).
/// 6. Signatures: 45 joints × 3, a rest pose plus per-code offsets; joint heights are the y's.
fn database(positions: usize, audio: AudioLayout) -> Db {
    let mut rng = ChaCha8Rng::seed_from_u64(2023);
    // 1.
    let mut lengths = Vec::new();
    let mut total = 0;
    while total < positions {
        let len = rng.random_range(20..=80).min(positions - total);
        if len < 20 && !lengths.is_empty() {
            *lengths.last_mut().expect("a clip") += len;
        } else {
            lengths.push(len);
        }
        total += len;
    }
    // 2.
    let mut code_perm: Vec<u32> = (0..CODES as u32).collect();
    for i in (1..CODES).rev() {
        code_perm.swap(i, rng.random_range(0..=i));
    }
    let code_zipf = Zipf::new(CODES, 0.8);
    let tokens = Tokens::new(audio.group);
    let sentence_zipf = Zipf::new(COMMON_SENTENCES, 1.0);
    let topics: Vec<f32> = (0..TOPICS * TEXT_DIM).map(|_| noise(&mut rng)).collect();

    let mut db = Db {
        codes: Vec::with_capacity(positions),
        clips: Vec::with_capacity(positions),
        has_step: Vec::with_capacity(positions),
        audio,
        audio_windows: Vec::with_capacity(positions * audio.window),
        sentences: Vec::with_capacity(positions),
        sentence_embeddings: Vec::new(),
        first_frames: Vec::with_capacity(positions),
        phase: Vec::with_capacity(positions * CODE_FRAMES * PHASE_DIM),
        signatures: Vec::new(),
        pose_order: Vec::new(),
        frequency: Vec::new(),
        joint_heights: Vec::new(),
        clip_count: lengths.len(),
        topics: topics.clone(),
    };
    let mut sentence_count = 0u32;
    let mut common_ids = vec![NO_SENTENCE; COMMON_SENTENCES];
    let mut new_sentence = |db: &mut Db, rng: &mut ChaCha8Rng| {
        let at = db.sentence_embeddings.len();
        db.sentence_embeddings.resize(at + TEXT_DIM, 0.0);
        embedding(rng, &topics, &mut db.sentence_embeddings[at..]);
        sentence_count += 1;
        sentence_count - 1
    };
    for (clip, &len) in lengths.iter().enumerate() {
        let mut code = code_perm[code_zipf.sample(&mut rng)];
        let stream = tokens.stream(&mut rng, audio.shift * len + audio.window - audio.shift);
        let mut sentence = NO_SENTENCE;
        for i in 0..len {
            if i > 0 && rng.random::<f32>() >= 0.3 {
                code = code_perm[code_zipf.sample(&mut rng)];
            }
            db.first_frames.push((db.codes.len() * CODE_FRAMES) as u32);
            db.codes.push(code);
            db.clips.push(clip as u32);
            db.has_step.push(u8::from(i + STEP_CODES <= len));
            let at = audio.shift * i;
            db.audio_windows
                .extend_from_slice(&stream[at..at + audio.window]);
            let u: f32 = rng.random();
            sentence = if u < 0.05 {
                NO_SENTENCE
            } else if sentence != NO_SENTENCE && u < 0.05 + 0.6 {
                sentence
            } else if rng.random::<f32>() < 0.25 {
                let k = sentence_zipf.sample(&mut rng);
                if common_ids[k] == NO_SENTENCE {
                    common_ids[k] = new_sentence(&mut db, &mut rng);
                }
                common_ids[k]
            } else {
                new_sentence(&mut db, &mut rng)
            };
            db.sentences.push(sentence);
        }
        // 5.
        let channels: Vec<(f32, f32, f32)> = (0..PHASE_DIM / 2)
            .map(|_| {
                (
                    rng.random_range(0.2..1.2f32),
                    rng.random_range(0.5..3.0f32) / 60.0,
                    rng.random::<f32>(),
                )
            })
            .collect();
        for f in 0..len * CODE_FRAMES {
            for &(a, freq, s0) in &channels {
                let amp = a * (1.0 + 0.3 * (f as f32 * 0.01).sin());
                let s = s0 + freq * f as f32;
                let angle = std::f32::consts::TAU * s;
                db.phase.push(amp * angle.sin());
                db.phase.push(amp * angle.cos());
            }
        }
    }
    // 6.
    let rest: Vec<f32> = (0..SIGNATURE_DIM).map(|_| noise(&mut rng)).collect();
    for _ in 0..CODES {
        db.signatures
            .extend(rest.iter().map(|&r| r + 0.3 * noise(&mut rng)));
    }
    db.joint_heights = (0..CODES * JOINTS)
        .map(|i| db.signatures[(i / JOINTS) * SIGNATURE_DIM + (i % JOINTS) * 3 + 1])
        .collect();
    db.pose_order = pose_order_table(&db.signatures, SIGNATURE_DIM).expect("pose order");
    let mut counts = vec![0u32; CODES];
    for &c in &db.codes {
        counts[c as usize] += 1;
    }
    db.frequency = counts
        .iter()
        .map(|&n| n as f32 / positions as f32)
        .collect();
    db
}

/// Test speech from the same laws as the database (a fresh stream and fresh sentences).
fn queries(db: &Db) -> Vec<Query> {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let tokens = Tokens::new(db.audio.group);
    let topics = &db.topics;
    (0..QUERIES)
        .map(|_| {
            let audio = tokens.stream(&mut rng, db.audio.window);
            let mut text = vec![0.0; TEXT_DIM];
            embedding(&mut rng, topics, &mut text);
            Query { audio, text }
        })
        .collect()
}

impl Db {
    fn parts(&self) -> MatchParts<'_> {
        MatchParts {
            codebook_size: CODES,
            window: self.audio.window,
            codes: &self.codes,
            clips: &self.clips,
            has_step: &self.has_step,
            audio_windows: &self.audio_windows,
            audio_features: None,
            audio_feature_dim: 0,
            sentences: &self.sentences,
            sentence_embeddings: &self.sentence_embeddings,
            text_dim: TEXT_DIM,
            first_frames: &self.first_frames,
            phase: &self.phase,
            velocity_first: None,
            velocity_last: None,
            velocity_dim: 0,
            signatures: &self.signatures,
            signature_dim: SIGNATURE_DIM,
            pose_order: &self.pose_order,
            frequency: &self.frequency,
            joint_heights: &self.joint_heights,
            joints: JOINTS,
        }
    }
}

/// A stream of steps: query `i % QUERIES` after the state the previous step left.
struct Stream<'a> {
    data: &'a MatchData<'a>,
    queries: &'a [Query],
    matcher: Matcher,
    state: State,
    next: usize,
    text: bool,
}

impl<'a> Stream<'a> {
    fn new(data: &'a MatchData<'a>, queries: &'a [Query], controls: &Controls) -> Stream<'a> {
        Stream {
            data,
            queries,
            matcher: Matcher::new(data),
            state: State::initial(data, controls).expect("initial state"),
            next: 0,
            text: controls.ablation.text,
        }
    }
    /// One step; returns the state it started from and the choice.
    fn step(&mut self, controls: &Controls) -> (State, StepChoice) {
        let q = &self.queries[self.next % self.queries.len()];
        self.next += 1;
        let input = StepInput {
            audio_window: &q.audio,
            audio_features: None,
            text: self.text.then_some(q.text.as_slice()),
            state: &self.state,
        };
        let choice = self
            .matcher
            .step(self.data, &input, controls)
            .expect("step");
        let before = self.state;
        self.state = self.state.advance(self.data, &choice).expect("advance");
        (before, choice)
    }
}

struct Timing {
    p50_us: f64,
    p99_us: f64,
    max_us: f64,
    mean_us: f64,
}

/// Times `steps` single steps of a fresh stream (after 50 untimed ones).
fn time_steps(data: &MatchData, queries: &[Query], controls: &Controls, steps: usize) -> Timing {
    let mut stream = Stream::new(data, queries, controls);
    for _ in 0..50.min(steps) {
        black_box(stream.step(controls));
    }
    let mut times: Vec<f64> = (0..steps)
        .map(|_| {
            let t = Instant::now();
            black_box(stream.step(controls));
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let at = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
    Timing {
        p50_us: at(0.5),
        p99_us: at(0.99),
        max_us: times[times.len() - 1],
        mean_us: times.iter().sum::<f64>() / times.len() as f64,
    }
}

/// `steps` steps of a stream over `plain` and of one over `indexed` choose the same.
fn same_choices(
    plain: &MatchData,
    indexed: &MatchData,
    queries: &[Query],
    controls: &Controls,
    steps: usize,
) {
    let mut a = Stream::new(plain, queries, controls);
    let mut b = Stream::new(indexed, queries, controls);
    for i in 0..steps {
        assert_eq!(a.step(controls), b.step(controls), "step {i}");
    }
}

fn controls_for(variant: &str) -> Controls {
    let ablation = match variant {
        "full" => Ablation::default(),
        "audio_only" => Ablation {
            text: false,
            ..Ablation::default()
        },
        "text_only" => Ablation {
            audio: false,
            ..Ablation::default()
        },
        _ => unreachable!(),
    };
    Controls {
        ablation,
        ..Controls::default()
    }
}

const VARIANTS: [&str; 3] = ["full", "audio_only", "text_only"];

fn write_npy(dir: &Path, name: &str, descr: &str, shape: &[usize], bytes: &[u8]) {
    let shape = match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(dir.join(format!("{name}.npy"))).expect("create .npy"),
    );
    f.write_all(b"\x93NUMPY\x01\x00").expect("write");
    f.write_all(&(header.len() as u16).to_le_bytes())
        .expect("write");
    f.write_all(header.as_bytes()).expect("write");
    f.write_all(bytes).expect("write");
}

fn u32s(x: &[u32]) -> Vec<u8> {
    x.iter().flat_map(|v| v.to_le_bytes()).collect()
}
fn f32s(x: &[f32]) -> Vec<u8> {
    x.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// The database, the queries of the first `QUERIES` full steps with the states they started
/// from, and Rust's choices, for bench/authors_loop.py.
fn export(dir: &Path, db: &Db, data: &MatchData, queries: &[Query]) {
    std::fs::create_dir_all(dir).expect("export folder");
    let p = db.codes.len();
    let s = db.sentence_embeddings.len() / TEXT_DIM;
    let f = db.phase.len() / PHASE_DIM;
    write_npy(dir, "codes", "<u4", &[p], &u32s(&db.codes));
    write_npy(dir, "clips", "<u4", &[p], &u32s(&db.clips));
    write_npy(dir, "has_step", "|u1", &[p], &db.has_step);
    write_npy(
        dir,
        "audio_windows",
        "<u4",
        &[p, db.audio.window],
        &u32s(&db.audio_windows),
    );
    write_npy(dir, "sentences", "<u4", &[p], &u32s(&db.sentences));
    write_npy(
        dir,
        "sentence_embeddings",
        "<f4",
        &[s, TEXT_DIM],
        &f32s(&db.sentence_embeddings),
    );
    write_npy(dir, "first_frames", "<u4", &[p], &u32s(&db.first_frames));
    write_npy(dir, "phase", "<f4", &[f, PHASE_DIM], &f32s(&db.phase));
    write_npy(
        dir,
        "signatures",
        "<f4",
        &[CODES, SIGNATURE_DIM],
        &f32s(&db.signatures),
    );
    write_npy(dir, "frequency", "<f4", &[CODES], &f32s(&db.frequency));

    let controls = controls_for("full");
    let mut stream = Stream::new(data, queries, &controls);
    let (mut prev, mut tails, mut chosen, mut winners) = (vec![], vec![], vec![], vec![]);
    for _ in 0..QUERIES {
        let (state, choice) = stream.step(&controls);
        prev.push(state.prev_code);
        tails.extend(state.phase_tail.iter().flatten());
        chosen.extend_from_slice(&choice.codes);
        winners.push(u8::from(choice.winner == Modality::Text));
    }
    let audio: Vec<u32> = queries.iter().flat_map(|q| q.audio.clone()).collect();
    let text: Vec<f32> = queries.iter().flat_map(|q| q.text.clone()).collect();
    write_npy(
        dir,
        "q_audio",
        "<u4",
        &[QUERIES, db.audio.window],
        &u32s(&audio),
    );
    write_npy(dir, "q_text", "<f4", &[QUERIES, TEXT_DIM], &f32s(&text));
    write_npy(dir, "q_prev", "<u4", &[QUERIES], &u32s(&prev));
    write_npy(
        dir,
        "q_phase",
        "<f4",
        &[QUERIES, 8, PHASE_DIM],
        &f32s(&tails),
    );
    write_npy(
        dir,
        "rust_codes",
        "<u4",
        &[QUERIES, STEP_CODES],
        &u32s(&chosen),
    );
    write_npy(dir, "rust_text_won", "|u1", &[QUERIES], &winners);
}

/// This process's `VmRSS` and `VmHWM` from /proc/self/status, in kB (0 where unavailable).
fn memory_kb() -> (u64, u64) {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .unwrap_or(0)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

/// The size asked for by `QPGESTURE_BENCH_HOURS` (default 4 h), and its positions.
fn size() -> (f64, usize) {
    let hours = match std::env::var("QPGESTURE_BENCH_HOURS") {
        Ok(h) => match h.parse::<f64>() {
            Ok(h) if h > 0.0 && h <= 1000.0 => h,
            _ => panic!("QPGESTURE_BENCH_HOURS must be a number of hours in (0, 1000], not {h:?}"),
        },
        Err(_) => DEFAULT_HOURS,
    };
    (hours, (hours * POSITIONS_PER_HOUR).round() as usize)
}

fn timing_json(tm: &Timing, steps: usize) -> serde_json::Value {
    serde_json::json!({
        "p50_us": tm.p50_us, "p99_us": tm.p99_us, "max_us": tm.max_us, "mean_us": tm.mean_us,
        "steps": steps,
    })
}

fn main() {
    // `cargo bench` passes --bench; `cargo test --benches` does not: then run a few steps
    // without timing anything.
    let benching = std::env::args().any(|a| a == "--bench");
    let (hours, positions) = size();
    let audio = AudioLayout::from_env();
    let t = Instant::now();
    let db = database(positions, audio);
    let plain = MatchData::new(db.parts()).expect("match data");
    let built = t.elapsed().as_secs_f64();
    // What `Database::match_data` hands out: the sliding audio index and the compact text,
    // built and checked once per database.
    let (rss_before_index, _) = memory_kb();
    let t_index = Instant::now();
    let index = MatchIndex::build(&plain).expect("match index");
    let index_s = t_index.elapsed().as_secs_f64();
    let (rss_after_index, _) = memory_kb();
    let t_check = Instant::now();
    let data = plain.with_index(&index).expect("indexed match data");
    let check_s = t_check.elapsed().as_secs_f64();
    // The compact text's own arrays (the bulk of the index; the audio index's are private).
    let compact_text_bytes = index.text.codes.len()
        + 4 * (index.text.scales.len() + index.text.residual_norms.len() + index.text.norms.len());
    let queries = queries(&db);
    let sentences = db.sentence_embeddings.len() / TEXT_DIM;
    let with_words = db.sentences.iter().filter(|&&s| s != NO_SENTENCE).count();
    let codes_used = db.frequency.iter().filter(|&&f| f > 0.0).count();
    let frame_hours = data.frame_count() as f64 / 60.0 / 3600.0;
    println!(
        "synthetic database: {positions} positions in {} clips, {} frames ({frame_hours:.2} h at \
         60 fps), {codes_used} of {CODES} codes used, {sentences} distinct sentences, {with_words} \
         positions with words; audio layout {} ({} symbols a window, {} a position); built in \
         {built:.1} s; matcher index built in {index_s:.2} s, checked in {check_s:.2} s",
        db.clip_count,
        data.frame_count(),
        audio.name,
        audio.window,
        audio.shift,
    );
    println!(
        "memory: RSS {:.1} MB before the index, {:.1} MB after (+{:.1} MB); compact text {:.1} MB",
        rss_before_index as f64 / 1e3,
        rss_after_index as f64 / 1e3,
        (rss_after_index as f64 - rss_before_index as f64) / 1e3,
        compact_text_bytes as f64 / 1e6,
    );
    if !benching {
        for v in VARIANTS {
            same_choices(&plain, &data, &queries, &controls_for(v), 3);
        }
        return;
    }
    // The indexed steps choose what the plain ones choose (src/matching/matcher/fast_path_tests.rs
    // checks this on small databases; here on this one).
    let t_same = Instant::now();
    for v in VARIANTS {
        same_choices(&plain, &data, &queries, &controls_for(v), 100);
    }
    println!(
        "the indexed and the plain step chose the same over 100 steps of each variant ({:.1} s)",
        t_same.elapsed().as_secs_f64()
    );
    let steps = std::env::var("QPGESTURE_BENCH_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(TIMED_STEPS);
    let mut plain_json = serde_json::Map::new();
    if std::env::var_os("QPGESTURE_BENCH_PLAIN").is_some() {
        for v in VARIANTS {
            let tm = time_steps(&plain, &queries, &controls_for(v), steps);
            println!(
                "RUST plain step {v:<10} over {steps} steps: p50 {:.1} µs  p99 {:.1} µs  max {:.1} µs  \
                 mean {:.1} µs",
                tm.p50_us, tm.p99_us, tm.max_us, tm.mean_us
            );
            plain_json.insert(v.to_string(), timing_json(&tm, steps));
        }
    }
    let export_dir = std::env::var_os("QPGESTURE_BENCH_EXPORT");
    if let Some(dir) = &export_dir {
        assert!(
            audio.name == "paper",
            "QPGESTURE_BENCH_EXPORT is for bench/authors_loop.py, which reads the authors' \
             layout: set QPGESTURE_BENCH_AUDIO=paper"
        );
        export(Path::new(dir), &db, &data, &queries);
        println!("exported to {}", Path::new(dir).display());
    }

    let mut json = Vec::new();
    let mut indexed = serde_json::Map::new();
    for v in VARIANTS {
        let tm = time_steps(&data, &queries, &controls_for(v), steps);
        println!(
            "RUST step {v:<10} over {steps} steps: p50 {:.1} µs  p99 {:.1} µs  max {:.1} µs  \
             mean {:.1} µs",
            tm.p50_us, tm.p99_us, tm.max_us, tm.mean_us
        );
        json.push(format!(
            "\"{v}\": {{\"p50_us\": {:.2}, \"p99_us\": {:.2}, \"max_us\": {:.2}, \"mean_us\": {:.2}, \
             \"steps\": {steps}}}",
            tm.p50_us, tm.p99_us, tm.max_us, tm.mean_us
        ));
        indexed.insert(v.to_string(), timing_json(&tm, steps));
    }
    if let Some(dir) = &export_dir {
        std::fs::write(
            Path::new(dir).join("rust_timings.json"),
            format!("{{{}}}\n", json.join(", ")),
        )
        .expect("write timings");
    }
    let (rss_end, hwm_end) = memory_kb();
    println!(
        "memory: RSS {:.1} MB, peak (VmHWM) {:.1} MB",
        rss_end as f64 / 1e3,
        hwm_end as f64 / 1e3
    );

    if let Some(path) = std::env::var_os("QPGESTURE_BENCH_JSON") {
        let summary = serde_json::json!({
            "hours": hours,
            "positions": positions,
            "audio_layout": audio.name,
            "audio_window": audio.window,
            "clips": db.clip_count,
            "frames": data.frame_count(),
            "frame_hours": frame_hours,
            "codes_used": codes_used,
            "sentences": sentences,
            "positions_with_words": with_words,
            "generate_s": built,
            "index_build_s": index_s,
            "index_check_s": check_s,
            "compact_text_bytes": compact_text_bytes,
            "rss_before_index_kb": rss_before_index,
            "rss_after_index_kb": rss_after_index,
            "rss_end_kb": rss_end,
            "vmhwm_kb": hwm_end,
            "steps": steps,
            "indexed": indexed,
            "plain": plain_json,
        });
        let text = serde_json::to_string_pretty(&summary).expect("summary JSON");
        std::fs::write(&path, text + "\n").expect("write the summary JSON");
        println!("summary written to {}", Path::new(&path).display());
    }

    let mut c = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4))
        .sample_size(20)
        .configure_from_args();
    // The default size keeps the group name of the earlier runs.
    let group_name = if hours == DEFAULT_HOURS {
        "matching_step_4h_108k".to_string()
    } else {
        format!("matching_step_{hours}h_{positions}")
    };
    let mut group = c.benchmark_group(group_name);
    for v in VARIANTS {
        let controls = controls_for(v);
        let mut stream = Stream::new(&data, &queries, &controls);
        group.bench_function(v, |b| b.iter(|| black_box(stream.step(&controls))));
    }
    group.finish();
    c.final_summary();
}
