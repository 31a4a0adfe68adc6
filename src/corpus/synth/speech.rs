//! A take's speech: sentences spoken word by word by espeak-ng, trimmed by energy and laid out
//! with controlled pauses, so that every word's start and end are known to the sample.
//!
//! Each word is synthesised on its own (with `,` after it, or `.`/`?` at the end of a sentence,
//! for the intonation), its leading and trailing silence is cut [`envelope::TRIM_DB`] below its
//! loudest 20 ms (see [`envelope::trim`]), and it is placed at a chosen sample position. A 2 ms
//! fade-in before the onset and an 8 ms fade-out after the offset keep the cuts click-free; they
//! lie below the trim threshold and inside the pause, so the word times are exactly the placed
//! onset and offset, and the audio is silent (but for the noise floor) outside them.

use super::envelope::{self, TRIM_DB};
use super::espeak::{Espeak, Voice};
use super::grammar::{self, Sentence};
use super::lexicon::{self, GestureKind};
use super::phonemes::{self, Syllables};
use super::style::Style;
use crate::{Error, Result};
use rand::Rng;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// Silence before the first word, seconds.
pub const LEAD_IN_S: f64 = 0.8;
/// Least silence after the last word, seconds.
pub const TAIL_MIN_S: f64 = 1.0;
/// Kept before a word's onset (faded in) and after its offset (faded out), seconds.
const FADE_IN_S: f64 = 0.002;
const DECAY_S: f64 = 0.008;
/// The take is scaled so that its peak is at most this (−1 dBFS).
const PEAK: f32 = 0.89;
/// Sentences drawn (and analysed by espeak-ng) at a time.
const SENTENCE_BATCH: usize = 12;

/// One spoken word with its times in seconds from the take's start.
#[derive(Debug, Clone, PartialEq)]
pub struct Word {
    /// As written in the sentence, without punctuation ("I", "Anna", "everything").
    pub text: String,
    pub start: f64,
    pub end: f64,
    /// The energy peak of the word's primary-stressed syllable (see [`envelope::stressed_peak`]).
    pub stress: f64,
    /// Whether the word keeps a primary stress in its sentence (espeak-ng's in-context phonemes).
    pub stressed: bool,
    pub syllables: usize,
    /// The word's phonemes when spoken alone (espeak-ng `-x`).
    pub phonemes: String,
    pub keyword: Option<GestureKind>,
    /// Index of the sentence in the take.
    pub sentence: usize,
}

/// A take's audio at espeak-ng's rate and its words.
#[derive(Debug, Clone)]
pub struct Speech {
    pub rate: u32,
    pub samples: Vec<f32>,
    pub words: Vec<Word>,
    pub sentences: Vec<String>,
}

impl Speech {
    pub fn duration(&self) -> f64 {
        self.samples.len() as f64 / f64::from(self.rate)
    }
}

/// A trimmed word clip: `samples[lead..lead + core]` is the word between onset and offset.
#[derive(Debug)]
struct Clip {
    rate: u32,
    samples: Vec<f32>,
    lead: usize,
    core: usize,
}

/// Word clips and isolated-word phonemes, shared by the takes of a corpus (one voice).
#[derive(Debug, Default)]
pub struct WordCache {
    clips: Mutex<HashMap<(String, u32, u32), Arc<Clip>>>,
    phonemes: Mutex<HashMap<String, String>>,
}

/// What a take's speech is made with.
pub struct Speaker<'a> {
    pub espeak: &'a Espeak,
    pub style: &'a Style,
    pub cache: &'a WordCache,
}

/// How one word is to be spoken and what follows it.
struct Planned {
    text: String,
    stressed: bool,
    spoken: String,
    pitch: u32,
    speed: u32,
    gain: f32,
    pause: f64,
}

