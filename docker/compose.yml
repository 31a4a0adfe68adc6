# The server on the default models and database: `docker compose -f docker/compose.yml up --build`
# from the repository root (after `bash scripts/setup.sh`). Not run here (no Docker engine).
services:
  qpgesture:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: qpgesture:latest
    ports:
      - "50051:50051" # gRPC: qpgesture.v1.GestureService, grpc.health.v1, reflection
      - "8080:8080" # HTTP: /v1/stream (WebSocket), /healthz, /readyz, /metrics, /v1/info
    environment:
      QPGESTURE_MAX_STREAMS: "256"
      QPGESTURE_SHUTDOWN_GRACE_SECONDS: "10"
      RUST_LOG: "info,ort=warn"
    # A little longer than the drain grace, so that SIGKILL never cuts a draining stream.
    stop_grace_period: 15s
    read_only: true
    restart: unless-stopped
