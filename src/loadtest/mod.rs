//! `qpgesture loadtest`: N concurrent gRPC streams paced at real time against a running server,
//! measuring what a real-time client sees.
//!
//! Each stream plays a WAV looped (or cut) to a fixed length, starting at its own place in the
//! loop so that the streams do not all send the same audio and words at the same instant. Audio
//! goes out in 100 ms chunks, each when its last sample would have been spoken; a word goes out
//! with the first chunk boundary after its start less `words_ahead` (0: a live transcriber that
//! knows a word once it has begun; a large lead: a transcript known in advance). The streams'
//! start times are spread over a ramp.
//!
//! - [`client`]: one stream.
//! - [`report`]: percentiles, the table and the JSON.

pub mod client;
pub mod report;

use crate::corpus::Word;
use crate::Result;
use report::{Report, StreamResult};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Audio chunks: 100 ms.
pub const CHUNK_SECONDS: f64 = 0.1;
/// The sample rate the audio is sent at (16 kHz, 16-bit mono, PCM_S16LE).
pub const SAMPLE_RATE: u32 = crate::corpus::SAMPLE_RATE;

/// What the streams send and how.
#[derive(Debug, Clone)]
pub struct LoadConfig {
    /// The server, `http://HOST:PORT`.
    pub url: String,
    pub streams: usize,
    /// Seconds of audio per stream.
    pub seconds: f64,
    /// 16 kHz mono samples in [-1, 1], looped.
    pub audio: Arc<Vec<f32>>,
    /// The audio's words (seconds from its start), looped with it.
    pub words: Arc<Vec<Word>>,
    /// Stream starts are spread evenly over this long.
    pub ramp: Duration,
    /// The frames the streams ask for.
    pub frame_format: crate::server::proto::FrameFormat,
    /// The database by name; empty: the server's default.
    pub database: String,
    /// Words go out this many seconds before their start passes.
    pub words_ahead: f64,
    /// The word wait the streams ask for, in ms; `None`: the server's.
    pub word_wait_ms: Option<u32>,
}

/// One stream's input: its audio as 16-bit PCM and its words, both from its own place in the
/// loop.
#[derive(Debug, Clone)]
pub struct Timeline {
    pub pcm: Vec<u8>,
    pub words: Vec<Word>,
    pub seconds: f64,
}

/// `seconds` of `audio` looped from `offset` (in samples), and the words that start inside, cut
/// at the end.
pub fn timeline(audio: &[f32], words: &[Word], offset: usize, seconds: f64) -> Timeline {
    let n = (seconds * SAMPLE_RATE as f64).round() as usize;
    let mut pcm = Vec::with_capacity(2 * n);
    if !audio.is_empty() {
        for i in 0..n {
            let s = audio[(offset + i) % audio.len()];
            let v = (s.clamp(-1.0, 1.0) * i16::MAX as f32).round() as i16;
            pcm.extend_from_slice(&v.to_le_bytes());
        }
    }
    let seconds = n as f64 / SAMPLE_RATE as f64;
    let period = audio.len() as f64 / SAMPLE_RATE as f64;
    let shift = offset as f64 / SAMPLE_RATE as f64;
    let mut out = Vec::new();
    if period > 0.0 {
        let loops = (seconds + shift) / period + 1.0;
        for k in 0..loops.ceil() as usize {
            for w in words {
                let start = w.start + k as f64 * period - shift;
                if start >= 0.0 && start < seconds {
                    out.push(Word {
                        text: w.text.clone(),
                        start,
                        end: (w.end + k as f64 * period - shift).min(seconds),
                    });
                }
            }
        }
    }
    Timeline {
        pcm,
        words: out,
        seconds,
    }
}

/// Runs every stream to its end and gathers what they measured.
pub async fn run(config: LoadConfig) -> Result<Report> {
    let streams = config.streams.max(1);
    let started = Instant::now();
    let mut tasks = Vec::with_capacity(streams);
    for j in 0..streams {
        // Offsets by the golden ratio spread the streams over the loop for any count.
        let frac = (j as f64 * 0.618_033_988_75).fract();
        let chunk = (CHUNK_SECONDS * SAMPLE_RATE as f64) as usize;
        let offset = ((frac * config.audio.len() as f64) as usize / chunk) * chunk;
        let input = timeline(&config.audio, &config.words, offset, config.seconds);
        let delay = config.ramp.mul_f64(j as f64 / streams as f64);
        let stream = client::StreamSpec {
            url: config.url.clone(),
            database: config.database.clone(),
            seed: j as u64,
            frame_format: config.frame_format,
            words_ahead: config.words_ahead,
            word_wait_ms: config.word_wait_ms,
            input,
        };
        tasks.push(tokio::spawn(async move {
            tokio::time::sleep(delay).await;
            client::run_stream(stream).await
        }));
    }
    let mut results = Vec::with_capacity(streams);
    for t in tasks {
        results.push(match t.await {
            Ok(r) => r,
            Err(e) => StreamResult::failed(format!("task: {e}")),
        });
    }
    Ok(Report::new(&config, &results, started.elapsed()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn word(text: &str, start: f64, end: f64) -> Word {
        Word {
            text: text.into(),
            start,
            end,
        }
    }

    #[test]
    fn a_timeline_loops_audio_and_words_from_its_offset() {
        // 1 s of audio, words at 0.2 and 0.7; from 0.5 s, 2 s long.
        let audio = vec![0.5f32; SAMPLE_RATE as usize];
        let words = [word("a", 0.2, 0.4), word("b", 0.7, 0.9)];
        let t = timeline(&audio, &words, SAMPLE_RATE as usize / 2, 2.0);
        assert_eq!(t.pcm.len(), 2 * 2 * SAMPLE_RATE as usize);
        let starts: Vec<(String, f64)> = t
            .words
            .iter()
            .map(|w| (w.text.clone(), (w.start * 10.0).round() / 10.0))
            .collect();
        let want = [("b", 0.2), ("a", 0.7), ("b", 1.2), ("a", 1.7)];
        let want: Vec<(String, f64)> = want.iter().map(|(s, t)| (s.to_string(), *t)).collect();
        assert_eq!(starts, want);
        assert!(t.words.windows(2).all(|w| w[0].start <= w[1].start));
    }

    #[test]
    fn a_timeline_shorter_than_the_audio_cuts_it_and_its_words() {
        let audio = vec![0.0f32; 3 * SAMPLE_RATE as usize];
        let words = [word("a", 0.5, 1.5), word("b", 2.0, 2.5)];
        let t = timeline(&audio, &words, 0, 1.0);
        assert_eq!(t.words.len(), 1);
        assert_eq!(t.words[0].end, 1.0);
        assert_eq!(t.seconds, 1.0);
    }
}
