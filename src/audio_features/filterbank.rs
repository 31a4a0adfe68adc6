//! The triangular mel filters over the FFT's power bins.

use super::config::MelConfig;
use crate::{Error, Result};

/// One filter: its weights over bins `first, first + 1, …`.
#[derive(Debug, Clone)]
struct Filter {
    first: usize,
    weights: Vec<f32>,
}

/// HTK-style filters of unit peak (no area normalisation: a band's constant gain is a constant
/// offset after the log, which the per-band standardisation removes).
#[derive(Debug, Clone)]
pub struct Filterbank {
    filters: Vec<Filter>,
}

impl Filterbank {
    /// The filters over the `n_fft / 2 + 1` bins of `config`; refuses a band that covers no bin
    /// (too many bands for the FFT's resolution).
    pub fn new(config: &MelConfig) -> Result<Filterbank> {
        let edges = config.filter_edges();
        let bins = config.n_fft / 2 + 1;
        let bin_hz = f64::from(config.sample_rate) / config.n_fft as f64;
        let mut filters = Vec::with_capacity(config.bands);
        for m in 0..config.bands {
            let (lo, mid, hi) = (edges[m], edges[m + 1], edges[m + 2]);
            let weight = |k: usize| {
                let f = k as f64 * bin_hz;
                let w = if f <= mid {
                    (f - lo) / (mid - lo)
                } else {
                    (hi - f) / (hi - mid)
                };
                w.max(0.0) as f32
            };
            let nonzero: Vec<usize> = (0..bins).filter(|&k| weight(k) > 0.0).collect();
            let (Some(&first), Some(&last)) = (nonzero.first(), nonzero.last()) else {
                return Err(Error::invalid(format!(
                    "log-mel front end: band {m} ({lo:.0}–{hi:.0} Hz) covers no FFT bin; use fewer bands or a longer n_fft"
                )));
            };
            filters.push(Filter {
                first,
                weights: (first..=last).map(weight).collect(),
            });
        }
        Ok(Filterbank { filters })
    }

    /// `ln(max(Σ weight · power, floor))` per band, written to `out` (one number per band).
    pub fn log_energies(&self, power: &[f32], floor: f32, out: &mut [f32]) {
        for (f, o) in self.filters.iter().zip(out.iter_mut()) {
            let bins = &power[f.first..f.first + f.weights.len()];
            let energy: f32 = f.weights.iter().zip(bins).map(|(w, p)| w * p).sum();
            *o = energy.max(floor).ln();
        }
    }
}
