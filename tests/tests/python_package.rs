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
    // The command-line tools the suite compares against: this build's, beside the test's
    // `deps/` directory (`cargo test --workspace` builds them), so that the script needs no
    // cargo build of its own under this command's lock.
    let tools = std::env::current_exe()
        .expect("the test's own path")
        .parent()
        .and_then(Path::parent)
        .expect("the test runs from target/PROFILE/deps")
        .to_path_buf();
    for tool in ["render-scene", "analyze", "study"] {
        assert!(
            tools.join(tool).is_file(),
            "{} is missing: run the whole `cargo test --workspace` (or `cargo build --bins` first)",
            tools.join(tool).display()
        );
    }
    let status = Command::new("bash")
        .arg(&script)
        .env("SHAPECUBE_TOOLS", &tools)
        .current_dir(root)
        .status()
        .unwrap_or_else(|e| panic!("cannot run bash {}: {e}", script.display()));
    assert!(
        status.success(),
        "{} failed ({status}): see its output above (python-tests: ...)",
        script.display()
    );
}
