//! The synthetic speaker follows its documented rules (docs/SYNTHETIC_SPEAKER.md), checked on
//! the files it writes: word times against the audio, gesture events against the motion.

mod skip;
mod synth_common;

use qpgesture::corpus::synth::{lexicon, Handedness};
use synth_common::*;

/// Word starts and ends agree with the audio's energy onsets and offsets within 20 ms. The
/// detector is independent of the generator's: 10 ms frames every 5 ms, a frame's centre counts
/// as sound when its RMS is within 40 dB of the word's loudest frame, searched between the
/// midpoints of the neighbouring pauses.
#[test]
fn word_times_match_audio_energy_onsets() {
    let mut checked = 0;
    for c in both() {
        checked += check_word_times(&takes(c)).0;
    }
    assert!(checked > 40, "only {checked} words");
}

/// Returns the number of words and the largest start and end errors (seconds).
fn check_word_times(takes: &[Take]) -> (usize, f64, f64) {
    let (mut checked, mut worst_start, mut worst_end) = (0, 0f64, 0f64);
    for t in takes {
        let hop = (t.rate / 200) as usize;
        let env = sliding_rms(&t.audio, 2 * hop, hop);
        // Frame k covers [k·hop, k·hop + 2·hop): its centre is (k + 1)·hop.
        let frame_t = |k: usize| (k + 1) as f64 * hop as f64 / f64::from(t.rate);
        let n = t.words.len();
        for (i, (text, start, end)) in t.words.iter().enumerate() {
            let before = if i == 0 { 0.0 } else { t.words[i - 1].2 };
            let after = if i + 1 == n {
                t.audio.len() as f64 / f64::from(t.rate)
            } else {
                t.words[i + 1].1
            };
            let lo = ((before + start) / 2.0 * 200.0) as usize;
            let hi = (((end + after) / 2.0 * 200.0) as usize).min(env.len());
            let seg = &env[lo..hi];
            let top = seg.iter().fold(0f32, |m, v| m.max(*v));
            let th = top * 10f32.powf(-40.0 / 20.0);
            let on = seg.iter().position(|v| *v >= th).expect("onset");
            let off = seg.iter().rposition(|v| *v >= th).expect("offset");
            let onset = frame_t(lo + on);
            let offset = frame_t(lo + off);
            assert!(
                (onset - start).abs() <= 0.020,
                "{}: {text:?} starts at {start}, audio onset {onset}",
                t.name
            );
            assert!(
                (offset - end).abs() <= 0.020,
                "{}: {text:?} ends at {end}, audio offset {offset}",
                t.name
            );
            worst_start = worst_start.max((onset - start).abs());
            worst_end = worst_end.max((offset - end).abs());
            checked += 1;
        }
    }
    (checked, worst_start, worst_end)
}

/// Sentences are separated by pauses, some longer than 0.5 s (clip boundaries), and words
/// never overlap.
#[test]
fn pauses_split_clips() {
    let long: usize = both().iter().map(|c| check_pauses(&takes(c))).sum();
    assert!(long >= 2, "{long} pauses over 0.5 s");
}

/// Returns the number of pauses over 0.5 s.
fn check_pauses(takes: &[Take]) -> usize {
    let mut long = 0;
    for t in takes {
        for w in t.words.windows(2) {
            let gap = w[1].1 - w[0].2;
            assert!(
                gap >= 0.04,
                "{}: {:?} and {:?} too close",
                t.name,
                w[0],
                w[1]
            );
            long += usize::from(gap > 0.5);
        }
    }
    long
}

/// Every keyword in the words has its own gesture (or is listed as skipped), the gesture is
/// the lexicon's, and its stroke overlaps the word and moves the limb.
#[test]
fn keyword_strokes_overlap_their_words() {
    let (mut performed, mut skipped) = (0, 0);
    for c in both() {
        let (p, s) = check_keywords(&takes(c));
        performed += p;
        skipped += s;
    }
    assert!(performed >= 8, "{performed} keyword gestures");
    assert!(
        skipped * 5 <= performed + skipped,
        "{skipped} of {performed} skipped"
    );
}

