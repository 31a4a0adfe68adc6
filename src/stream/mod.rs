//! The streaming session (DESIGN.md §7): the step engine fed chunk by chunk, with the bounded
//! word wait, for any front end.
//!
//! - [`pcm`]: audio bytes to samples.
//! - [`served`]: a database loaded for serving.
//! - [`session`]: one stream.

pub mod pcm;
pub mod served;
pub mod session;

pub use pcm::Encoding;
pub use served::ServedDatabase;
pub use session::{
    FrameFormat, Output, Session, SessionEnd, SessionStats, StepOutput, StepTimings,
    StreamSettings, MAX_CHANNELS, MAX_SAMPLE_RATE,
};
