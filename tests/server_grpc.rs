//! The gRPC server end to end: the release binary on port 0 and a tonic client.
//! Skipped with a note when setup has not made the default database and text encoder.

mod server_common;
mod skip;
mod speech_common;

use server_common::Server;

use qpgesture::corpus::{read_wav, Word};
use qpgesture::database::{default_path, Database};
use qpgesture::engine::{self, OfflineConfig, Speech};
use qpgesture::matching::matcher::Controls;
use qpgesture::models::{default_dir, ModelSet, SessionConfig};
use qpgesture::server::proto as pb;
use qpgesture::server::proto::gesture_service_client::GestureServiceClient;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;
use tonic::Code;

fn ready() -> bool {
    speech_common::defaults_present()
}

async fn client(server: &Server) -> GestureServiceClient<tonic::transport::Channel> {
    GestureServiceClient::connect(format!("http://{}", server.grpc))
        .await
        .expect("connect")
        .max_decoding_message_size(64 << 20)
}

async fn active_streams(server: &Server) -> u64 {
    server.metric("qpgesture_active_streams").await as u64
}

/// A synthetic take (speaker seed 5, not the database's): its WAV and words.
fn take(dir: &Path, seconds: f64) -> (PathBuf, Vec<Word>) {
    speech_common::synthetic_take(dir, 5, seconds)
}

/// The take's samples as 16 kHz PCM_S16LE bytes (what the test WAV holds, requantized).
fn s16_bytes(samples: &[f32]) -> Vec<u8> {
    samples
        .iter()
        .flat_map(|x| ((x.clamp(-1.0, 1.0) * 32767.0).round() as i16).to_le_bytes())
        .collect()
}

/// Writes the requantized samples as a WAV, so that `generate` reads exactly what is streamed.
fn write_s16(path: &Path, bytes: &[u8]) {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 16_000,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::create(path, spec).expect("wav");
    for c in bytes.chunks_exact(2) {
        w.write_sample(i16::from_le_bytes([c[0], c[1]]))
            .expect("sample");
    }
    w.finalize().expect("finalize");
}

fn config(seed: u64) -> pb::StreamConfig {
    pb::StreamConfig {
        sample_rate: 16_000,
        encoding: pb::AudioEncoding::PcmS16le as i32,
        channels: 1,
        frame_format: pb::FrameFormat::Quaternions as i32,
        seed,
        ..Default::default()
    }
}

fn msg(event: pb::stream_request::Event) -> pb::StreamRequest {
    pb::StreamRequest { event: Some(event) }
}

fn word_event(w: &Word) -> pb::StreamRequest {
    msg(pb::stream_request::Event::Word(pb::WordEvent {
        text: w.text.clone(),
        start: w.start,
        end: w.end,
    }))
}

fn audio(bytes: &[u8]) -> pb::StreamRequest {
    msg(pb::stream_request::Event::Audio(pb::AudioChunk {
        data: bytes.to_vec(),
    }))
}

fn end() -> pb::StreamRequest {
    msg(pb::stream_request::Event::End(pb::EndOfStream {}))
}

/// What a stream received.
#[derive(Debug, Default)]
struct Received {
    header: Option<pb::StreamHeader>,
    steps: Vec<pb::GestureStep>,
    end: Option<pb::StreamEnd>,
    status: Option<tonic::Status>,
}

/// Sends `requests` (pausing `pause` between them) and reads every response.
async fn run_stream(
    server: &Server,
    requests: Vec<pb::StreamRequest>,
    pause: Duration,
) -> Received {
    let mut client = client(server).await;
    let (tx, rx) = mpsc::channel(16);
    tokio::spawn(async move {
        for r in requests {
            if tx.send(r).await.is_err() {
                break;
            }
            if !pause.is_zero() {
                tokio::time::sleep(pause).await;
            }
        }
        // Keep the request side open until the server ends the stream.
        tx.closed().await;
    });
    let mut got = Received::default();
    let mut responses = match client.stream_gestures(ReceiverStream::new(rx)).await {
        Ok(r) => r.into_inner(),
        Err(status) => {
            got.status = Some(status);
            return got;
        }
    };
    loop {
        match responses.message().await {
            Ok(Some(r)) => match r.event {
                Some(pb::stream_response::Event::Header(h)) => got.header = Some(h),
                Some(pb::stream_response::Event::Step(s)) => got.steps.push(s),
                Some(pb::stream_response::Event::Warning(_)) => {}
                Some(pb::stream_response::Event::End(e)) => got.end = Some(e),
                None => {}
            },
            Ok(None) => break,
            Err(status) => {
                got.status = Some(status);
                break;
            }
        }
    }
    got
}

