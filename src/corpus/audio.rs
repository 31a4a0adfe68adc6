//! WAV input: 8/16/24/32-bit integer and 32-bit float PCM at any rate and channel count, mixed
//! down to mono (channel average) and resampled to 16 kHz. Float samples must be finite.

use super::resample::resample;
use crate::{Error, Result};
use serde::Serialize;
use std::path::Path;

/// The sample rate of all audio inside the project.
pub const SAMPLE_RATE: u32 = 16_000;

/// What a WAV file's header says.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WavInfo {
    pub sample_rate: u32,
    pub channels: u16,
    pub bits: u16,
    pub float: bool,
    /// Samples per channel.
    pub frames: u64,
}

impl WavInfo {
    pub fn duration(&self) -> f64 {
        self.frames as f64 / self.sample_rate as f64
    }

    /// For example "16-bit integer" or "32-bit float".
    pub fn encoding(&self) -> String {
        let kind = if self.float { "float" } else { "integer" };
        format!("{}-bit {kind}", self.bits)
    }
}

/// Reads a WAV file as 16 kHz mono in [-1, 1].
pub fn read_wav(path: &Path) -> Result<(Vec<f32>, WavInfo)> {
    let mut mono = Vec::new();
    let info = decode_mono(path, |s| mono.push(s))?;
    let audio = resample(&mono, info.sample_rate, SAMPLE_RATE)?;
    Ok((audio, info))
}

/// What the header of a WAV file held in memory says (the frame count as its data chunk
/// declares it), without decoding a sample.
pub fn wav_bytes_info(name: &Path, bytes: &[u8]) -> Result<WavInfo> {
    let reader =
        hound::WavReader::new(std::io::Cursor::new(bytes)).map_err(|e| wav_error(name, e))?;
    let spec = reader.spec();
    Ok(WavInfo {
        sample_rate: spec.sample_rate,
        channels: spec.channels,
        bits: spec.bits_per_sample,
        float: spec.sample_format == hound::SampleFormat::Float,
        frames: u64::from(reader.duration()),
    })
}

/// Reads a WAV file held in memory (`name` labels errors) as 16 kHz mono in [-1, 1].
pub fn read_wav_bytes(name: &Path, bytes: &[u8]) -> Result<(Vec<f32>, WavInfo)> {
    let reader =
        hound::WavReader::new(std::io::Cursor::new(bytes)).map_err(|e| wav_error(name, e))?;
    let mut mono = Vec::new();
    let info = decode_reader(name, reader, |s| mono.push(s))?;
    let audio = resample(&mono, info.sample_rate, SAMPLE_RATE)?;
    Ok((audio, info))
}

/// Decodes every sample of a WAV file (so that truncated or corrupt data is found) without
/// keeping them; the header's frame count is replaced by the number of frames actually read.
pub fn verify_wav(path: &Path) -> Result<WavInfo> {
    decode_mono(path, |_| {})
}

/// Decodes a WAV file, calling `sink` with each mono sample at the source rate.
fn decode_mono(path: &Path, sink: impl FnMut(f32)) -> Result<WavInfo> {
    let reader = hound::WavReader::open(path).map_err(|e| wav_error(path, e))?;
    decode_reader(path, reader, sink)
}

fn decode_reader<R: std::io::Read>(
    path: &Path,
    mut reader: hound::WavReader<R>,
    mut sink: impl FnMut(f32),
) -> Result<WavInfo> {
    let spec = reader.spec();
    let channels = spec.channels.max(1) as usize;
    let mut info = WavInfo {
        sample_rate: spec.sample_rate,
        channels: spec.channels,
        bits: spec.bits_per_sample,
        float: spec.sample_format == hound::SampleFormat::Float,
        frames: 0,
    };
    if info.sample_rate == 0 {
        return Err(Error::invalid(format!(
            "{}: WAV header gives a sample rate of 0",
            path.display()
        )));
    }
    let mut acc = 0f32;
    let mut filled = 0usize;
    let mut push = |x: f32| {
        acc += x;
        filled += 1;
        if filled == channels {
            sink(acc / channels as f32);
            acc = 0.0;
            filled = 0;
            info.frames += 1;
        }
    };
    match (spec.sample_format, spec.bits_per_sample) {
        (hound::SampleFormat::Float, 32) => {
            for (i, s) in reader.samples::<f32>().enumerate() {
                let x = s.map_err(|e| wav_error(path, e))?;
                if !x.is_finite() {
                    return Err(Error::invalid(format!(
                        "{}: sample {i} is {x}, not a finite number",
                        path.display()
                    )));
                }
                push(x);
            }
        }
        (hound::SampleFormat::Int, bits @ 1..=32) => {
            let scale = 1.0 / (1u64 << (bits - 1)) as f64;
            for s in reader.samples::<i32>() {
                push((s.map_err(|e| wav_error(path, e))? as f64 * scale) as f32);
            }
        }
        (format, bits) => {
            return Err(Error::invalid(format!(
                "{}: unsupported WAV encoding: {bits}-bit {format:?}",
                path.display()
            )))
        }
    }
    Ok(info)
}

fn wav_error(path: &Path, err: hound::Error) -> Error {
    match err {
        hound::Error::IoError(e) => Error::io(path, e),
        other => Error::invalid(format!("{}: cannot read WAV: {other}", path.display())),
    }
}
