//! Workspace-level integration tests for wallsph live in `tests/tests/`; this library is empty
//! on purpose and only exists so the package has a target.
