//! A plain owned tensor (shape + flat row-major data) at the boundary with `ort`, so that no
//! `ort` type leaks into the rest of the crate.

use super::card::DType;
use crate::{Error, Result};

#[derive(Debug, Clone, PartialEq)]
pub enum Data {
    F32(Vec<f32>),
    I64(Vec<i64>),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Tensor {
    pub shape: Vec<usize>,
    pub data: Data,
}

impl Tensor {
    /// A float tensor; `data.len()` must equal the product of `shape`.
    pub fn f32(shape: Vec<usize>, data: Vec<f32>) -> Result<Tensor> {
        Tensor::new(shape, Data::F32(data))
    }

    /// An integer tensor; `data.len()` must equal the product of `shape`.
    pub fn i64(shape: Vec<usize>, data: Vec<i64>) -> Result<Tensor> {
        Tensor::new(shape, Data::I64(data))
    }

    fn new(shape: Vec<usize>, data: Data) -> Result<Tensor> {
        let t = Tensor { shape, data };
        // Shapes come from cards too: a product past usize is refused, not wrapped (or a panic).
        let want = if t.shape.contains(&0) {
            Some(0)
        } else {
            t.shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d))
        };
        if want != Some(t.len()) {
            return Err(Error::invalid(format!(
                "tensor of shape {:?} needs {} values, got {}",
                t.shape,
                want.map_or_else(|| "more than usize::MAX".to_string(), |n| n.to_string()),
                t.len()
            )));
        }
        Ok(t)
    }

    pub fn dtype(&self) -> DType {
        match self.data {
            Data::F32(_) => DType::Float32,
            Data::I64(_) => DType::Int64,
        }
    }

    pub fn len(&self) -> usize {
        match &self.data {
            Data::F32(v) => v.len(),
            Data::I64(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The float data, or a mismatch naming `name` when the tensor holds integers.
    pub fn into_f32(self, name: &str) -> Result<Vec<f32>> {
        match self.data {
            Data::F32(v) => Ok(v),
            Data::I64(_) => Err(Error::mismatch(name, "expected float32 data, got int64")),
        }
    }

    /// The integer data, or a mismatch naming `name` when the tensor holds floats.
    pub fn into_i64(self, name: &str) -> Result<Vec<i64>> {
        match self.data {
            Data::I64(v) => Ok(v),
            Data::F32(_) => Err(Error::mismatch(name, "expected int64 data, got float32")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shape_whose_product_overflows_is_refused() {
        let err = Tensor::f32(vec![1 << 40, 1 << 40, 1], Vec::new()).unwrap_err();
        assert_eq!(err.kind(), crate::ErrorKind::InvalidInput);
        assert!(Tensor::f32(vec![1 << 40, 1 << 40, 0], Vec::new()).is_ok());
        assert!(Tensor::i64(vec![2, 3], vec![0; 5]).is_err());
    }
}
