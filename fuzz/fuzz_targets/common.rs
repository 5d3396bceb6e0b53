/// Writes `data` to a per-process temporary file with extension `ext` and returns its path.
pub fn file(data: &[u8], ext: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!("graspmatch-fuzz-{}.{ext}", std::process::id()));
    std::fs::write(&p, data).expect("temp file");
    p
}
