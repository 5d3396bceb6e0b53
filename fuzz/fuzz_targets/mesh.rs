#![no_main]
//! STL, OBJ and PLY mesh readers.
use libfuzzer_sys::fuzz_target;
mod common;

fuzz_target!(|data: &[u8]| {
    let Some((&kind, rest)) = data.split_first() else { return };
    let ext = ["stl", "obj", "ply"][kind as usize % 3];
    let p = common::file(rest, ext);
    let _ = graspmatch_geometry::Mesh::load(&p, 1.0);
});
