//! Generates the gRPC code of `proto/qpgesture/v1/gesture.proto` (needs `protoc`, which
//! `scripts/setup.sh` installs), with a descriptor set for server reflection.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR")?);
    println!("cargo:rerun-if-changed=proto/qpgesture/v1/gesture.proto");
    tonic_prost_build::configure()
        .file_descriptor_set_path(out.join("qpgesture_descriptor.bin"))
        .compile_protos(&["proto/qpgesture/v1/gesture.proto"], &["proto"])?;
    Ok(())
}
