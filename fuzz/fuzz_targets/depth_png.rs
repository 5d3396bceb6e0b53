#![no_main]
//! The 16-bit depth PNG reader.
use libfuzzer_sys::fuzz_target;
mod common;

fuzz_target!(|data: &[u8]| {
    let p = common::file(data, "png");
    let i = graspmatch_sensor::Intrinsics { width: 8, height: 8, fx: 4.0, fy: 4.0, cx: 4.0, cy: 4.0 };
    let _ = graspmatch_sensor::io::read_depth_png(&p, &i, 0.001);
});
