//! A stream fed arbitrary requests: the input is read as a sequence of length-delimited
//! protobuf `StreamRequest`s (what a gRPC client sends; one that does not decode is a transport
//! error, as on the wire), and the sequence goes through the transport-neutral driver and the
//! session with the real default models and database. Whatever the requests, the stream ends
//! honestly: at most one header and first, steps after it, and an end or an error last.
//!
//! Audio is bounded so that one input stays short: a chunk keeps at most `MAX_CHUNK_BYTES`
//! and a stream `MAX_AUDIO_BYTES` (later chunks are dropped), with at most `MAX_MESSAGES`.
#![no_main]

use futures::stream;
use libfuzzer_sys::fuzz_target;
use prost::Message;
use qpgesture::database::default_path;
use qpgesture::models::{default_dir, ModelSet, SessionConfig};
use qpgesture::retarget::Rigs;
use qpgesture::server::driver::{self, Inbound, Outbound};
use qpgesture::server::metrics::Metrics;
use qpgesture::server::pool::ComputePool;
use qpgesture::server::proto as pb;
use qpgesture::server::state::AppState;
use qpgesture::server::{convert, Limits};
use qpgesture::stream::ServedDatabase;
use qpgesture::{Error, Result};
use std::collections::BTreeMap;
use std::sync::{Arc, OnceLock};
use tokio::runtime::Runtime;

const MAX_MESSAGES: usize = 32;
const MAX_CHUNK_BYTES: usize = 16 << 10;
const MAX_AUDIO_BYTES: usize = 64 << 10;

struct Server {
    runtime: Runtime,
    state: Arc<AppState>,
}

fn load() -> Result<Server> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .build()
        .map_err(|e| Error::Internal(format!("runtime: {e}")))?;
    let models = ModelSet::load(default_dir(), &SessionConfig::default())?;
    let served = ServedDatabase::load("default", &default_path(), models)?;
    let databases = BTreeMap::from([("default".to_string(), Arc::new(served))]);
    let rigs = Rigs::builtin()?;
    let state = AppState::new(
        databases,
        "default".into(),
        Limits::default(),
        ComputePool::new(1, 4)?,
        Arc::new(Metrics::new()),
        BTreeMap::new(),
        rigs,
    );
    state.set_ready(true);
    Ok(Server {
        runtime,
        state: Arc::new(state),
    })
}

fn server() -> &'static Server {
    static SERVER: OnceLock<Server> = OnceLock::new();
    SERVER.get_or_init(|| match load() {
        Ok(s) => s,
        Err(e) => panic!("the default models and database (scripts/setup.sh makes them): {e}"),
    })
}

/// The client's messages as the driver gets them, bounded as the module says.
fn requests(mut data: &[u8]) -> Vec<Result<Inbound>> {
    let mut out = Vec::new();
    let mut audio = 0usize;
    while !data.is_empty() && out.len() < MAX_MESSAGES {
        let mut request = match pb::StreamRequest::decode_length_delimited(&mut data) {
            Ok(r) => r,
            Err(e) => {
                out.push(Err(Error::invalid(format!(
                    "a message that does not decode: {e}"
                ))));
                break;
            }
        };
        if let Some(pb::stream_request::Event::Audio(chunk)) = &mut request.event {
            chunk
                .data
                .truncate(MAX_CHUNK_BYTES.min(MAX_AUDIO_BYTES - audio));
            if chunk.data.is_empty() && audio == MAX_AUDIO_BYTES {
                continue;
            }
            audio += chunk.data.len();
        }
        out.push(convert::inbound(request));
    }
    out
}

/// Header first if any, steps after it, and an end or an error last (nothing after either).
fn check_ending(outputs: &[Result<Outbound>]) {
    for (i, o) in outputs.iter().enumerate() {
        let last = i + 1 == outputs.len();
        match o {
            Ok(Outbound::Header(_)) => assert_eq!(i, 0, "a header after other output"),
            Ok(Outbound::Step(_)) => assert!(
                matches!(outputs[0], Ok(Outbound::Header(_))),
                "a step without a header first"
            ),
            Ok(Outbound::End(_)) => assert!(last, "output after the end"),
            Err(e) => assert!(last, "output after the error {e}"),
            Ok(Outbound::Warning { .. }) => {}
        }
    }
}

// The models and database load before the first input (libFuzzer's initialisation), so that
// their loading does not count against the first input's timeout.
fuzz_target!(init: { server(); }, |data: &[u8]| {
    let server = server();
    let inbound = requests(data);
    let state = server.state.clone();
    let outputs = server.runtime.block_on(async move {
        let permit = match state.admit("fuzz") {
            Ok(p) => p,
            Err(e) => panic!("no room for a stream on an idle server: {e}"),
        };
        let (tx, mut rx) = driver::outbound(state.limits.output_queue);
        let drive = driver::drive(state.clone(), permit, stream::iter(inbound), tx);
        let collect = async {
            let mut outputs = Vec::new();
            while let Some(o) = rx.recv().await {
                outputs.push(o);
            }
            outputs
        };
        tokio::join!(drive, collect).1
    });
    if std::env::var_os("QPGESTURE_FUZZ_SHOW").is_some() {
        show(&outputs);
    }
    check_ending(&outputs);
});

/// What a stream gave, one line per message (`QPGESTURE_FUZZ_SHOW=1`, for checking seeds).
fn show(outputs: &[Result<Outbound>]) {
    for o in outputs {
        match o {
            Ok(Outbound::Header(_)) => eprintln!("header"),
            Ok(Outbound::Step(s)) => eprintln!("step {:?}", s.record.choice.codes),
            Ok(Outbound::Warning { code, message }) => eprintln!("warning {code}: {message}"),
            Ok(Outbound::End(e)) => eprintln!("end after {} steps", e.stats.steps),
            Err(e) => eprintln!("error {e}"),
        }
    }
}
