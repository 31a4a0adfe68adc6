//! The BVH reader on arbitrary text: an error or a motion, never a panic; a motion it reads
//! is written back by the BVH writer and read again to the same shape.
#![no_main]

use libfuzzer_sys::fuzz_target;
use qpgesture::motion::{bvh, JointMap};
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let path = Path::new("fuzz.bvh");
    let Ok((motion, _warnings)) = bvh::parse(&text, path) else {
        return;
    };
    // What loading a take does next: find the canonical joints.
    let _ = JointMap::resolve(&motion.skeleton);
    let written = bvh::to_string(&motion);
    let (again, _) = match bvh::parse(&written, path) {
        Ok(m) => m,
        Err(e) => panic!("the writer's output does not read back: {e}\n{written}"),
    };
    assert_eq!(again.skeleton.joints.len(), motion.skeleton.joints.len());
    assert_eq!(again.frames.len(), motion.frames.len());
});
