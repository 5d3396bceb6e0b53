#![no_main]
//! The database file reader: every check runs before any byte is trusted.
use libfuzzer_sys::fuzz_target;
mod common;

fuzz_target!(|data: &[u8]| {
    let p = common::file(data, "gmdb");
    if let Ok(db) = graspmatch_db::Database::open(&p) {
        let _ = db.verify_grids();
        for i in 0..db.len().min(4) {
            let _ = db.entry(i);
        }
    }
});
