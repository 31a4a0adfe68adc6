//! The generated gRPC types and service of `proto/qpgesture/v1/gesture.proto`.
#![allow(clippy::all, clippy::too_many_lines, missing_docs)]

tonic::include_proto!("qpgesture.v1");

/// The encoded descriptor set, for server reflection.
pub const FILE_DESCRIPTOR_SET: &[u8] = tonic::include_file_descriptor_set!("qpgesture_descriptor");
