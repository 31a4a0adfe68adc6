//! The server's text batcher: requests that wait together run as one batch, and every answer
//! is the encoder's embedding of that sentence alone, bit for bit.

mod skip;
use qpgesture::models::set::card_path;
use qpgesture::models::{default_dir, Role, SessionConfig, TextEncoder};
use qpgesture::server::metrics::Metrics;
use qpgesture::server::text_batch::TextBatcher;
use std::sync::Arc;

fn metric(metrics: &Metrics, name: &str) -> f64 {
    let text = metrics.encode();
    text.lines()
        .find_map(|l| l.strip_prefix(name)?.strip_prefix(' ')?.trim().parse().ok())
        .unwrap_or_else(|| panic!("no {name} in:\n{text}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder exported by scripts/setup.sh"]
async fn waiting_requests_share_a_batch_and_get_their_own_embeddings() {
    let path = card_path(&default_dir(), Role::TextEncoder);
    if !path.is_file() {
        skip::skip(format_args!(
            "{} is absent (scripts/setup.sh exports the text encoder)",
            path.display()
        ));
        return;
    }
    let encoder = TextEncoder::load(&path, &SessionConfig::default())
        .unwrap()
        .batch_invariant();
    let metrics = Arc::new(Metrics::new());
    let batcher = TextBatcher::start("test", encoder.clone(), 32, 64, metrics.clone()).unwrap();
    let sentences: Vec<String> = (0..12)
        .map(|i| format!("sentence number {i} says {}", "more ".repeat(i % 4)))
        .collect();
    // All requests are queued at once; the first runs alone while the others wait for it.
    let requests = sentences.iter().map(|s| {
        let batcher = batcher.clone();
        let s = s.clone();
        tokio::spawn(async move { batcher.embed(vec![s.clone(), s]).await })
    });
    let answers = futures::future::join_all(requests).await;
    for (s, answer) in sentences.iter().zip(answers) {
        let got = answer.unwrap().unwrap();
        let alone = encoder.embed(&[s.as_str()]).unwrap().remove(0);
        assert_eq!(
            got.len(),
            2,
            "one row per sentence asked for, repeats included"
        );
        assert_eq!(got[0], alone, "{s}");
        assert_eq!(got[1], alone, "{s}");
    }
    let runs = metric(&metrics, "qpgesture_text_batch_sentences_count");
    let embedded = metric(&metrics, "qpgesture_text_batch_sentences_sum");
    assert_eq!(
        embedded, 12.0,
        "each distinct sentence of a batch is embedded once"
    );
    assert!(runs < 12.0, "{runs} encoder runs for 12 waiting requests");
    assert!(batcher.embed(Vec::new()).await.unwrap().is_empty());
}
