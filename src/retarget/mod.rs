//! Retargeting: motion on the database's skeleton carried to another rig, rest-pose aware and
//! frame by frame, knowing nothing of any transport.
//!
//! - [`rig`]: a target rig (rest skeleton and which bones play which humanoid part).
//! - [`builtin`]: `vrm`, `mixamo`, `ue5`, `smplx`; [`custom`]: rigs from VRM, glTF, BVH or a
//!   JSON bone map; [`registry`]: rigs by name.
//! - [`solver`]: the retarget of one pose ([`Retargeter`]).
//! - [`take`]: a whole motion retargeted, and its files: BVH, glTF binary, SMPL-X `.npz`
//!   ([`gltf`], [`npz`], [`smplx`]).

pub mod builtin;
pub mod custom;
pub mod gltf;
pub mod npz;
pub mod registry;
pub mod rig;
pub mod smplx;
pub mod solver;
pub mod take;

pub use registry::{Rigs, DATABASE_TARGET};
pub use rig::{Arm, BoneMap, Rig, RigJoint, RigSkeleton};
pub use solver::Retargeter;
pub use take::{OutputKind, TargetMotion};
