//! The gRPC front end: `GestureService` over the driver, with health and reflection.

use super::auth;
use super::convert;
use super::driver::{self, Outbound};
use super::errors::grpc_status;
use super::generate::{generate, GenerateJob};
use super::proto as pb;
use super::state::AppState;
use futures::{Stream, StreamExt};
use std::pin::Pin;
use std::sync::Arc;
use tonic::{Request, Response, Status, Streaming};

#[derive(Debug, Clone)]
pub struct GrpcService {
    state: Arc<AppState>,
}

impl GrpcService {
    pub fn new(state: Arc<AppState>) -> GrpcService {
        GrpcService { state }
    }
}

type ResponseStream = Pin<Box<dyn Stream<Item = Result<pb::StreamResponse, Status>> + Send>>;

#[tonic::async_trait]
impl pb::gesture_service_server::GestureService for GrpcService {
    type StreamGesturesStream = ResponseStream;

    async fn stream_gestures(
        &self,
        request: Request<Streaming<pb::StreamRequest>>,
    ) -> Result<Response<ResponseStream>, Status> {
        let access = auth::grpc::access_of(&request)?;
        let refused = |e: crate::Error| {
            self.state.metrics.error(e.kind());
            grpc_status(&e)
        };
        let key_permit = access.admit().map_err(refused)?;
        let permit = self.state.admit("grpc").map_err(refused)?;
        let inbound = request.into_inner().map(|m| match m {
            Ok(m) => convert::inbound(m),
            Err(status) => Err(status_error(status)),
        });
        let default = self.state.default_database.clone();
        let inbound = auth::Guarded::new(Box::pin(inbound), access, key_permit, default);
        let (tx, rx) = driver::outbound(self.state.limits.output_queue);
        tokio::spawn(driver::drive(self.state.clone(), permit, inbound, tx));
        let out = rx
            .into_stream()
            .map(|item: crate::Result<Outbound>| match item {
                Ok(o) => Ok(convert::outbound(o)),
                Err(e) => Err(grpc_status(&e)),
            });
        Ok(Response::new(Box::pin(out)))
    }

    async fn generate(
        &self,
        request: Request<pb::GenerateRequest>,
    ) -> Result<Response<pb::GenerateResponse>, Status> {
        let access = auth::grpc::access_of(&request)?;
        let r = request.into_inner();
        let job = GenerateJob {
            database: r.database,
            wav: r.wav,
            words: r.words.into_iter().map(convert::word).collect(),
            seed: r.seed,
            controls: convert::controls(r.controls),
            frames: convert::frame_format(r.frame_format).map_err(|e| grpc_status(&e))?,
            file: r.bvh.then_some(crate::retarget::OutputKind::Bvh),
            target: r.target,
        };
        let result = generate(&self.state, &access, job, "grpc")
            .await
            .map_err(|e| grpc_status(&e))?;
        let steps = convert::generated_steps(&result);
        Ok(Response::new(pb::GenerateResponse {
            steps,
            frames: result.total_frames,
            fps: result.fps,
            bvh: result
                .file
                .map(|b| String::from_utf8_lossy(&b).into_owned())
                .unwrap_or_default(),
            target: result.target,
            joints: result.joints.iter().map(convert::joint).collect(),
        }))
    }

    async fn list_databases(
        &self,
        _request: Request<pb::ListDatabasesRequest>,
    ) -> Result<Response<pb::ListDatabasesResponse>, Status> {
        let databases = convert::database_infos(&self.state);
        Ok(Response::new(pb::ListDatabasesResponse { databases }))
    }
}

/// A transport error on the request stream as the core's error.
fn status_error(status: Status) -> crate::Error {
    match status.code() {
        tonic::Code::Cancelled => {
            crate::Error::Unavailable("the client cancelled the stream".into())
        }
        tonic::Code::OutOfRange | tonic::Code::ResourceExhausted => crate::Error::invalid(format!(
            "a message the server cannot take: {}",
            status.message()
        )),
        _ => crate::Error::invalid(format!("a malformed message: {}", status.message())),
    }
}
