//! The streaming session: the step engine fed chunk by chunk, with the bounded
//! word wait, for any front end.
//!
//! - [`limits`]: bounds on what a client sends.
//! - [`pcm`]: audio bytes to samples.
//! - [`request`]: a stream's configuration as a client states it.
//! - [`served`]: a database loaded for serving.
//! - [`session`]: one stream.

// No function here over 100 lines of code or 7 arguments (the thresholds are in clippy.toml).
#![warn(clippy::too_many_lines)]

pub mod format;
pub mod header;
pub mod limits;
pub mod pcm;
pub mod request;
pub mod served;
pub mod session;

pub use format::format_frames;
pub use header::{JointInfo, StreamHeader};
pub use limits::{InputLimits, WordBudget};
pub use pcm::Encoding;
pub use request::{ControlsRequest, HeightRequest, RequestBounds, StreamRequest};
pub use served::ServedDatabase;
pub use session::{
    FrameFormat, Output, Session, SessionEnd, SessionStats, StepOutput, StepTimings,
    StreamSettings, MAX_CHANNELS, MAX_SAMPLE_RATE,
};
