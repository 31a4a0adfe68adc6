//! The server's Prometheus metrics (`/metrics`).

use crate::ErrorKind;
use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{exponential_buckets, Histogram};
use prometheus_client::registry::Registry;

#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct KindLabel {
    pub kind: String,
}

#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct TransportLabel {
    pub transport: String,
}

#[derive(Debug)]
pub struct Metrics {
    registry: Registry,
    pub active_streams: Gauge,
    pub streams: Family<TransportLabel, Counter>,
    pub steps: Counter,
    pub late_steps: Counter,
    pub errors: Family<KindLabel, Counter>,
    pub step_compute_seconds: Histogram,
    pub step_latency_seconds: Histogram,
    pub first_step_latency_seconds: Histogram,
    pub compute_queue_depth: Gauge,
    pub text_batch_sentences: Histogram,
    pub text_queue_depth: Gauge,
}

impl Metrics {
    pub fn new() -> Metrics {
        let mut registry = Registry::with_prefix("qpgesture");
        let m = Metrics {
            active_streams: Gauge::default(),
            streams: Family::default(),
            steps: Counter::default(),
            late_steps: Counter::default(),
            errors: Family::default(),
            // 50 µs to about 3.3 s.
            step_compute_seconds: Histogram::new(exponential_buckets(50e-6, 2.0, 17)),
            step_latency_seconds: Histogram::new(exponential_buckets(50e-6, 2.0, 17)),
            first_step_latency_seconds: Histogram::new(exponential_buckets(1e-3, 2.0, 14)),
            compute_queue_depth: Gauge::default(),
            // 1 to 128 sentences.
            text_batch_sentences: Histogram::new(exponential_buckets(1.0, 2.0, 8)),
            text_queue_depth: Gauge::default(),
            registry: Registry::default(),
        };
        registry.register(
            "active_streams",
            "Streams open now",
            m.active_streams.clone(),
        );
        registry.register(
            "streams",
            "Streams accepted, by transport",
            m.streams.clone(),
        );
        registry.register("steps", "Gesture steps sent", m.steps.clone());
        registry.register(
            "late_steps",
            "Steps that went ahead without waiting longer for their words",
            m.late_steps.clone(),
        );
        registry.register(
            "errors",
            "Streams and requests ended by an error, by kind",
            m.errors.clone(),
        );
        registry.register(
            "step_compute_seconds",
            "CPU work of one step: text embedding, matching and frame decoding",
            m.step_compute_seconds.clone(),
        );
        registry.register(
            "step_latency_seconds",
            "From the arrival of the audio a step needed to the step being ready to send",
            m.step_latency_seconds.clone(),
        );
        registry.register(
            "first_step_latency_seconds",
            "From a stream's first audio to its first step",
            m.first_step_latency_seconds.clone(),
        );
        registry.register(
            "compute_queue_depth",
            "Jobs waiting for a compute worker",
            m.compute_queue_depth.clone(),
        );
        registry.register(
            "text_batch_sentences",
            "Distinct sentences per run of the text encoder batched across streams",
            m.text_batch_sentences.clone(),
        );
        registry.register(
            "text_queue_depth",
            "Text embedding requests waiting for the batcher",
            m.text_queue_depth.clone(),
        );
        Metrics { registry, ..m }
    }

    pub fn error(&self, kind: ErrorKind) {
        self.errors
            .get_or_create(&KindLabel {
                kind: super::errors::kind_name(kind).to_string(),
            })
            .inc();
    }

    /// The text exposition format.
    pub fn encode(&self) -> String {
        let mut out = String::new();
        // Writing into a String cannot fail.
        let _ = prometheus_client::encoding::text::encode(&mut out, &self.registry);
        out
    }
}

impl Default for Metrics {
    fn default() -> Self {
        Metrics::new()
    }
}