impl Speaker<'_> {
    /// Speaks sentences until the next one would not fit in `target_s` (at least one sentence),
    /// then pads with silence to `target_s` (or to the last word plus [`TAIL_MIN_S`]).
    pub fn speak<R: Rng>(&self, target_s: f64, rng: &mut R) -> Result<Speech> {
        let mut placed: Vec<(usize, Arc<Clip>, f32, usize)> = Vec::new(); // (sentence, clip, gain, onset sample)
        let mut words: Vec<Word> = Vec::new();
        let mut sentences: Vec<Sentence> = Vec::new();
        let mut rate = 0;
        let mut cursor = LEAD_IN_S;
        let mut queue: std::collections::VecDeque<(Sentence, String)> = Default::default();
        loop {
            if queue.is_empty() {
                queue = self.draw_sentences(rng)?.into();
            }
            let Some((sentence, context)) = queue.pop_front() else {
                break;
            };
            let plan = self.plan(&sentence, &context, rng);
            let clips = plan
                .iter()
                .map(|p| self.clip(p))
                .collect::<Result<Vec<_>>>()?;
            rate = clips.first().map_or(rate, |c| c.rate);
            if clips.iter().any(|c| c.rate != rate) {
                return Err(Error::Internal("espeak-ng changed its sample rate".into()));
            }
            let r = f64::from(rate);
            let mut t = cursor;
            let mut spans = Vec::with_capacity(plan.len());
            for (p, c) in plan.iter().zip(&clips) {
                let start = (t * r).round() as usize;
                spans.push(start);
                t = (start + c.core) as f64 / r + p.pause;
            }
            let last_end = spans
                .last()
                .zip(clips.last())
                .map_or(cursor, |(s, c)| (s + c.core) as f64 / r);
            if !sentences.is_empty() && last_end + TAIL_MIN_S > target_s {
                break;
            }
            let index = sentences.len();
            for ((p, c), start) in plan.iter().zip(&clips).zip(&spans) {
                words.push(Word {
                    text: p.text.clone(),
                    start: *start as f64 / r,
                    end: (start + c.core) as f64 / r,
                    stress: 0.0,
                    stressed: p.stressed,
                    syllables: 1,
                    phonemes: String::new(),
                    keyword: lexicon::keyword(&p.text),
                    sentence: index,
                });
                placed.push((index, c.clone(), p.gain, *start));
            }
            sentences.push(sentence);
            cursor = t;
        }
        let duration = target_s.max(words.last().map_or(0.0, |w| w.end) + TAIL_MIN_S);
        let samples = render(&placed, (duration * f64::from(rate)).round() as usize);
        self.annotate(&mut words, &placed, rate)?;
        Ok(Speech {
            rate,
            samples,
            words,
            sentences: sentences.iter().map(Sentence::text).collect(),
        })
    }

    /// A batch of sentences with their in-context phonemes (one espeak-ng call).
    fn draw_sentences<R: Rng>(&self, rng: &mut R) -> Result<Vec<(Sentence, String)>> {
        let batch: Vec<Sentence> = (0..SENTENCE_BATCH)
            .map(|_| grammar::sentence(rng))
            .collect();
        let lines: Vec<String> = batch.iter().map(|s| bare_words(s).join(" ")).collect();
        let context = self.espeak.phonemes(&lines, &self.style.voice)?;
        Ok(batch
            .into_iter()
            .enumerate()
            .map(|(k, s)| (s, context.get(k).cloned().unwrap_or_default()))
            .collect())
    }

    /// Pitch (declination over the sentence; keywords raised, unstressed words lowered), speed,
    /// gain and the pause after each word (documented in `docs/SYNTHETIC_SPEAKER.md`).
    /// `context` is the sentence's in-context phoneme string.
    fn plan<R: Rng>(&self, s: &Sentence, context: &str, rng: &mut R) -> Vec<Planned> {
        let n = s.words.len();
        let tempo = self.style.tempo;
        let tokens: Vec<&str> = context.split(' ').collect();
        let aligned = tokens.len() == n;
        let bare = bare_words(s);
        s.words
            .iter()
            .enumerate()
            .map(|(i, raw)| {
                let text = bare[i].to_string();
                let last = i + 1 == n;
                let comma = raw.ends_with(',');
                let pos = i as f64 / (n.max(2) - 1) as f64;
                let kw = lexicon::keyword(&text).is_some();
                let stressed = if aligned {
                    phonemes::syllables(tokens[i]).has_primary
                } else {
                    !is_function_word(&text)
                };
                let level: i32 = if pos < 0.34 {
                    6
                } else if pos < 0.67 {
                    2
                } else {
                    -3
                };
                let (accent, speed_factor, gain) = if kw {
                    (5, 0.92, 1.25)
                } else if stressed {
                    (0, 1.0, 1.0)
                } else {
                    (-4, 1.3, 0.7)
                };
                let pitch = (self.style.pitch as i32 + level + accent).clamp(0, 99);
                let speed = (f64::from(self.style.speed) * speed_factor).round() as u32;
                let end = if last && s.is_question() {
                    "?"
                } else if last {
                    "."
                } else {
                    ","
                };
                let pause = if last {
                    if rng.random_bool(0.4) {
                        rng.random_range(0.65..1.1)
                    } else {
                        rng.random_range(0.28..0.40)
                    }
                } else if comma {
                    rng.random_range(0.18..0.32)
                } else {
                    rng.random_range(0.05..0.10)
                } * tempo;
                Planned {
                    spoken: format!("{text}{end}"),
                    text,
                    stressed,
                    pitch: pitch as u32,
                    speed,
                    gain,
                    pause,
                }
            })
            .collect()
    }

    fn clip(&self, p: &Planned) -> Result<Arc<Clip>> {
        let key = (p.spoken.clone(), p.pitch, p.speed);
        if let Some(c) = lock(&self.cache.clips)?.get(&key) {
            return Ok(c.clone());
        }
        let voice = Voice {
            name: self.style.voice.clone(),
            speed: p.speed,
            pitch: p.pitch,
        };
        let pcm = self.espeak.speak(&p.spoken, &voice)?;
        let (on, off) = envelope::trim(&pcm.samples, pcm.rate, TRIM_DB).ok_or_else(|| {
            Error::Unavailable(format!("espeak-ng produced silence for {:?}", p.spoken))
        })?;
        let r = f64::from(pcm.rate);
        let lead = ((FADE_IN_S * r).round() as usize).min(on);
        let tail = ((DECAY_S * r).round() as usize).min(pcm.samples.len() - off);
        let mut samples = pcm.samples[on - lead..off + tail].to_vec();
        fade(&mut samples, lead, tail);
        let clip = Arc::new(Clip {
            rate: pcm.rate,
            samples,
            lead,
            core: off - on,
        });
        lock(&self.cache.clips)?.insert(key, clip.clone());
        Ok(clip)
    }

    /// Fills in phonemes, syllables and the stressed syllable's time.
    fn annotate(
        &self,
        words: &mut [Word],
        placed: &[(usize, Arc<Clip>, f32, usize)],
        rate: u32,
    ) -> Result<()> {
        let isolated = self.isolated_phonemes(words)?;
        for (w, (_, clip, _, start)) in words.iter_mut().zip(placed) {
            let iso = isolated
                .get(&lexicon::normalize(&w.text))
                .cloned()
                .unwrap_or_default();
            let syl = phonemes::syllables(&iso);
            w.syllables = syl.count;
            w.phonemes = iso;
            w.stress = stress_time(clip, syl, *start, rate);
        }
        Ok(())
    }

    fn isolated_phonemes(&self, words: &[Word]) -> Result<HashMap<String, String>> {
        let mut missing: Vec<String> = {
            let cache = lock(&self.cache.phonemes)?;
            words
                .iter()
                .map(|w| lexicon::normalize(&w.text))
                .filter(|w| !cache.contains_key(w))
                .collect()
        };
        missing.sort_unstable();
        missing.dedup();
        let got = self.espeak.phonemes(&missing, &self.style.voice)?;
        let mut cache = lock(&self.cache.phonemes)?;
        for (w, p) in missing.into_iter().zip(got) {
            cache.insert(w, p);
        }
        Ok(words
            .iter()
            .filter_map(|w| {
                let n = lexicon::normalize(&w.text);
                cache.get(&n).map(|p| (n, p.clone()))
            })
            .collect())
    }
}

