//! WAV reading: every supported encoding, channel mixing, and the 16 kHz resampler's accuracy
//! and anti-aliasing, on files generated here.

use qpgesture::corpus::audio::{read_wav, verify_wav, SAMPLE_RATE};
use std::f64::consts::TAU;
use std::path::Path;

/// Writes `frames` (one Vec per frame, one value in [-1, 1] per channel) in the given encoding.
fn write_wav(path: &Path, rate: u32, bits: u16, float: bool, frames: &[Vec<f64>]) {
    let spec = hound::WavSpec {
        channels: frames[0].len() as u16,
        sample_rate: rate,
        bits_per_sample: bits,
        sample_format: if float {
            hound::SampleFormat::Float
        } else {
            hound::SampleFormat::Int
        },
    };
    let mut w = hound::WavWriter::create(path, spec).unwrap();
    let full = ((1i64 << (bits - 1)) - 1) as f64;
    for frame in frames {
        for &x in frame {
            match (float, bits) {
                (true, _) => w.write_sample(x as f32).unwrap(),
                (false, 8) => w.write_sample((x * full).round() as i8).unwrap(),
                (false, 16) => w.write_sample((x * full).round() as i16).unwrap(),
                (false, _) => w.write_sample((x * full).round() as i32).unwrap(),
            }
        }
    }
    w.finalize().unwrap();
}

fn tone(freq: f64, amp: f64, rate: u32, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| amp * (TAU * freq * i as f64 / rate as f64).sin())
        .collect()
}

/// Amplitude of the `freq` component of `x` (sampled at 16 kHz) by projection.
fn amplitude_at(x: &[f32], freq: f64) -> f64 {
    let (mut re, mut im) = (0.0, 0.0);
    for (i, &v) in x.iter().enumerate() {
        let ph = TAU * freq * i as f64 / SAMPLE_RATE as f64;
        re += v as f64 * ph.cos();
        im += v as f64 * ph.sin();
    }
    2.0 * (re * re + im * im).sqrt() / x.len() as f64
}

fn rms(x: &[f32]) -> f64 {
    (x.iter().map(|v| (*v as f64).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
}

#[test]
fn every_encoding_reads_at_16k_mono() {
    let dir = tempfile::tempdir().unwrap();
    let signal = tone(440.0, 0.5, 16_000, 1600);
    for (bits, float, tol) in [
        (8, false, 1.0 / 64.0),
        (16, false, 1e-4),
        (24, false, 1e-6),
        (32, false, 1e-6),
        (32, true, 1e-6),
    ] {
        for channels in [1usize, 2, 4] {
            // Channel 0 carries the signal, the others its negative scaled so that the mean is
            // signal * (1 - 0.5 (channels - 1)) / channels.
            let frames: Vec<Vec<f64>> = signal
                .iter()
                .map(|&x| {
                    (0..channels)
                        .map(|c| if c == 0 { x } else { -0.5 * x })
                        .collect()
                })
                .collect();
            let path = dir.path().join(format!("t{bits}{float}{channels}.wav"));
            write_wav(&path, 16_000, bits, float, &frames);
            let (audio, info) = read_wav(&path).unwrap();
            assert_eq!(
                (info.bits, info.float, info.channels as usize),
                (bits, float, channels)
            );
            assert_eq!(info.frames, 1600);
            assert_eq!(audio.len(), 1600);
            let gain = (1.0 - 0.5 * (channels - 1) as f64) / channels as f64;
            for (a, x) in audio.iter().zip(&signal) {
                assert!(
                    (*a as f64 - x * gain).abs() < tol,
                    "{bits}-bit float={float} {channels} ch: {a} vs {}",
                    x * gain
                );
            }
            assert_eq!(verify_wav(&path).unwrap(), info);
        }
    }
}

#[test]
fn sine_at_44k1_keeps_frequency_amplitude_and_phase() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sine.wav");
    let n = 44_100 * 2 + 17;
    let frames: Vec<Vec<f64>> = tone(1000.0, 0.8, 44_100, n)
        .into_iter()
        .map(|x| vec![x])
        .collect();
    write_wav(&path, 44_100, 32, true, &frames);
    let (audio, info) = read_wav(&path).unwrap();
    assert_eq!(info.sample_rate, 44_100);
    assert_eq!(
        audio.len(),
        (n as f64 * 16_000.0 / 44_100.0).round() as usize
    );
    let body = &audio[800..audio.len() - 800];
    let amp = amplitude_at(body, 1000.0);
    assert!((amp - 0.8).abs() < 0.8 * 0.01, "amplitude {amp}");
    // Nothing else: the residual after the expected sine (same phase: no delay) is tiny.
    let expected = tone(1000.0, 0.8, 16_000, audio.len());
    let residual: Vec<f32> = audio
        .iter()
        .zip(&expected)
        .map(|(a, e)| *a - *e as f32)
        .collect();
    let r = rms(&residual[800..audio.len() - 800]);
    assert!(r < 1e-3, "residual rms {r}");
}

#[test]
fn tone_above_8k_at_48k_is_removed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hf.wav");
    let frames: Vec<Vec<f64>> = tone(12_000.0, 0.9, 48_000, 48_000)
        .into_iter()
        .map(|x| vec![x, x])
        .collect();
    write_wav(&path, 48_000, 16, false, &frames);
    let (audio, _) = read_wav(&path).unwrap();
    assert_eq!(audio.len(), 16_000);
    let input_rms = 0.9 / 2f64.sqrt();
    let db = 20.0 * (rms(&audio[1000..15_000]) / input_rms).log10();
    assert!(db < -40.0, "12 kHz leaks through at {db:.1} dB");
    // It would alias to 4 kHz: check that frequency specifically.
    let alias = amplitude_at(&audio[1000..15_000], 4000.0);
    assert!(alias < 0.9 * 0.01, "alias at 4 kHz: {alias}");
}

#[test]
fn unreadable_and_unsupported_files_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.wav");
    std::fs::write(&junk, b"RIFF0000WAVEnope").unwrap();
    assert!(read_wav(&junk).is_err());
    assert!(read_wav(&dir.path().join("missing.wav")).is_err());

    let good = dir.path().join("good.wav");
    write_wav(&good, 22_050, 16, false, &vec![vec![0.25]; 22_050]);
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.path().join("cut.wav");
    std::fs::write(&cut, &bytes[..bytes.len() / 2 + 1]).unwrap();
    assert!(
        verify_wav(&cut).is_err(),
        "a truncated data chunk must be found"
    );
    let (audio, _) = read_wav(&good).unwrap();
    assert_eq!(audio.len(), 16_000);
    assert!((audio[8000] - 0.25).abs() < 1e-3);
}