fn healthy_requests(bytes: &[u8], words: &[Word], seed: u64) -> Vec<pb::StreamRequest> {
    let mut r = vec![msg(pb::stream_request::Event::Config(config(seed)))];
    r.extend(words.iter().map(word_event));
    r.extend(bytes.chunks(3200).map(audio));
    r.push(end());
    r
}

fn offline_codes(wav: &Path, words: &[Word], seed: u64) -> (Vec<Vec<u32>>, usize) {
    offline_codes_with(wav, words, seed, false)
}

/// `generate`'s codes and frame count; `batch_invariant`: as `--batch-invariant-text`.
fn offline_codes_with(
    wav: &Path,
    words: &[Word],
    seed: u64,
    batch_invariant: bool,
) -> (Vec<Vec<u32>>, usize) {
    let db = Database::open(default_path()).expect("db");
    let mut models = ModelSet::load(default_dir(), &SessionConfig::default()).expect("models");
    if batch_invariant {
        models.text = models.text.batch_invariant();
    }
    let (samples, info) = read_wav(wav).expect("wav");
    let speech = Speech {
        samples,
        seconds: info.duration(),
        words: words.to_vec(),
    };
    let config = OfflineConfig {
        controls: Controls {
            seed,
            ..Controls::default()
        },
        ..OfflineConfig::default()
    };
    let g = engine::generate(&db, &models, &speech, &config).expect("generate");
    (
        g.steps.iter().map(|s| s.choice.codes.to_vec()).collect(),
        g.frames.len(),
    )
}

/// A synthetic take as the 16-bit bytes a client streams, its words, and what `generate` gives
/// for exactly those bytes with `seed`: the codes and the frame count.
struct Prepared {
    _tmp: tempfile::TempDir,
    bytes: Vec<u8>,
    words: Vec<Word>,
    want: Vec<Vec<u32>>,
    frames: usize,
}

fn prepared(seconds: f64, seed: u64) -> Prepared {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (wav, words) = take(tmp.path(), seconds);
    let (samples, _) = read_wav(&wav).expect("wav");
    let bytes = s16_bytes(&samples);
    let streamed_wav = tmp.path().join("streamed.wav");
    write_s16(&streamed_wav, &bytes);
    let (want, frames) = offline_codes(&streamed_wav, &words, seed);
    Prepared {
        _tmp: tmp,
        bytes,
        words,
        want,
        frames,
    }
}

fn check_complete(got: &Received, want: &[Vec<u32>], frames: usize) {
    assert!(got.status.is_none(), "{:?}", got.status);
    let header = got.header.as_ref().expect("a header");
    assert_eq!(header.fps, 60.0);
    assert_eq!((header.code_frames, header.step_codes), (8, 4));
    assert!(!header.joints.is_empty());
    let codes: Vec<Vec<u32>> = got.steps.iter().map(|s| s.codes.clone()).collect();
    assert_eq!(codes, want, "the stream's codes are generate's");
    for (i, s) in got.steps.iter().enumerate() {
        assert_eq!(s.index, i as u64);
        assert_eq!(s.first_frame, 32 * i as u64);
        assert!(s.timings.is_some());
    }
    let end = got.end.as_ref().expect("an end");
    assert_eq!(end.steps as usize, want.len());
    assert_eq!(end.total_frames as usize, frames);
    let sent: usize = got.steps.iter().map(|s| s.frames.len()).sum::<usize>() + end.frames.len();
    assert_eq!(sent, frames, "every frame of the audio arrives once");
    let j = header.joints.len();
    assert!(got
        .steps
        .iter()
        .flat_map(|s| &s.frames)
        .all(|f| f.values.len() == 4 * j));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn a_stream_in_100_ms_chunks_gets_every_step_with_the_codes_of_generate() {
    if !ready() {
        return;
    }
    let Prepared {
        bytes,
        words,
        want,
        frames,
        ..
    } = prepared(12.0, 7);
    let server = Server::start(&[]);
    let got = run_stream(&server, healthy_requests(&bytes, &words, 7), Duration::ZERO).await;
    check_complete(&got, &want, frames);

    // ListDatabases and the health service answer.
    let list = client(&server)
        .await
        .list_databases(pb::ListDatabasesRequest {})
        .await
        .expect("list")
        .into_inner();
    assert_eq!(list.databases.len(), 1);
    assert!(list.databases[0].is_default && list.databases[0].positions > 0);
    let channel = tonic::transport::Channel::from_shared(format!("http://{}", server.grpc))
        .expect("uri")
        .connect()
        .await
        .expect("connect");
    let mut health = tonic_health::pb::health_client::HealthClient::new(channel);
    let status = health
        .check(tonic_health::pb::HealthCheckRequest {
            service: "qpgesture.v1.GestureService".into(),
        })
        .await
        .expect("health")
        .into_inner();
    assert_eq!(
        status.status,
        tonic_health::pb::health_check_response::ServingStatus::Serving as i32
    );
}

/// With `--text-batch`, streams running together share the text encoder's batches and each
/// gets the codes of `generate --batch-invariant-text`; without it (the default), `generate`'s.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn concurrent_streams_get_generates_codes_with_and_without_text_batching() {
    if !ready() {
        return;
    }
    let tmp = tempfile::tempdir().expect("tempdir");
    let (wav, words) = take(tmp.path(), 12.0);
    let (samples, _) = read_wav(&wav).expect("wav");
    let bytes = s16_bytes(&samples);
    let streamed_wav = tmp.path().join("streamed.wav");
    write_s16(&streamed_wav, &bytes);
    for (flags, batched) in [(&["--text-batch", "32"][..], true), (&[][..], false)] {
        let (want, frames) = offline_codes_with(&streamed_wav, &words, 7, batched);
        let server = Server::start(flags);
        let streams = (0..4)
            .map(|_| run_stream(&server, healthy_requests(&bytes, &words, 7), Duration::ZERO));
        for got in futures::future::join_all(streams).await {
            check_complete(&got, &want, frames);
        }
        let runs = server.metric("qpgesture_text_batch_sentences_count").await;
        let sentences = server.metric("qpgesture_text_batch_sentences_sum").await;
        if batched {
            assert!(
                runs > 0.0 && sentences >= runs,
                "{runs} runs, {sentences} sentences"
            );
        } else {
            assert_eq!(runs, 0.0, "the default batches nothing");
        }
    }
}

