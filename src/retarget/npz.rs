//! NumPy's `.npz`: a ZIP archive of `.npy` arrays (format version 1.0), as `numpy.load` reads
//! it without pickles. Only what the AMASS-style arrays need: little-endian `f8` and `i8`
//! arrays of any shape, and unicode (`<U`) scalars.

use crate::{Error, Result};
use std::io::{Cursor, Read, Write};

#[derive(Debug, Clone, PartialEq)]
pub enum Data {
    F64(Vec<f64>),
    I64(Vec<i64>),
    Text(String),
}

/// One array: its shape (empty for a scalar) and values in C order.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    pub shape: Vec<usize>,
    pub data: Data,
}

impl Array {
    pub fn f64(shape: Vec<usize>, values: Vec<f64>) -> Array {
        Array {
            shape,
            data: Data::F64(values),
        }
    }

    pub fn scalar_f64(v: f64) -> Array {
        Array::f64(Vec::new(), vec![v])
    }

    pub fn scalar_i64(v: i64) -> Array {
        Array {
            shape: Vec::new(),
            data: Data::I64(vec![v]),
        }
    }

    pub fn text(s: &str) -> Array {
        Array {
            shape: Vec::new(),
            data: Data::Text(s.to_string()),
        }
    }

    pub fn as_f64(&self) -> Option<&[f64]> {
        match &self.data {
            Data::F64(v) => Some(v),
            _ => None,
        }
    }

    fn descr(&self) -> String {
        match &self.data {
            Data::F64(_) => "<f8".into(),
            Data::I64(_) => "<i8".into(),
            Data::Text(s) => format!("<U{}", s.chars().count().max(1)),
        }
    }

    /// The `.npy` file of this array.
    pub fn to_npy(&self) -> Vec<u8> {
        let shape = match self.shape.len() {
            0 => "()".to_string(),
            1 => format!("({},)", self.shape[0]),
            _ => format!(
                "({})",
                self.shape
                    .iter()
                    .map(usize::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        let mut header = format!(
            "{{'descr': '{}', 'fortran_order': False, 'shape': {shape}, }}",
            self.descr()
        );
        // Magic (6) + version (2) + length (2) + header + '\n', a multiple of 64.
        let unpadded = 10 + header.len() + 1;
        header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
        header.push('\n');
        let mut out = Vec::with_capacity(10 + header.len() + 8 * self.len());
        out.extend_from_slice(b"\x93NUMPY\x01\x00");
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        match &self.data {
            Data::F64(v) => v.iter().for_each(|x| out.extend(x.to_le_bytes())),
            Data::I64(v) => v.iter().for_each(|x| out.extend(x.to_le_bytes())),
            Data::Text(s) => s.chars().for_each(|c| out.extend((c as u32).to_le_bytes())),
        }
        out
    }

    fn len(&self) -> usize {
        match &self.data {
            Data::F64(v) => v.len(),
            Data::I64(v) => v.len(),
            Data::Text(s) => s.len(),
        }
    }

    /// Reads a `.npy` file this module writes (`<f8`, `<i8` or `<U`, C order).
    pub fn from_npy(bytes: &[u8], name: &str) -> Result<Array> {
        let bad = |m: &str| Error::invalid(format!("{name}.npy: {m}"));
        if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
            return Err(bad("not a .npy file"));
        }
        let (len, start) = match bytes[6] {
            1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
            2 | 3 if bytes.len() >= 12 => (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            ),
            _ => return Err(bad("an unknown .npy version")),
        };
        let header = bytes
            .get(start..start + len)
            .and_then(|h| std::str::from_utf8(h).ok())
            .ok_or_else(|| bad("a cut or non-text header"))?;
        let field = |key: &str| -> Option<&str> {
            let at = header.find(&format!("'{key}':"))? + key.len() + 3;
            Some(header[at..].trim_start())
        };
        if field("fortran_order").is_some_and(|v| v.starts_with("True")) {
            return Err(bad("Fortran order is not read"));
        }
        let descr = field("descr")
            .and_then(|v| v.strip_prefix('\'')?.split('\'').next())
            .ok_or_else(|| bad("no descr"))?;
        let shape_text = field("shape")
            .and_then(|v| v.strip_prefix('(')?.split(')').next())
            .ok_or_else(|| bad("no shape"))?;
        let shape: Vec<usize> = shape_text
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| s.parse().map_err(|_| bad("a bad shape")))
            .collect::<Result<_>>()?;
        let body = &bytes[start + len..];
        let count: usize = shape.iter().product();
        let words = |size: usize| -> Result<Vec<[u8; 8]>> {
            if body.len() != count * size {
                return Err(bad("the data does not fill the shape"));
            }
            Ok(body
                .chunks(size)
                .map(|c| {
                    let mut w = [0u8; 8];
                    w[..size].copy_from_slice(c);
                    w
                })
                .collect())
        };
        let data = match descr {
            "<f8" => Data::F64(words(8)?.into_iter().map(f64::from_le_bytes).collect()),
            "<i8" => Data::I64(words(8)?.into_iter().map(i64::from_le_bytes).collect()),
            d if d.starts_with("<U") && shape.is_empty() => Data::Text(
                body.chunks(4)
                    .filter_map(|c| c.try_into().ok().map(u32::from_le_bytes))
                    .take_while(|&c| c != 0)
                    .filter_map(char::from_u32)
                    .collect(),
            ),
            other => return Err(bad(&format!("dtype {other} is not read"))),
        };
        Ok(Array { shape, data })
    }
}

/// Named arrays, in the order written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Npz {
    pub arrays: Vec<(String, Array)>,
}

