//! Helpers shared by the workspace-level tests.

use std::path::PathBuf;

/// `tests/fixtures/NAME`: Gymnasium-recorded data copied into the project (see its README).
pub fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures").join(name)
}
