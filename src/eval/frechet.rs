//! The Fréchet distance between two Gaussians fitted to sets of vectors (the FID/FGD formula).
//!
//! `d² = ||μ1 − μ2||² + Tr(Σ1 + Σ2 − 2 (Σ1 Σ2)^½)`, with means and unbiased covariances
//! (divisor `n − 1`, as numpy's `cov`) of each set. `Tr((Σ1 Σ2)^½)` is taken as
//! `Σ sqrt(λ_i)` over the eigenvalues of the symmetric `√Σ1 Σ2 √Σ1`, which has the same
//! eigenvalues as `Σ1 Σ2`; `√Σ1` comes from `Σ1`'s symmetric eigendecomposition. Eigenvalues
//! a rounding error below zero are clamped to zero, so the result is ≥ 0 up to rounding
//! (clamped too). The reported FGD is `d²`, as in the FGD literature.

use crate::{Error, Result};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use serde::Serialize;

/// Mean and covariance of a set of equal-length vectors.
#[derive(Debug, Clone, PartialEq)]
pub struct Gaussian {
    pub mean: DVector<f64>,
    pub cov: DMatrix<f64>,
    pub count: usize,
}

impl Gaussian {
    /// Fits `samples` (at least two, all of one length).
    pub fn fit<S: AsRef<[f64]>>(samples: &[S]) -> Result<Gaussian> {
        let n = samples.len();
        if n < 2 {
            return Err(Error::invalid(format!(
                "a Gaussian needs at least 2 samples, got {n}"
            )));
        }
        let d = samples[0].as_ref().len();
        if samples.iter().any(|s| s.as_ref().len() != d) {
            return Err(Error::invalid("samples of different lengths"));
        }
        let mut mean = DVector::zeros(d);
        for s in samples {
            mean += DVector::from_column_slice(s.as_ref());
        }
        mean /= n as f64;
        let mut cov = DMatrix::zeros(d, d);
        for s in samples {
            let c = DVector::from_column_slice(s.as_ref()) - &mean;
            cov.ger(1.0, &c, &c, 1.0);
        }
        cov /= (n - 1) as f64;
        Ok(Gaussian {
            mean,
            cov,
            count: n,
        })
    }
}

/// The squared Fréchet distance `d²` of the module documentation.
pub fn frechet(a: &Gaussian, b: &Gaussian) -> Result<f64> {
    if a.mean.len() != b.mean.len() {
        return Err(Error::invalid(format!(
            "Gaussians of dimensions {} and {}",
            a.mean.len(),
            b.mean.len()
        )));
    }
    let diff = (&a.mean - &b.mean).norm_squared();
    let e1 = SymmetricEigen::new(a.cov.clone());
    let sqrt_l = e1.eigenvalues.map(|l| l.max(0.0).sqrt());
    let sqrt1 = &e1.eigenvectors * DMatrix::from_diagonal(&sqrt_l) * e1.eigenvectors.transpose();
    let m = &sqrt1 * &b.cov * &sqrt1;
    // Symmetrise away rounding before the symmetric solver.
    let m = (&m + m.transpose()) * 0.5;
    let tr_sqrt: f64 = SymmetricEigen::new(m)
        .eigenvalues
        .iter()
        .map(|l| l.max(0.0).sqrt())
        .sum();
    let d2 = diff + a.cov.trace() + b.cov.trace() - 2.0 * tr_sqrt;
    if !d2.is_finite() {
        return Err(Error::invalid("the Fréchet distance is not finite"));
    }
    Ok(d2.max(0.0))
}

/// A Fréchet distance as reported, with the sample counts behind it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrechetReport {
    pub distance: f64,
    pub natural_samples: usize,
    pub generated_samples: usize,
    pub dim: usize,
}

/// Fits both sets and reports their distance.
pub fn compare<S: AsRef<[f64]>>(natural: &[S], generated: &[S]) -> Result<FrechetReport> {
    let a = Gaussian::fit(natural)?;
    let b = Gaussian::fit(generated)?;
    Ok(FrechetReport {
        distance: frechet(&a, &b)?,
        natural_samples: a.count,
        generated_samples: b.count,
        dim: a.mean.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 1-d: {0, 2} has mean 1, variance 2; {3, 7} mean 5, variance 8. d² = (1 − 5)² + 2 + 8 −
    /// 2·sqrt(16) = 16 + 10 − 8 = 18.
    #[test]
    fn one_dimension_by_hand() {
        let d = compare(&[[0.0], [2.0]], &[[3.0], [7.0]]).unwrap();
        assert!((d.distance - 18.0).abs() < 1e-9, "{d:?}");
        assert_eq!((d.natural_samples, d.dim), (2, 1));
    }

    /// Diagonal 2-d: A = {(±1, ±2)} (four corners): mean 0, covariance diag(4/3, 16/3).
    /// B = A·(3, 1) + (1, 0): mean (1, 0), covariance diag(12, 16/3). By hand
    /// d² = 1 + (4/3 + 12 − 2·sqrt(16)) + (16/3 + 16/3 − 2·16/3) = 1 + 16/3 + 0 = 19/3.
    #[test]
    fn diagonal_two_dimensions_by_hand() {
        let a = [[1.0, 2.0], [1.0, -2.0], [-1.0, 2.0], [-1.0, -2.0]];
        let b: Vec<[f64; 2]> = a.iter().map(|p| [3.0 * p[0] + 1.0, p[1]]).collect();
        let d = compare(&a, &b).unwrap();
        assert!((d.distance - 19.0 / 3.0).abs() < 1e-9, "{d:?}");
        // A set against itself: 0.
        assert!(compare(&a, &a).unwrap().distance < 1e-9);
    }

    #[test]
    fn too_few_samples_are_refused() {
        assert!(compare(&[[1.0]], &[[1.0], [2.0]]).is_err());
    }
}