impl Npz {
    pub fn push(&mut self, name: &str, array: Array) {
        self.arrays.push((name.to_string(), array));
    }

    pub fn get(&self, name: &str) -> Option<&Array> {
        self.arrays.iter().find(|(n, _)| n == name).map(|(_, a)| a)
    }

    /// The archive (stored, uncompressed, as `numpy.savez` writes it).
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored)
            .large_file(false);
        let fail = |e: &dyn std::fmt::Display| Error::Internal(format!("npz: {e}"));
        for (name, array) in &self.arrays {
            zip.start_file(format!("{name}.npy"), options)
                .map_err(|e| fail(&e))?;
            zip.write_all(&array.to_npy()).map_err(|e| fail(&e))?;
        }
        Ok(zip.finish().map_err(|e| fail(&e))?.into_inner())
    }

    pub fn from_bytes(bytes: &[u8]) -> Result<Npz> {
        let bad = |e: &dyn std::fmt::Display| Error::invalid(format!("not an .npz archive: {e}"));
        let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).map_err(|e| bad(&e))?;
        let mut npz = Npz::default();
        for i in 0..zip.len() {
            let mut file = zip.by_index(i).map_err(|e| bad(&e))?;
            let name = file
                .name()
                .map_err(|e| bad(&e))?
                .trim_end_matches(".npy")
                .to_string();
            let mut data = Vec::new();
            file.read_to_end(&mut data).map_err(|e| bad(&e))?;
            npz.push(&name, Array::from_npy(&data, &name)?);
        }
        Ok(npz)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_round_trip_with_aligned_headers() {
        let mut npz = Npz::default();
        npz.push("poses", Array::f64(vec![2, 3], vec![1.0, -2.5, 3.0, 0.0, 1e-9, 7.0]));
        npz.push("betas", Array::f64(vec![4], vec![0.0; 4]));
        npz.push("rate", Array::scalar_f64(60.0));
        npz.push("n", Array::scalar_i64(16));
        npz.push("gender", Array::text("neutral"));
        for (_, a) in &npz.arrays {
            let npy = a.to_npy();
            let header = u16::from_le_bytes([npy[8], npy[9]]) as usize;
            assert_eq!((10 + header) % 64, 0);
            assert_eq!(npy[10 + header - 1], b'\n');
        }
        let again = Npz::from_bytes(&npz.to_bytes().unwrap()).unwrap();
        assert_eq!(again, npz);
        assert!(Npz::from_bytes(b"not a zip").is_err());
        assert!(Array::from_npy(b"\x93NUMPY\x01\x00", "x").is_err());
    }
}