/// The sentence's words without punctuation.
fn bare_words(s: &Sentence) -> Vec<&str> {
    s.words
        .iter()
        .map(|w| w.trim_matches(|c: char| !c.is_alphanumeric() && c != '\''))
        .collect()
}

fn stress_time(clip: &Clip, syl: Syllables, start: usize, rate: u32) -> f64 {
    let core = &clip.samples[clip.lead..clip.lead + clip.core];
    start as f64 / f64::from(rate) + envelope::stressed_peak(core, rate, syl)
}

/// Mixes the placed clips (each clip's onset at its sample) and scales the peak to [`PEAK`].
fn render(placed: &[(usize, Arc<Clip>, f32, usize)], len: usize) -> Vec<f32> {
    let mut out = vec![0f32; len];
    for (_, clip, gain, onset) in placed {
        let at = onset.saturating_sub(clip.lead);
        for (o, s) in out.iter_mut().skip(at).zip(&clip.samples) {
            *o += s * gain;
        }
    }
    let peak = out.iter().fold(0f32, |m, s| m.max(s.abs()));
    if peak > PEAK {
        let g = PEAK / peak;
        out.iter_mut().for_each(|s| *s *= g);
    }
    out
}

/// Raised-cosine fade over the first `lead` and the last `tail` samples.
fn fade(s: &mut [f32], lead: usize, tail: usize) {
    let ramp = |i: usize, n: usize| 0.5 - 0.5 * (std::f32::consts::PI * i as f32 / n as f32).cos();
    for (i, v) in s.iter_mut().take(lead).enumerate() {
        *v *= ramp(i, lead);
    }
    for (i, v) in s.iter_mut().rev().take(tail).enumerate() {
        *v *= ramp(i, tail);
    }
}

/// Words that lose their stress in a sentence; used only if espeak-ng's in-context phonemes do
/// not line up with the words.
fn is_function_word(w: &str) -> bool {
    const F: &[&str] = &[
        "a", "an", "the", "is", "was", "were", "are", "to", "of", "and", "but", "it", "that", "in",
        "on", "at", "for", "with", "so", "can", "could", "should", "will", "do", "have", "who",
        "let", "they", "said",
    ];
    F.contains(&lexicon::normalize(w).as_str())
}

fn lock<T>(m: &Mutex<T>) -> Result<std::sync::MutexGuard<'_, T>> {
    m.lock()
        .map_err(|_| Error::Internal("a synthesis worker panicked".into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn render_places_onsets_exactly() {
        let clip = Arc::new(Clip {
            rate: 100,
            samples: vec![0.0, 0.0, 1.0, 0.5, 0.0],
            lead: 2,
            core: 2,
        });
        let out = render(&[(0, clip, 0.5, 10)], 20);
        assert_eq!(out[10], 0.5);
        assert_eq!(out[11], 0.25);
        assert_eq!(out.iter().filter(|s| **s != 0.0).count(), 2);
    }

    #[test]
    fn fade_is_silent_at_the_ends() {
        let mut s = vec![1.0; 10];
        fade(&mut s, 3, 3);
        assert_eq!(s[0], 0.0);
        assert!(s[9].abs() < 0.3);
        assert_eq!(s[5], 1.0);
    }
}
