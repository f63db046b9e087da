//! The safetensors readers (dataset, model, policy) on arbitrary bytes: an error or a valid file
//! of finite numbers, never a panic. A valid model must also decode one step to finite numbers.
#![no_main]
use libfuzzer_sys::fuzz_target;
use mvae::controller::policy::Policy;
use mvae::dataset::Dataset;
use mvae::model::motion_model::MotionModel;

fuzz_target!(|bytes: &[u8]| {
    if let Ok(d) = Dataset::from_bytes(bytes) {
        assert!(d.frames.iter().chain(&d.norm.mean).chain(&d.norm.std).all(|x| x.is_finite()));
        assert!(d.clips.iter().all(|c| c.start < c.end && c.end <= d.num_frames()));
    }
    if let Ok(m) = MotionModel::from_bytes(bytes) {
        let (next, _) = m.decode_slices(mvae::model::Condition::Rows(&vec![0.0; m.frame_size()]), &vec![0.5; m.latent_size()], 1);
        assert!(next.iter().all(|x| x.is_finite()));
    }
    if let Ok(p) = Policy::from_bytes(bytes) {
        let obs = vec![0.1; p.info.config.observation];
        if let Ok(a) = p.act(&obs, 1) {
            assert!(a.iter().all(|x| x.is_finite()));
        }
    }
});
