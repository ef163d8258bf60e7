//! The guides under `docs/`, compiled and run as doc tests (`cargo test -p seek-tests --doc`).

#[doc = include_str!("../docs/embedding.md")]
pub mod embedding {}

#[doc = include_str!("../docs/design.md")]
pub mod design {}
