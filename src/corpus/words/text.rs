//! Decoding transcript files: UTF-8 (with or without BOM) and UTF-16 with BOM, which Praat
//! writes when a TextGrid holds characters outside ASCII. Files that are neither valid UTF-8 nor
//! BOM-marked UTF-16 are read as Latin-1, the encoding older Praat versions used.

use crate::{Error, Result};
use std::path::Path;

/// Reads a text file and decodes it to a `String`, dropping any byte-order mark.
pub fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    decode(path, &bytes)
}

/// Decodes bytes by their byte-order mark (UTF-8, UTF-16 LE/BE) or as UTF-8, else Latin-1.
pub fn decode(path: &Path, bytes: &[u8]) -> Result<String> {
    if let Some(rest) = bytes.strip_prefix(&[0xEF, 0xBB, 0xBF]) {
        return String::from_utf8(rest.to_vec()).map_err(|e| {
            Error::parse(
                path,
                line_of_byte(rest, e.utf8_error().valid_up_to()),
                "invalid UTF-8",
            )
        });
    }
    if let Some(rest) = bytes.strip_prefix(&[0xFF, 0xFE]) {
        return utf16(path, rest, u16::from_le_bytes);
    }
    if let Some(rest) = bytes.strip_prefix(&[0xFE, 0xFF]) {
        return utf16(path, rest, u16::from_be_bytes);
    }
    match std::str::from_utf8(bytes) {
        Ok(s) => Ok(s.to_owned()),
        Err(_) => Ok(bytes.iter().map(|&b| char::from(b)).collect()),
    }
}

fn utf16(path: &Path, bytes: &[u8], unit: fn([u8; 2]) -> u16) -> Result<String> {
    if !bytes.len().is_multiple_of(2) {
        return Err(Error::parse(
            path,
            1,
            "UTF-16 file with an odd number of bytes",
        ));
    }
    let units: Vec<u16> = bytes.chunks_exact(2).map(|c| unit([c[0], c[1]])).collect();
    let mut out = String::with_capacity(units.len());
    let mut line = 1;
    for c in char::decode_utf16(units) {
        match c {
            Ok(c) => {
                if c == '\n' {
                    line += 1;
                }
                out.push(c);
            }
            Err(_) => {
                return Err(Error::parse(
                    path,
                    line,
                    "invalid UTF-16 (unpaired surrogate)",
                ))
            }
        }
    }
    Ok(out)
}

fn line_of_byte(bytes: &[u8], offset: usize) -> usize {
    1 + bytes[..offset].iter().filter(|&&b| b == b'\n').count()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("t.txt")
    }

    #[test]
    fn decodes_boms_and_latin1() {
        assert_eq!(decode(p(), b"\xEF\xBB\xBFhe").unwrap(), "he");
        let le: Vec<u8> = [0xFF, 0xFE]
            .into_iter()
            .chain("hé\n".encode_utf16().flat_map(|u| u.to_le_bytes()))
            .collect();
        assert_eq!(decode(p(), &le).unwrap(), "hé\n");
        let be: Vec<u8> = [0xFE, 0xFF]
            .into_iter()
            .chain("日本".encode_utf16().flat_map(|u| u.to_be_bytes()))
            .collect();
        assert_eq!(decode(p(), &be).unwrap(), "日本");
        assert_eq!(decode(p(), b"caf\xE9").unwrap(), "café");
        assert_eq!(decode(p(), "ünï".as_bytes()).unwrap(), "ünï");
    }

    #[test]
    fn odd_utf16_is_an_error() {
        assert!(decode(p(), &[0xFF, 0xFE, 0x41]).is_err());
    }
}