/// Returns the numbers of keyword gestures performed and skipped.
fn check_keywords(takes: &[Take]) -> (usize, usize) {
    let (mut performed, mut skipped) = (0, 0);
    for t in takes {
        let ev = events(t);
        let world = world_rotations(&t.motion);
        let sk = t.rules["skipped"].as_array().expect("skipped").clone();
        for (i, (text, start, end)) in t.words.iter().enumerate() {
            let Some(g) = lexicon::keyword(text) else {
                continue;
            };
            let e = ev
                .iter()
                .find(|e| e["kind"] == "keyword" && e["word_index"] == i);
            let Some(e) = e else {
                assert!(
                    sk.iter().any(|s| s["word_index"] == i),
                    "{}: keyword {text:?} has no gesture and is not listed as skipped",
                    t.name
                );
                skipped += 1;
                continue;
            };
            performed += 1;
            assert_eq!(e["gesture"], g.name(), "{}: {text:?}", t.name);
            assert_eq!(e["word"], text.as_str());
            let (a, b) = span(&e["phases"]["stroke"]);
            assert!(
                a < *end && b > *start,
                "{}: stroke {a}..{b} misses {text:?} {start}..{end}",
                t.name
            );
            // The limb really moves during the stroke: the fingertips by 3 cm, or the head by 3°.
            let (fa, fb) = ((a * 60.0).round() as usize, (b * 60.0).round() as usize);
            let fb = fb.min(world.len() - 1);
            let limb = e["limbs"][0].as_str().expect("limb");
            let moved = if limb == "head" {
                let j = t.motion.skeleton.find("Head").expect("head");
                (fa..=fb)
                    .map(|k| world[fa][j].angle_between(world[k][j]))
                    .fold(0.0, f64::max)
            } else {
                let hand = if limb == "left" {
                    "LeftHand"
                } else {
                    "RightHand"
                };
                let j = t.motion.skeleton.find(hand).expect("hand");
                let tips = end_positions(&t.motion, &world, j);
                (fa..=fb)
                    .map(|k| {
                        (0..3)
                            .map(|i| (tips[k][i] - tips[fa][i]).powi(2))
                            .sum::<f64>()
                            .sqrt()
                    })
                    .fold(0.0, f64::max)
            };
            assert!(
                moved > 3.0,
                "{}: {text:?} stroke moves the {limb} by {moved}",
                t.name
            );
        }
    }
    (performed, skipped)
}

/// Each beat's stroke is the fastest motion of the beating hand within the beat's span, and its
/// speed peak lies within 100 ms of the stressed syllable, which is an energy peak of its word.
#[test]
fn beat_speed_peaks_fall_on_stressed_syllables() {
    let mut beats = 0;
    for c in both() {
        beats += check_beats(&takes(c), c.manifest.style.handedness).0;
    }
    assert!(beats >= 8, "{beats} beats");
}

