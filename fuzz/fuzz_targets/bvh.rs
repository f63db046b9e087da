//! The BVH parser on arbitrary text: an error or a file of finite numbers, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use mvae::bvh::Bvh;

fuzz_target!(|text: &str| {
    if let Ok(b) = Bvh::parse(text, "fuzz.bvh") {
        assert!(b.motion.iter().all(|x| x.is_finite()) && b.frame_time.is_finite() && b.frame_time > 0.0);
        assert!(b.joints.iter().all(|j| j.offset.iter().all(|v| v.is_finite())));
        assert_eq!(b.motion.len(), b.num_frames() * b.num_channels);
    }
});
