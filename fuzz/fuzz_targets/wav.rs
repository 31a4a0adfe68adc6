//! The WAV reader on arbitrary bytes (what `POST /v1/generate` and `Generate` hand it): an
//! error or 16 kHz mono audio of the length the resampler promises, never a panic.
//!
//! As the server does, files whose header declares a rate below the servers' minimum are left
//! out before decoding: there one input sample stands for up to 16,000 output samples, so a few
//! kilobytes are hours of audio, and their exact resampling outgrows any memory limit.
#![no_main]

use libfuzzer_sys::fuzz_target;
use qpgesture::corpus::{read_wav_bytes, wav_bytes_info, SAMPLE_RATE};
use qpgesture::stream::InputLimits;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let name = Path::new("fuzz.wav");
    match wav_bytes_info(name, data) {
        Ok(declared) if declared.sample_rate < InputLimits::default().min_sample_rate => return,
        _ => {}
    }
    let Ok((audio, info)) = read_wav_bytes(name, data) else {
        return;
    };
    let expected =
        (info.frames as f64 * f64::from(SAMPLE_RATE) / f64::from(info.sample_rate)).round();
    assert_eq!(audio.len() as f64, expected, "{info:?}");
});
