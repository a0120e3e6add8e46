//! The Python package (`python/`): runs `python/run-tests`, which makes the virtual environment
//! `python/.venv` if needed, builds and installs the package with maturin and runs its pytest
//! suite and example notebook. Nothing is skipped: without Python 3.11+ and pip (or PyPI) the
//! test fails with the script's reason.

use std::path::Path;
use std::process::Command;

#[test]
fn python_package_tests_pass() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the tests crate sits in the workspace");
    let script = root.join("python").join("run-tests");
    let status = Command::new("bash")
        .arg(&script)
        .current_dir(root)
        .status()
        .unwrap_or_else(|e| panic!("cannot run bash {}: {e}", script.display()));
    assert!(
        status.success(),
        "{} failed ({status}): see its output above (python-tests: ...)",
        script.display()
    );
}
