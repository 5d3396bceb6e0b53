#![no_main]
//! Pose and intrinsics JSON, and the checks after parsing.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(p) = serde_json::from_slice::<graspmatch_sensor::PoseJson>(data) {
        let _ = p.to_pose();
    }
    if let Ok(i) = serde_json::from_slice::<graspmatch_sensor::Intrinsics>(data) {
        let _ = i.validate();
    }
});
