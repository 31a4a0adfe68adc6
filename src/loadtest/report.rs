//! What the streams measured, pooled: percentiles over every step of every stream, errors by
//! gRPC code; as a table for people and JSON for machines.

use super::LoadConfig;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::time::Duration;

/// One stream's measurements, in milliseconds.
#[derive(Debug, Clone, Default)]
pub struct StreamResult {
    pub steps: usize,
    /// The server's compute per step (match + text + decode, from its timings).
    pub compute_ms: Vec<f64>,
    /// Per step: its arrival minus the moment its audio window had all been spoken.
    pub lag_ms: Vec<f64>,
    /// From the first audio sent to the first step received.
    pub first_step_ms: Option<f64>,
    pub late_steps: usize,
    pub warnings: usize,
    /// Whether the StreamEnd came.
    pub ended: bool,
    /// How the stream failed: a gRPC code name, or `connect`, `no_end`, `client_timeout`, ...
    pub error: Option<String>,
}

impl StreamResult {
    pub fn failed(error: impl Into<String>) -> StreamResult {
        StreamResult {
            error: Some(error.into()),
            ..StreamResult::default()
        }
    }
}

/// Nearest-rank percentiles.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Percentiles {
    pub count: usize,
    pub p50: f64,
    pub p95: f64,
    pub p99: f64,
    pub max: f64,
}

impl Percentiles {
    pub fn of(mut values: Vec<f64>) -> Percentiles {
        values.retain(|v| v.is_finite());
        if values.is_empty() {
            return Percentiles::default();
        }
        values.sort_by(f64::total_cmp);
        let at = |p: f64| {
            let rank = (p * values.len() as f64).ceil() as usize;
            values[rank.clamp(1, values.len()) - 1]
        };
        Percentiles {
            count: values.len(),
            p50: at(0.50),
            p95: at(0.95),
            p99: at(0.99),
            max: values[values.len() - 1],
        }
    }
}

/// The whole run.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub url: String,
    pub streams: usize,
    pub seconds_per_stream: f64,
    pub words_per_stream: f64,
    pub ramp_seconds: f64,
    pub wall_seconds: f64,
    pub streams_ok: usize,
    pub streams_failed: usize,
    pub steps: usize,
    pub steps_per_second: f64,
    pub late_steps: usize,
    pub warnings: usize,
    pub step_compute_ms: Percentiles,
    pub first_step_ms: Percentiles,
    pub lag_ms: Percentiles,
    /// Failed streams by what ended them.
    pub errors: BTreeMap<String, usize>,
}

impl Report {
    pub fn new(config: &LoadConfig, results: &[StreamResult], wall: Duration) -> Report {
        let mut errors = BTreeMap::new();
        for r in results {
            if let Some(e) = &r.error {
                *errors.entry(e.clone()).or_insert(0) += 1;
            }
        }
        let steps: usize = results.iter().map(|r| r.steps).sum();
        let wall_seconds = wall.as_secs_f64();
        let failed = results.iter().filter(|r| r.error.is_some()).count();
        let seconds =
            (config.seconds * super::SAMPLE_RATE as f64).round() / super::SAMPLE_RATE as f64;
        let period = config.audio.len() as f64 / super::SAMPLE_RATE as f64;
        Report {
            url: config.url.clone(),
            streams: results.len(),
            seconds_per_stream: seconds,
            words_per_stream: if period > 0.0 {
                config.words.len() as f64 * seconds / period
            } else {
                0.0
            },
            ramp_seconds: config.ramp.as_secs_f64(),
            wall_seconds,
            streams_ok: results.len() - failed,
            streams_failed: failed,
            steps,
            steps_per_second: if wall_seconds > 0.0 {
                steps as f64 / wall_seconds
            } else {
                0.0
            },
            late_steps: results.iter().map(|r| r.late_steps).sum(),
            warnings: results.iter().map(|r| r.warnings).sum(),
            step_compute_ms: Percentiles::of(
                results.iter().flat_map(|r| r.compute_ms.clone()).collect(),
            ),
            first_step_ms: Percentiles::of(
                results.iter().filter_map(|r| r.first_step_ms).collect(),
            ),
            lag_ms: Percentiles::of(results.iter().flat_map(|r| r.lag_ms.clone()).collect()),
            errors,
        }
    }

    /// The table people read.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{} streams x {:.1} s against {} (about {:.0} words each; starts over {:.1} s)",
            self.streams,
            self.seconds_per_stream,
            self.url,
            self.words_per_stream,
            self.ramp_seconds
        );
        let _ = writeln!(
            s,
            "streams ok {} failed {}; steps {} ({:.1}/s over {:.1} s); late steps {}; warnings {}",
            self.streams_ok,
            self.streams_failed,
            self.steps,
            self.steps_per_second,
            self.wall_seconds,
            self.late_steps,
            self.warnings
        );
        let _ = writeln!(
            s,
            "{:<22}{:>9}{:>9}{:>9}{:>9}{:>9}",
            "ms", "p50", "p95", "p99", "max", "n"
        );
        for (name, p) in [
            ("step compute", &self.step_compute_ms),
            ("first-step latency", &self.first_step_ms),
            ("lag behind real time", &self.lag_ms),
        ] {
            let _ = writeln!(
                s,
                "{name:<22}{:>9.1}{:>9.1}{:>9.1}{:>9.1}{:>9}",
                p.p50, p.p95, p.p99, p.max, p.count
            );
        }
        if self.errors.is_empty() {
            let _ = writeln!(s, "errors: none");
        } else {
            let list: Vec<String> = self
                .errors
                .iter()
                .map(|(k, n)| format!("{k} {n}"))
                .collect();
            let _ = writeln!(s, "errors: {}", list.join(", "));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_nearest_rank() {
        let p = Percentiles::of((1..=100).map(f64::from).collect());
        assert_eq!(
            (p.count, p.p50, p.p95, p.p99, p.max),
            (100, 50.0, 95.0, 99.0, 100.0)
        );
        let one = Percentiles::of(vec![7.0]);
        assert_eq!((one.p50, one.p99), (7.0, 7.0));
        assert_eq!(Percentiles::of(Vec::new()).count, 0);
    }
}
