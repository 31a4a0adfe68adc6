//! Per-dimension standardisation `(x − mean) / max(std, 0.01)` (docs/FORMATS.md).
//!
//! The std is the population std (divide by N, numpy's default), accumulated with Welford's
//! update in f64 so that a corpus can be streamed take by take.

use crate::{Error, Result};

/// The floor the std is clipped to.
pub const MIN_STD: f32 = 0.01;

#[derive(Debug, Clone, PartialEq)]
pub struct Standardizer {
    pub mean: Vec<f32>,
    /// Already clipped below at [`MIN_STD`].
    pub std: Vec<f32>,
}

/// Running mean and variance per dimension.
#[derive(Debug, Clone, Default)]
pub struct Moments {
    count: u64,
    mean: Vec<f64>,
    m2: Vec<f64>,
}

impl Moments {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn count(&self) -> u64 {
        self.count
    }

    /// Adds one frame; every frame must have the first frame's length.
    pub fn add(&mut self, frame: &[f32]) -> Result<()> {
        if self.count == 0 {
            self.mean = vec![0.0; frame.len()];
            self.m2 = vec![0.0; frame.len()];
        } else if frame.len() != self.mean.len() {
            return Err(Error::invalid(format!(
                "standardisation: a frame of {} numbers after frames of {}",
                frame.len(),
                self.mean.len()
            )));
        }
        if let Some(bad) = frame.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid(format!(
                "standardisation: non-finite value in dimension {bad}"
            )));
        }
        self.count += 1;
        let n = self.count as f64;
        for ((mean, m2), &x) in self.mean.iter_mut().zip(&mut self.m2).zip(frame) {
            let x = x as f64;
            let delta = x - *mean;
            *mean += delta / n;
            *m2 += delta * (x - *mean);
        }
        Ok(())
    }

    pub fn finish(&self) -> Result<Standardizer> {
        if self.count == 0 {
            return Err(Error::invalid("standardisation: no frames to fit"));
        }
        let n = self.count as f64;
        Ok(Standardizer {
            mean: self.mean.iter().map(|m| *m as f32).collect(),
            std: self
                .m2
                .iter()
                .map(|m2| ((m2 / n).sqrt() as f32).max(MIN_STD))
                .collect(),
        })
    }
}

impl Standardizer {
    /// Fits mean and clipped std over `frames` (all of one length).
    pub fn fit<F: AsRef<[f32]>>(frames: &[F]) -> Result<Standardizer> {
        let mut moments = Moments::new();
        for frame in frames {
            moments.add(frame.as_ref())?;
        }
        moments.finish()
    }

    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    fn check(&self, frame: &[f32]) -> Result<()> {
        if frame.len() != self.dim() || self.std.len() != self.dim() {
            return Err(Error::invalid(format!(
                "standardisation: a frame of {} numbers for constants of {}",
                frame.len(),
                self.dim()
            )));
        }
        Ok(())
    }

    /// `x ← (x − mean) / std` in place.
    pub fn apply(&self, frame: &mut [f32]) -> Result<()> {
        self.check(frame)?;
        for ((x, m), s) in frame.iter_mut().zip(&self.mean).zip(&self.std) {
            *x = (*x - m) / s;
        }
        Ok(())
    }

    /// `x ← x · std + mean` in place.
    pub fn invert(&self, frame: &mut [f32]) -> Result<()> {
        self.check(frame)?;
        for ((x, m), s) in frame.iter_mut().zip(&self.mean).zip(&self.std) {
            *x = *x * s + m;
        }
        Ok(())
    }

    pub fn apply_all<F: AsMut<[f32]>>(&self, frames: &mut [F]) -> Result<()> {
        frames.iter_mut().try_for_each(|f| self.apply(f.as_mut()))
    }

    pub fn invert_all<F: AsMut<[f32]>>(&self, frames: &mut [F]) -> Result<()> {
        frames.iter_mut().try_for_each(|f| self.invert(f.as_mut()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_gives_population_mean_and_clipped_std() {
        let frames = [[1.0f32, 5.0, 0.0], [3.0, 5.0, 0.002], [5.0, 5.0, -0.002]];
        let s = Standardizer::fit(&frames).unwrap();
        assert_eq!(s.mean[0], 3.0);
        assert!((s.std[0] - (8.0f32 / 3.0).sqrt()).abs() < 1e-6);
        assert_eq!(s.std[1], MIN_STD); // constant dimension
        assert_eq!(s.std[2], MIN_STD); // std 0.0016 clipped
    }

    #[test]
    fn apply_then_invert_is_identity_and_standardised_stats_are_unit() {
        let frames: Vec<[f32; 2]> = (0..100)
            .map(|i| [i as f32 * 0.3 - 4.0, (i as f32 * 0.7).sin()])
            .collect();
        let s = Standardizer::fit(&frames).unwrap();
        let mut z = frames.clone();
        s.apply_all(&mut z).unwrap();
        let again = Standardizer::fit(&z).unwrap();
        for d in 0..2 {
            assert!(again.mean[d].abs() < 1e-5);
            assert!((again.std[d] - 1.0).abs() < 1e-4);
        }
        s.invert_all(&mut z).unwrap();
        for (a, b) in z.iter().zip(&frames) {
            for d in 0..2 {
                assert!((a[d] - b[d]).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn streaming_equals_fitting_at_once() {
        let frames: Vec<Vec<f32>> = (0..50).map(|i| vec![(i * i) as f32, -(i as f32)]).collect();
        let mut m = Moments::new();
        for f in &frames[..20] {
            m.add(f).unwrap();
        }
        for f in &frames[20..] {
            m.add(f).unwrap();
        }
        assert_eq!(m.count(), 50);
        assert_eq!(m.finish().unwrap(), Standardizer::fit(&frames).unwrap());
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(Standardizer::fit::<[f32; 3]>(&[]).is_err());
        let mixed: Vec<Vec<f32>> = vec![vec![1.0, 2.0], vec![1.0]];
        assert!(Standardizer::fit(&mixed).is_err());
        assert!(Standardizer::fit(&[[f32::NAN]]).is_err());
        let s = Standardizer::fit(&[[1.0f32, 2.0]]).unwrap();
        assert!(s.apply(&mut [1.0, 2.0, 3.0]).is_err());
        assert!(s.invert(&mut [1.0]).is_err());
    }
}
