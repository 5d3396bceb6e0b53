#![no_main]
//! PCD and PLY cloud readers: any bytes give a cloud or an error, never a panic.
use libfuzzer_sys::fuzz_target;
mod common;

fuzz_target!(|data: &[u8]| {
    let Some((&kind, rest)) = data.split_first() else { return };
    let p = common::file(rest, if kind % 2 == 0 { "pcd" } else { "ply" });
    let _ = graspmatch_sensor::io::read_cloud(&p);
});
