//! The WebSocket stream's JSON text frames on arbitrary text: `client_text` gives an error or
//! the gRPC request it stands for, and that request converts to what the driver takes (a
//! config also to session settings, with a default server's bounds against the canonical
//! joints and the built-in rigs), never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use qpgesture::motion::CANONICAL_JOINTS;
use qpgesture::retarget::Rigs;
use qpgesture::server::driver::{request_bounds, Inbound};
use qpgesture::server::metrics::Metrics;
use qpgesture::server::pool::ComputePool;
use qpgesture::server::state::AppState;
use qpgesture::server::ws::messages::client_text;
use qpgesture::server::{convert, Limits};
use std::collections::BTreeMap;
use std::sync::{Arc, OnceLock};

/// A server with the default limits and the built-in rigs, and no database (none is needed to
/// check a config against a database's joints).
fn server() -> &'static AppState {
    static STATE: OnceLock<AppState> = OnceLock::new();
    STATE.get_or_init(|| {
        let (pool, rigs) = match (ComputePool::new(1, 1), Rigs::builtin()) {
            (Ok(p), Ok(r)) => (p, r),
            (Err(e), _) | (_, Err(e)) => panic!("the fuzz target's server: {e}"),
        };
        let metrics = Arc::new(Metrics::new());
        let (databases, text) = (BTreeMap::new(), BTreeMap::new());
        AppState::new(
            databases,
            String::new(),
            Limits::default(),
            pool,
            metrics,
            text,
            rigs,
        )
    })
}

fuzz_target!(|data: &[u8]| {
    // A WebSocket text frame is valid UTF-8 (the transport refuses others).
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(request) = client_text(text) else {
        return;
    };
    let Ok(inbound) = convert::inbound(request) else {
        return;
    };
    if let Inbound::Config(config) = inbound {
        let state = server();
        let joints: Vec<String> = CANONICAL_JOINTS.iter().map(|j| j.to_string()).collect();
        let _ = config.settings(&request_bounds(state), &joints, &state.rigs);
    }
});
