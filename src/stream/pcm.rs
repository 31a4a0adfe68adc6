//! Audio bytes as a client sends them to mono f32 samples.

use crate::{Error, Result};

/// How the bytes of an audio chunk encode samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// Signed 16-bit little-endian integers.
    PcmS16le,
    /// 32-bit little-endian IEEE floats.
    PcmF32le,
}

impl Encoding {
    pub fn bytes_per_sample(self) -> usize {
        match self {
            Encoding::PcmS16le => 2,
            Encoding::PcmF32le => 4,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Encoding::PcmS16le => "PCM_S16LE",
            Encoding::PcmF32le => "PCM_F32LE",
        }
    }
}

/// Decodes interleaved `channels`-channel audio into its channel average. The chunk must hold
/// whole frames (one sample per channel), and float samples must be finite.
pub fn decode(bytes: &[u8], encoding: Encoding, channels: usize, out: &mut Vec<f32>) -> Result<()> {
    let width = encoding.bytes_per_sample();
    let frame = width * channels.max(1);
    if !bytes.len().is_multiple_of(frame) {
        return Err(Error::invalid(format!(
            "an audio chunk of {} bytes is not a whole number of {} frames ({frame} bytes each: {channels} channel(s) of {width} bytes)",
            bytes.len(),
            encoding.as_str()
        )));
    }
    // Divided, not multiplied by the reciprocal, to give exactly the WAV reader's mixdown.
    let n = channels.max(1) as f32;
    out.reserve(bytes.len() / frame);
    for f in bytes.chunks_exact(frame) {
        let mut sum = 0f32;
        for s in f.chunks_exact(width) {
            sum += match encoding {
                Encoding::PcmS16le => f32::from(i16::from_le_bytes([s[0], s[1]])) / 32768.0,
                Encoding::PcmF32le => {
                    let x = f32::from_le_bytes([s[0], s[1], s[2], s[3]]);
                    if !x.is_finite() {
                        return Err(Error::invalid(format!(
                            "audio sample {x} is not a finite number"
                        )));
                    }
                    x
                }
            };
        }
        out.push(sum / n);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sixteen_bit_stereo_is_averaged() {
        let bytes: Vec<u8> = [16384i16, -16384, 32767, 32767]
            .iter()
            .flat_map(|s| s.to_le_bytes())
            .collect();
        let mut out = Vec::new();
        decode(&bytes, Encoding::PcmS16le, 2, &mut out).unwrap();
        assert_eq!(out, [0.0, 32767.0 / 32768.0]);
    }

    #[test]
    fn partial_frames_and_non_finite_floats_are_refused() {
        let mut out = Vec::new();
        let e = decode(&[0, 0, 0], Encoding::PcmS16le, 1, &mut out).unwrap_err();
        assert!(e.to_string().contains("whole number"), "{e}");
        assert!(decode(&[0; 4], Encoding::PcmS16le, 2, &mut out).is_ok());
        assert!(decode(&[0; 6], Encoding::PcmS16le, 2, &mut out).is_err());
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let e = decode(&bad.to_le_bytes(), Encoding::PcmF32le, 1, &mut out).unwrap_err();
            assert!(e.to_string().contains("finite"), "{e}");
        }
        let mut out = Vec::new();
        decode(&0.25f32.to_le_bytes(), Encoding::PcmF32le, 1, &mut out).unwrap();
        assert_eq!(out, [0.25]);
    }
}
