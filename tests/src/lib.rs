//! End-to-end tests live in `tests/tests/`; this crate only ties the workspace members together.
