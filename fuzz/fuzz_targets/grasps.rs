#![no_main]
//! The grasps file of INTERFACE.md: parsed and checked, never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = graspmatch_pipeline::files::parse_grasps(text, std::path::Path::new("fuzz.json"));
    }
});
