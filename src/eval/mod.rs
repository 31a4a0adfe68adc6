//! `qpgesture eval`: objective metrics of generated against natural motion.
//!
//! Every metric reads [`EvalMotion`]: the 15 canonical joints' positions in cm, root-relative
//! and heading-free ([`positions`]). One module per metric, each documenting its definition:
//! [`hellinger`] (joint-speed histograms), [`jerk`] (average jerk and acceleration),
//! [`frechet`] (FGD on raw positions, and the formula for [`feature`]'s FGD on motion-encoder
//! latents), [`diversity`] (BEAT's L1div), [`smoothness`] (acceleration at step joins) and
//! [`liveliness`] (wrist speeds, idle time, both hands, head motion, gesture space, repeats,
//! wrist height, frame steps).
//! [`report`] runs them all over two sets of BVH files ([`render`]: as text, [`plots`]: the
//! data for plots); [`speech`] holds the metrics that need the speech (beat alignment, the
//! synthetic speaker's appropriateness); [`corpus_positions`] writes the positions of a corpus
//! for training the motion encoder.

pub mod corpus_positions;
pub mod derivative;
pub mod diversity;
pub mod feature;
pub mod frechet;
pub mod hellinger;
pub mod jerk;
pub mod liveliness;
pub mod plots;
pub mod positions;
pub mod render;
pub mod report;
pub mod smoothness;
pub mod speech;

pub use positions::{gesture_speed, positions, read_positions, EvalMotion, ARM_JOINTS};
pub use report::{evaluate, EvalOptions, EvalReport};