/// Returns the number of beats and the largest distance from speed peak to syllable (s).
fn check_beats(takes: &[Take], handedness: Handedness) -> (usize, f64) {
    let dominant = match handedness {
        Handedness::Left => "left",
        Handedness::Right => "right",
    };
    let (mut beats, mut worst) = (0, 0f64);
    for t in takes {
        let world = world_rotations(&t.motion);
        let words = t.rules["words"].as_array().expect("words").clone();
        let hop = (t.rate / 100) as usize;
        let env = envelope(&t.audio, hop);
        for e in events(t).iter().filter(|e| e["kind"] == "beat") {
            beats += 1;
            let limb = e["limbs"][0].as_str().expect("limb");
            assert_eq!(limb, dominant, "beats use the dominant hand");
            let hand = t
                .motion
                .skeleton
                .find(if limb == "left" {
                    "LeftHand"
                } else {
                    "RightHand"
                })
                .expect("hand");
            let time = e["time"].as_f64().expect("time");
            let (start, end) = (
                e["start"].as_f64().expect("start"),
                e["end"].as_f64().expect("end"),
            );
            let k0 = ((start * 60.0).ceil() as usize).max(1);
            let k1 = ((end * 60.0).floor() as usize).min(world.len() - 1);
            let (k, _) = (k0..=k1)
                .map(|k| (k, world[k - 1][hand].angle_between(world[k][hand])))
                .fold((k0, -1.0), |b, x| if x.1 > b.1 { x } else { b });
            let peak = (k as f64 - 0.5) / 60.0;
            assert!(
                (peak - time).abs() <= 0.1,
                "{}: beat on {} at {time}: speed peak at {peak}",
                t.name,
                e["word"]
            );
            worst = worst.max((peak - time).abs());
            // The syllable: inside its word, on a loud part of it.
            let w = &words[e["word_index"].as_u64().expect("index") as usize];
            let (ws, we) = (
                w["start"].as_f64().expect("s"),
                w["end"].as_f64().expect("e"),
            );
            let stress = w["stress"].as_f64().expect("stress");
            assert!((stress - time).abs() < 1e-6 && stress > ws && stress < we);
            let frame = |s: f64| ((s * 100.0) as usize).min(env.len() - 1);
            let top = env[frame(ws)..=frame(we)]
                .iter()
                .fold(0f32, |m, v| m.max(*v));
            let near = env[frame(stress - 0.03)..=frame(stress + 0.03)]
                .iter()
                .fold(0f32, |m, v| m.max(*v));
            assert!(
                near >= 0.25 * top,
                "{}: stress of {} at {stress} is not an energy peak",
                t.name,
                w["text"]
            );
        }
    }
    (beats, worst)
}

/// No joint turns by 6° or more between consecutive frames, and some joint always moves.
#[test]
fn motion_never_jumps_and_never_freezes() {
    for c in both() {
        check_no_jumps(&takes(c));
    }
}

/// Returns the largest per-frame rotation of any joint (degrees).
fn check_no_jumps(takes: &[Take]) -> f64 {
    let mut worst = 0f64;
    for t in takes {
        let frames = &t.motion.frames;
        for k in 1..frames.len() {
            let mut most = 0f64;
            for (j, (a, b)) in frames[k - 1]
                .rotations
                .iter()
                .zip(&frames[k].rotations)
                .enumerate()
            {
                let d = a.angle_between(*b);
                assert!(
                    d < 6.0,
                    "{}: {} turns {d}° at frame {k}",
                    t.name,
                    t.motion.skeleton.joints[j].name
                );
                most = most.max(d);
            }
            assert!(most > 1e-4, "{}: frame {k} repeats frame {}", t.name, k - 1);
            worst = worst.max(most);
        }
    }
    worst
}

/// The fingertips never enter the torso: the box |x| < 11, 0 < y < 50, −14 < z < 6 cm (spine
/// to chest surface, hips to collarbones) in the skeleton's frame.
#[test]
fn fingertips_stay_out_of_the_torso() {
    for c in both() {
        check_torso(&takes(c));
    }
}

fn check_torso(takes: &[Take]) {
    for t in takes {
        let world = world_rotations(&t.motion);
        for hand in ["RightHand", "LeftHand"] {
            let j = t.motion.skeleton.find(hand).expect("hand");
            for (k, p) in end_positions(&t.motion, &world, j).iter().enumerate() {
                let inside =
                    p[0].abs() < 11.0 && p[1] > 0.0 && p[1] < 50.0 && p[2] > -14.0 && p[2] < 6.0;
                assert!(
                    !inside,
                    "{}: {hand} tip inside the torso at frame {k}: {p:?}",
                    t.name
                );
            }
        }
    }
}

/// Phases follow each other without gaps, and gestures on the same limb never overlap.
#[test]
fn phases_are_ordered_and_limbs_never_double_booked() {
    for c in both() {
        check_phases(&takes(c));
    }
}

