use super::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn config() -> PlanConfig {
    let audio: AudioParams = serde_json::from_value(serde_json::json!({
        "kind": "mel-pq", "sample_rate": 16000, "groups": [320, 320], "hop": 160,
        "receptive_field": 400, "token_rate": 100
    }))
    .expect("params");
    PlanConfig {
        settings: Settings::default(),
        audio,
    }
}

fn word(text: &str, start: f64, end: f64) -> Word {
    Word {
        text: text.into(),
        start,
        end,
    }
}

fn words() -> Vec<Word> {
    (0..40)
        .map(|i| {
            let s = 0.3 * i as f64;
            word(&format!("w{i}"), s, s + 0.2)
        })
        .collect()
}

/// Every step of `tokens` and `words`, fed in pieces cut by `rng` (all at once without one).
fn plan_all(
    tokens: &[u32],
    words: &[Word],
    frames: u64,
    rng: Option<&mut ChaCha8Rng>,
) -> Vec<PlannedStep> {
    let mut p = StepPlanner::new(config());
    let mut out = Vec::new();
    match rng {
        None => {
            for w in words {
                p.push_word(w.clone()).expect("word");
            }
            p.words_complete_until(f64::INFINITY);
            p.push_symbols(tokens).expect("tokens");
            while let Some(s) = p.next_ready().expect("plan") {
                out.push(s);
            }
        }
        Some(rng) => {
            let (mut t, mut w) = (0usize, 0usize);
            while t < tokens.len() {
                let n = rng.random_range(1..40).min(tokens.len() - t);
                p.push_symbols(&tokens[t..t + n]).expect("tokens");
                t += n;
                // Words up to a little past the audio so far.
                let now = t as f64 / 100.0 + 1.0;
                while w < words.len() && words[w].start < now {
                    p.push_word(words[w].clone()).expect("word");
                    w += 1;
                }
                p.words_complete_until(now);
                while let Some(s) = p.next_ready().expect("plan") {
                    out.push(s);
                }
            }
            for word in &words[w..] {
                p.push_word(word.clone()).expect("word");
            }
        }
    }
    p.finish(frames).expect("finish");
    while let Some(s) = p.next_ready().expect("plan") {
        out.push(s);
    }
    assert!(p.is_done());
    out
}

#[test]
fn pieces_give_the_steps_the_whole_gives() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let tokens: Vec<u32> = (0..1200).map(|_| rng.random_range(0..102_400)).collect();
    let frames = frames_for(12.0);
    let whole = plan_all(&tokens, &words(), frames, None);
    assert_eq!(whole.len() as u64, frames.div_ceil(32));
    for _ in 0..20 {
        assert_eq!(plan_all(&tokens, &words(), frames, Some(&mut rng)), whole);
    }
}

#[test]
fn a_step_samples_its_window_around_the_code_centre_and_clamps_at_the_end() {
    let tokens: Vec<u32> = (0..300).collect();
    let steps = plan_all(&tokens, &[], frames_for(3.0), None);
    // Step 1 is centred at 36 / 60 = 0.6 s; the default window has 16 tokens half a code apart,
    // reaching 3.75 codes (0.5 s) either side.
    let s = &steps[1];
    assert_eq!(s.first_frame, 32);
    assert!((s.centre - 0.6).abs() < 1e-12);
    let expected: Vec<u32> = (0..16)
        .map(|j| {
            let t = 0.6 + (f64::from(j) - 7.5) / 2.0 * 8.0 / 60.0;
            ((t * 16000.0 - 200.0) / 160.0).round().max(0.0) as u32
        })
        .collect();
    assert_eq!(s.audio_window, expected);
    // The first step reaches before the start: clamped to token 0.
    assert_eq!(steps[0].audio_window[0], 0);
    // The last step reaches past the last token: clamped to it.
    assert_eq!(
        *steps.last().expect("steps").audio_window.last().expect("w"),
        299
    );
    assert!(steps.iter().all(|s| s.context.is_none()));
}

#[test]
fn a_step_waits_for_its_audio_and_then_for_its_words() {
    let mut p = StepPlanner::new(config());
    // Step 0 (centre 4/60 s) needs tokens up to 0.6 s: about index 59.
    p.push_symbols(&[1; 55]).expect("tokens");
    assert!(!p.audio_ready());
    p.push_symbols(&[1; 10]).expect("tokens");
    assert!(p.audio_ready());
    // Its context reaches 4/60 + 0.5 s (the paper's radius); words are not known that far.
    let need = p.words_needed_until().expect("waits for words");
    assert!((need - (4.0 / 60.0 + 0.5)).abs() < 1e-12);
    assert!(p.next_ready().expect("plan").is_none());
    p.push_word(word("hello", 0.1, 0.3)).expect("word");
    p.words_complete_until(need + 0.01);
    let s = p.next_ready().expect("plan").expect("ready");
    assert_eq!(s.context.as_deref(), Some("hello"));
}

#[test]
fn a_late_step_can_go_ahead_without_its_words() {
    let mut p = StepPlanner::new(config());
    p.push_symbols(&[1; 100]).expect("tokens");
    assert!(p.next_ready().expect("plan").is_none());
    let s = p
        .next_without_waiting()
        .expect("plan")
        .expect("audio is there");
    assert_eq!(s.index, 0);
    assert_eq!(s.context, None);
}

#[test]
fn bad_words_are_refused_with_a_reason() {
    let mut p = StepPlanner::new(config());
    assert!(p.push_word(word("a", f64::NAN, 1.0)).is_err());
    assert!(p.push_word(word("a", -1.0, 1.0)).is_err());
    assert!(p.push_word(word("a", 2.0, 1.0)).is_err());
    p.push_word(word("a", 2.0, 2.5)).expect("word");
    let e = p.push_word(word("b", 1.0, 1.5)).expect_err("out of order");
    assert!(e.to_string().contains("in order"), "{e}");
    p.words_complete_until(5.0);
    assert!(p.push_word(word("c", 4.0, 4.5)).is_err());
    p.push_word(word("d", 5.0, 5.5)).expect("after the mark");
}

#[test]
fn the_end_needs_audio_and_refuses_more() {
    let mut p = StepPlanner::new(config());
    assert!(p.finish(10).is_err());
    p.push_symbols(&[1, 2, 3]).expect("tokens");
    p.finish(10).expect("finish");
    assert_eq!(p.total_steps(), Some(1));
    assert!(p.push_symbols(&[4]).is_err());
    assert!(p.push_word(word("late", 0.0, 0.1)).is_err());
}

#[test]
fn old_tokens_and_words_are_forgotten() {
    let mut p = StepPlanner::new(config());
    p.words_complete_until(f64::INFINITY);
    for _ in 0..100 {
        p.push_symbols(&[7; 100]).expect("tokens");
        while p.next_ready().expect("plan").is_some() {}
    }
    // 100 s of tokens, but only about one window (a little over 1 s) is kept.
    assert!(p.symbols.len() < 200, "{} tokens kept", p.symbols.len());
}
