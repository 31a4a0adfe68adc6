//! The WAV reader on arbitrary bytes (what `POST /v1/generate` and `Generate` hand it): an
//! error or 16 kHz mono audio of the length the resampler promises, never a panic.
//!
//! Files that declare a rate below 8 kHz are left out: there a few bytes stand for hours of
//! audio (16,000 output samples per input sample at 1 Hz), so the reader's output, though
//! exactly what such a file means, outgrows any memory limit; the server refuses such rates
//! from the header before it decodes (the streams' minimum sample rate).
#![no_main]

use libfuzzer_sys::fuzz_target;
use qpgesture::corpus::{read_wav_bytes, SAMPLE_RATE};
use std::path::Path;

/// The lowest rate read here (the servers' minimum).
const MIN_SAMPLE_RATE: u32 = 8_000;

fuzz_target!(|data: &[u8]| {
    match hound::WavReader::new(data) {
        Ok(r) if r.spec().sample_rate < MIN_SAMPLE_RATE => return,
        _ => {}
    }
    let Ok((audio, info)) = read_wav_bytes(Path::new("fuzz.wav"), data) else {
        return;
    };
    let expected =
        (info.frames as f64 * f64::from(SAMPLE_RATE) / f64::from(info.sample_rate)).round();
    assert_eq!(audio.len() as f64, expected, "{info:?}");
});