fn check_phases(takes: &[Take]) {
    for t in takes {
        let ev = events(t);
        for e in &ev {
            let p = &e["phases"];
            let (pa, pb) = span(&p["preparation"]);
            let (sa, sb) = span(&p["stroke"]);
            let (ha, hb) = span(&p["hold"]);
            assert!(
                pa < pb && pb == sa && sa < sb && sb == ha && ha <= hb,
                "{e}"
            );
            assert_eq!(e["start"].as_f64(), Some(pa));
            let time = e["time"].as_f64().expect("time");
            assert!(sa < time && time < sb, "{e}");
            match p["retraction"].as_array() {
                Some(r) => {
                    assert_eq!(r[0].as_f64(), Some(hb));
                    assert_eq!(r[1].as_f64(), e["end"].as_f64());
                }
                None => assert_eq!(e["end"].as_f64(), Some(hb)),
            }
        }
        for limb in ["right", "left", "head"] {
            let mut spans: Vec<(f64, f64)> = ev
                .iter()
                .filter_map(|e| {
                    let p = &e["limb_phases"][limb];
                    if p.is_null() {
                        return None;
                    }
                    let end = match p["retraction"].as_array() {
                        Some(_) => span(&p["retraction"]).1,
                        None => span(&p["hold"]).1,
                    };
                    Some((span(&p["preparation"]).0, end))
                })
                .collect();
            spans.sort_by(|a, b| a.0.total_cmp(&b.0));
            for w in spans.windows(2) {
                assert!(w[0].1 <= w[1].0 + 1e-6, "{}: {limb} {w:?}", t.name);
            }
        }
    }
}

/// Both hands gesture together: in most beats the other arm follows the dominant one (it is
/// listed in the event and its wrist travels at least 2 cm during the stroke), and the dominant
/// wrist always travels.
#[test]
fn both_hands_move_in_most_beats() {
    for c in both() {
        let (beats, both_hands) = check_beat_hands(&takes(c));
        assert!(
            both_hands * 10 >= beats * 6,
            "{both_hands} of {beats} beats with both hands"
        );
    }
}

/// Returns the numbers of beats and of beats in which both wrists travel.
fn check_beat_hands(takes: &[Take]) -> (usize, usize) {
    let (mut beats, mut both_hands) = (0, 0);
    for t in takes {
        let world = world_rotations(&t.motion);
        let wrist = |name: &str| {
            let j = t.motion.skeleton.find(name).expect("hand");
            joint_positions(&t.motion, &world, j)
        };
        let (right, left) = (wrist("RightHand"), wrist("LeftHand"));
        for e in events(t).iter().filter(|e| e["kind"] == "beat") {
            beats += 1;
            let (a, b) = span(&e["phases"]["stroke"]);
            let (fa, fb) = ((a * 60.0).round() as usize, (b * 60.0).round() as usize);
            let fb = fb.min(right.len() - 1);
            let travel = |p: &[[f64; 3]]| (fa..=fb).map(|k| dist(p[k], p[fa])).fold(0.0, f64::max);
            let (tr, tl) = (travel(&right), travel(&left));
            let limbs: Vec<&str> = e["limbs"]
                .as_array()
                .expect("limbs")
                .iter()
                .filter_map(|l| l.as_str())
                .collect();
            let dominant = if limbs[0] == "left" { tl } else { tr };
            assert!(
                dominant >= 2.0,
                "{}: beat on {} moves the dominant wrist {dominant} cm",
                t.name,
                e["word"]
            );
            both_hands += usize::from(limbs.len() == 2 && tr.min(tl) >= 2.0);
        }
    }
    (beats, both_hands)
}

/// The speaker is lively like a real one (by `qpgesture eval`'s liveliness measures, on the
/// evaluation's positions at 15 fps): wrist speed 35–65 cm/s on average (30–65 on the tests'
/// 12 s takes, a sixth of which is the lead-in and the tail), each wrist idle
/// (under 5 cm/s) less than 15 % of the time, both hands moving in at least 60 % of the time
/// either does, the head moving at least 4 cm/s, the wrists never more than 10 cm above the
/// Head joint, no repeated 1 s segment, and no frame step far above the motion's own.
#[test]
fn takes_are_lively_and_hands_stay_in_gesture_space() {
    for c in both() {
        for t in takes(c) {
            check_liveliness(&t, SHORT_TAKE_MIN_SPEED);
        }
    }
}

