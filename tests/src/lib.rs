//! End-to-end tests live in `tests/tests/`; this crate ties the workspace members together and
//! holds the documentation check ([`docs`]) that `tests/tests/docs.rs` runs on the repository.

pub mod docs;
