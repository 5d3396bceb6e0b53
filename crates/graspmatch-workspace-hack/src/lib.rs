//! No code: this crate exists for its `Cargo.toml`, which asks for the union of the features
//! that the repository's builds resolve for their shared dependencies (see the manifest and
//! `scripts/check-features.py`).
