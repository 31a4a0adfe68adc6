# qpgesture server image. Build from the repository root, after `bash scripts/setup.sh` (which
# puts the ONNX Runtime library in .runtime/onnxruntime/ and the exported text encoder and the
# default database in models/default/, none of them committed):
#
#   docker build -f docker/Dockerfile -t qpgesture .
#   docker run --rm -p 50051:50051 -p 8080:8080 qpgesture
#
# No test builds this image (see docker/README.md).

ARG RUST_VERSION=1.95
ARG DEBIAN=bookworm

# --- builder: the release binary (build.rs needs protoc for the gRPC code) -----------------------
FROM rust:${RUST_VERSION}-${DEBIAN} AS builder
RUN apt-get update \
 && apt-get install -y --no-install-recommends protobuf-compiler \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY Cargo.toml Cargo.lock build.rs ./
COPY proto proto
COPY src src
# Cargo.toml names these bench targets; the manifest does not parse without them.
COPY benches benches
RUN cargo build --release --locked --bin qpgesture \
 && strip target/release/qpgesture

# --- runtime -------------------------------------------------------------------------------------
FROM debian:${DEBIAN}-slim
# curl for the HEALTHCHECK; libstdc++ (for ONNX Runtime) comes with the base image.
RUN apt-get update \
 && apt-get install -y --no-install-recommends curl ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --user-group --home-dir /opt/qpgesture --shell /usr/sbin/nologin qpgesture
COPY --from=builder /src/target/release/qpgesture /usr/local/bin/qpgesture
# The library `ort` dlopens at run time (load-dynamic), as the real file rather than the symlink.
COPY .runtime/onnxruntime/libonnxruntime.so.1.31.1 /opt/qpgesture/lib/libonnxruntime.so
# The default models (cards, ONNX files, tokenizer) and the default database.
COPY models/default/ /opt/qpgesture/models/
# The binary's compiled-in defaults point into the build tree; these point into the image.
ENV QPGESTURE_ORT_LIB=/opt/qpgesture/lib/libonnxruntime.so \
    QPGESTURE_MODELS=/opt/qpgesture/models \
    QPGESTURE_DB=/opt/qpgesture/models/synthetic.qpgdb \
    QPGESTURE_GRPC_ADDR=0.0.0.0:50051 \
    QPGESTURE_HTTP_ADDR=0.0.0.0:8080
USER qpgesture
WORKDIR /opt/qpgesture
EXPOSE 50051 8080
# /healthz is "alive"; /readyz (models and databases warmed) is the one for load balancers.
HEALTHCHECK --interval=10s --timeout=3s --start-period=30s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
# SIGTERM drains running streams for up to QPGESTURE_SHUTDOWN_GRACE_SECONDS (10 s).
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/qpgesture"]
CMD ["serve"]
