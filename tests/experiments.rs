//! Cross-crate integration tests (filled in below).