/// The lowest mean wrist speed (cm/s) of a 12 s take; 60 s takes reach 35.
const SHORT_TAKE_MIN_SPEED: f64 = 30.0;

fn check_liveliness(t: &Take, min_speed: f64) -> Liveliness {
    let l = liveliness(&t.motion);
    assert!(
        (min_speed..=65.0).contains(&l.wrist_speed_mean),
        "{}: {l:?}",
        t.name
    );
    assert!(
        l.idle_right < 0.15 && l.idle_left < 0.15,
        "{}: {l:?}",
        t.name
    );
    assert!(l.both_hands.is_some_and(|b| b >= 0.6), "{}: {l:?}", t.name);
    assert!(l.head_speed_mean >= 4.0, "{}: {l:?}", t.name);
    assert!(l.wrist_above_head_max <= 10.0, "{}: {l:?}", t.name);
    assert_eq!(l.repeated_segments, 0, "{}: {l:?}", t.name);
    assert!(l.step_max <= 2.0 * l.step_p99, "{}: {l:?}", t.name);
    l
}

/// All the checks on a corpus of any size, with the measured margins printed:
/// `QPGESTURE_SYNTH_CORPUS=DIR cargo test --release --test synth_rules -- --ignored --nocapture`.
#[test]
#[ignore = "needs a corpus directory in QPGESTURE_SYNTH_CORPUS"]
fn rules_hold_on_the_corpus_in_env() {
    let Some(dir) = std::env::var_os("QPGESTURE_SYNTH_CORPUS") else {
        skip::skip("QPGESTURE_SYNTH_CORPUS names no synth-corpus output directory");
        return;
    };
    let dir = std::path::PathBuf::from(dir);
    let m = read_json(&dir.join("corpus.json"));
    let handedness = if m["style"]["handedness"] == "left" {
        Handedness::Left
    } else {
        Handedness::Right
    };
    let takes: Vec<Take> = m["takes"]
        .as_array()
        .expect("takes")
        .iter()
        .map(|t| read_take(&dir, t["name"].as_str().expect("name")))
        .collect();
    let (words, ws, we) = check_word_times(&takes);
    let long = check_pauses(&takes);
    let (kw, skipped) = check_keywords(&takes);
    let (beats, peak) = check_beats(&takes, handedness);
    let jump = check_no_jumps(&takes);
    check_phases(&takes);
    check_torso(&takes);
    let (beat_count, both_hands) = check_beat_hands(&takes);
    let lively: Vec<Liveliness> = takes.iter().map(|t| check_liveliness(t, 35.0)).collect();
    let mean = |f: fn(&Liveliness) -> f64| lively.iter().map(f).sum::<f64>() / lively.len() as f64;
    println!(
        "both hands in {both_hands} of {beat_count} beats; per take on average: wrist speed \
         {:.1} cm/s, idle {:.1} % / {:.1} %, both hands {:.1} %, head {:.1} cm/s; highest wrist \
         {:.1} cm above the head",
        mean(|l| l.wrist_speed_mean),
        100.0 * mean(|l| l.idle_right),
        100.0 * mean(|l| l.idle_left),
        100.0 * mean(|l| l.both_hands.unwrap_or(0.0)),
        mean(|l| l.head_speed_mean),
        lively
            .iter()
            .map(|l| l.wrist_above_head_max)
            .fold(f64::NEG_INFINITY, f64::max)
    );
    println!(
        "{} takes, {words} words (worst start {:.1} ms, end {:.1} ms), {long} pauses > 0.5 s, \
         {kw} keyword gestures ({skipped} skipped), {beats} beats (worst peak {:.1} ms from the \
         syllable), largest per-frame joint rotation {jump:.2}°",
        takes.len(),
        ws * 1e3,
        we * 1e3,
        peak * 1e3
    );
}
