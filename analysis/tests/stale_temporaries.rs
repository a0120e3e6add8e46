//! A run's start removes the temporaries of dead writers, and only those: a temporary whose
//! writer's process is gone and which has gone untouched for `STALE_AFTER` is removed; one of
//! a live process (this test's), a fresh one (perhaps another machine's writer on a shared
//! file system) and every other file are kept.

use std::fs::File;
use std::path::Path;
use std::time::SystemTime;

use analysis::study::stale::{STALE_AFTER, remove_stale_temporaries};

/// The pid of a process that has exited.
fn dead_pid() -> u32 {
    let mut child = std::process::Command::new("true").spawn().unwrap();
    let pid = child.id();
    child.wait().unwrap();
    assert!(!Path::new(&format!("/proc/{pid}")).exists());
    pid
}

fn touch(path: &Path, age_s: u64) {
    let file = File::create(path).unwrap();
    let when = SystemTime::now() - std::time::Duration::from_secs(age_s);
    file.set_modified(when).unwrap();
}

#[test]
#[cfg(target_os = "linux")]
fn dead_writers_old_temporaries_are_removed_and_nothing_else() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    let cube = out.join("cube");
    let deep = out.join("points/abc/renders");
    std::fs::create_dir_all(&cube).unwrap();
    std::fs::create_dir_all(&deep).unwrap();
    let dead = dead_pid();
    let live = std::process::id();
    let old = STALE_AFTER.as_secs() + 60;
    let stale = [
        cube.join(format!(".1-9-9.obj.tmp{dead}")),
        cube.join(format!(".9-9-1.obj.tmp{dead}")),
        deep.join(format!(".1-5-5_x.png.tmp{dead}")),
        out.join(format!(".results.csv.tmp{dead}")),
    ];
    let kept = [
        cube.join(format!(".5-5-5.obj.tmp{live}")),
        cube.join(format!(".5-5-9.obj.tmp{dead}x")),
        cube.join("1-9-9.obj"),
        cube.join(".hidden"),
    ];
    for p in stale.iter().chain(&kept) {
        touch(p, old);
    }
    // A dead pid's temporary modified just now: kept, its writer may be on another machine.
    let fresh = cube.join(format!(".1-1-1.obj.tmp{dead}"));
    touch(&fresh, 0);

    let mut removed = remove_stale_temporaries(out).unwrap();
    removed.sort();
    let mut expected = stale.to_vec();
    expected.sort();
    assert_eq!(removed, expected);
    for p in &stale {
        assert!(!p.exists(), "{} is still there", p.display());
    }
    for p in kept.iter().chain([&fresh]) {
        assert!(p.exists(), "{} was removed", p.display());
    }
    // Nothing left to remove; a missing directory has nothing either.
    assert!(remove_stale_temporaries(out).unwrap().is_empty());
    assert!(
        remove_stale_temporaries(&out.join("none"))
            .unwrap()
            .is_empty()
    );
}
