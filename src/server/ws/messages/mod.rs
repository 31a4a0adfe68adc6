//! The JSON messages of the WebSocket stream and of `POST /v1/generate`: gesture.proto's
//! messages in proto3 JSON naming (lowerCamelCase fields, enums by name). They convert to and
//! from the gRPC messages so that every transport goes through `convert.rs`.
//!
//! Departures from strict proto3 JSON, for clients' convenience: the server writes every field
//! (also defaults), and writes uint64 fields as JSON numbers (all far below 2^53); `seed` is
//! read from a number or a string; enums are read by name or by number; a frame is an array of
//! numbers rather than `{"values": [...]}`.

mod client;
mod server;

pub use client::*;
pub use server::*;