/// One bad stream: its requests, the status it must end with, and words its message must hold.
struct Bad {
    name: &'static str,
    requests: Vec<pb::StreamRequest>,
    code: Code,
    needle: &'static str,
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn every_bad_input_gets_its_status_while_a_healthy_stream_runs_to_its_end() {
    if !ready() {
        return;
    }
    let Prepared {
        bytes,
        words,
        want,
        frames,
        ..
    } = prepared(10.0, 11);
    let server = Server::start(&["--max-message-bytes", "200000"]);
    let cfg = |f: &dyn Fn(&mut pb::StreamConfig)| {
        let mut c = config(1);
        f(&mut c);
        msg(pb::stream_request::Event::Config(c))
    };
    let ok = || cfg(&|_| {});
    let w = |text: &str, start: f64, end: f64| {
        word_event(&Word {
            text: text.into(),
            start,
            end,
        })
    };
    let nan_config = cfg(&|c| c.encoding = pb::AudioEncoding::PcmF32le as i32);
    let cases = vec![
        Bad {
            name: "audio before config",
            requests: vec![audio(&[0; 3200])],
            code: Code::InvalidArgument,
            needle: "config",
        },
        Bad {
            name: "a word before config",
            requests: vec![w("hi", 0.0, 0.1)],
            code: Code::InvalidArgument,
            needle: "config",
        },
        Bad {
            name: "a second config",
            requests: vec![ok(), ok()],
            code: Code::InvalidArgument,
            needle: "second config",
        },
        Bad {
            name: "an unknown database",
            requests: vec![cfg(&|c| c.database = "nope".into())],
            code: Code::NotFound,
            needle: "nope",
        },
        Bad {
            name: "sample rate 0",
            requests: vec![cfg(&|c| c.sample_rate = 0)],
            code: Code::InvalidArgument,
            needle: "sample rate",
        },
        Bad {
            name: "sample rate above 192 kHz",
            requests: vec![cfg(&|c| c.sample_rate = 192_001)],
            code: Code::InvalidArgument,
            needle: "sample rate",
        },
        Bad {
            name: "no encoding",
            requests: vec![cfg(&|c| c.encoding = 0)],
            code: Code::InvalidArgument,
            needle: "encoding",
        },
        Bad {
            name: "an odd byte count",
            requests: vec![ok(), audio(&[0; 3201])],
            code: Code::InvalidArgument,
            needle: "whole number",
        },
        Bad {
            name: "NaN samples",
            requests: vec![nan_config, audio(&f32::NAN.to_le_bytes().repeat(400))],
            code: Code::InvalidArgument,
            needle: "finite",
        },
        Bad {
            name: "words out of order",
            requests: vec![ok(), w("b", 2.0, 2.2), w("a", 1.0, 1.2)],
            code: Code::InvalidArgument,
            needle: "order",
        },
        Bad {
            name: "a word far in the future",
            requests: vec![ok(), w("later", 500.0, 500.5)],
            code: Code::InvalidArgument,
            needle: "past the audio",
        },
        Bad {
            name: "an oversized message",
            requests: vec![ok(), audio(&vec![0; 300_000])],
            code: Code::InvalidArgument,
            needle: "",
        },
        Bad {
            name: "a chunk over 10 s",
            requests: vec![
                cfg(&|c| c.sample_rate = 8000),
                audio(&vec![0; 2 * 8000 * 11]),
            ],
            code: Code::InvalidArgument,
            needle: "per chunk",
        },
        Bad {
            name: "an unknown joint",
            requests: vec![cfg(&|c| {
                c.controls = Some(pb::Controls {
                    heights: vec![pb::HeightConstraint {
                        joint: "Tail".into(),
                        height: 1.0,
                        above: true,
                    }],
                    ..Default::default()
                })
            })],
            code: Code::InvalidArgument,
            needle: "Tail",
        },
        Bad {
            name: "the end before any audio",
            requests: vec![ok(), end()],
            code: Code::InvalidArgument,
            needle: "without audio",
        },
    ];
    // The healthy stream is paced so that it runs while the bad ones fail.
    let healthy = {
        let requests = healthy_requests(&bytes, &words, 11);
        let server = &server;
        async move { run_stream(server, requests, Duration::from_millis(5)).await }
    };
    let bad = async {
        for case in cases {
            let got = run_stream(&server, case.requests, Duration::ZERO).await;
            let status = got
                .status
                .unwrap_or_else(|| panic!("{}: the stream did not fail", case.name));
            assert_eq!(status.code(), case.code, "{}: {status:?}", case.name);
            assert!(
                status.message().contains(case.needle),
                "{}: {:?}",
                case.name,
                status.message()
            );
        }
    };
    let (got, ()) = tokio::join!(healthy, bad);
    check_complete(&got, &want, frames);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn a_client_that_leaves_frees_its_session_and_a_full_server_refuses_at_once() {
    if !ready() {
        return;
    }
    let server = Server::start(&["--max-streams", "1"]);
    let mut client = client(&server).await;
    let (tx, rx) = mpsc::channel(16);
    tx.send(msg(pb::stream_request::Event::Config(config(1))))
        .await
        .expect("send");
    tx.send(audio(&[0; 3200])).await.expect("send");
    let mut responses = client
        .stream_gestures(ReceiverStream::new(rx))
        .await
        .expect("stream")
        .into_inner();
    let first = responses
        .message()
        .await
        .expect("header")
        .expect("a message");
    assert!(matches!(
        first.event,
        Some(pb::stream_response::Event::Header(_))
    ));
    assert_eq!(active_streams(&server).await, 1);

    // A second stream is refused at once.
    let got = run_stream(
        &server,
        vec![msg(pb::stream_request::Event::Config(config(1)))],
        Duration::ZERO,
    )
    .await;
    assert_eq!(got.status.map(|s| s.code()), Some(Code::ResourceExhausted));

    // The first client leaves without its end marker.
    drop(responses);
    drop(tx);
    drop(client);
    let start = Instant::now();
    while active_streams(&server).await != 0 {
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "the session was not freed"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn an_idle_stream_times_out() {
    if !ready() {
        return;
    }
    let server = Server::start(&["--idle-timeout-seconds", "0.5"]);
    let started = Instant::now();
    let got = run_stream(
        &server,
        vec![msg(pb::stream_request::Event::Config(config(1)))],
        Duration::ZERO,
    )
    .await;
    assert_eq!(got.status.map(|s| s.code()), Some(Code::DeadlineExceeded));
    assert!(started.elapsed() < Duration::from_secs(5));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs the text encoder and default database made by scripts/setup.sh"]
async fn sigterm_ends_running_streams_with_unavailable_within_the_grace() {
    if !ready() {
        return;
    }
    let mut server = Server::start(&["--shutdown-grace-seconds", "1"]);
    let mut client = client(&server).await;
    let (tx, rx) = mpsc::channel(16);
    tx.send(msg(pb::stream_request::Event::Config(config(1))))
        .await
        .expect("send");
    tx.send(audio(&[0; 3200])).await.expect("send");
    let mut responses = client
        .stream_gestures(ReceiverStream::new(rx))
        .await
        .expect("stream")
        .into_inner();
    responses
        .message()
        .await
        .expect("header")
        .expect("a message");
    let signalled = Instant::now();
    server.terminate();
    let status = loop {
        match responses.message().await {
            Ok(Some(_)) => continue,
            Ok(None) => panic!("the stream ended without a status"),
            Err(status) => break status,
        }
    };
    let took = signalled.elapsed();
    assert_eq!(status.code(), Code::Unavailable, "{status:?}");
    assert!(status.message().contains("shutting down"), "{status:?}");
    assert!(took < Duration::from_secs(3), "{took:?}");
    drop(tx);
    let exit = server
        .wait_exit(Duration::from_secs(10))
        .expect("the server exits");
    assert!(exit.success(), "{exit:?}");
}
