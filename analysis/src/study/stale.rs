//! Removing the temporaries of killed writers.
//!
//! Every output is written atomically: into a temporary sibling `.NAME.tmpPID`
//! ([`renderer::output::temporary_sibling`], PID the writer's process id) that is renamed into
//! place once complete. A writer killed mid-write leaves its temporary behind; a run removes
//! those of dead writers from its output directory when it starts.
//!
//! The rule, and why it never removes a temporary that is still being written:
//!
//! 1. **No live process has the PID** (on Linux: `/proc/PID` does not exist). A live writer's
//!    process exists, so its file is kept. A PID that has been reused by another process also
//!    keeps the file: that errs toward keeping, and a later run removes it once the PID is
//!    free. Where `/proc` is not there to ask (not Linux), nothing is removed.
//! 2. **The file has not been modified for [`STALE_AFTER`].** Shards may share an output
//!    directory across machines (a cluster's shared file system), and a writer on another
//!    machine is not a process here: rule 1 alone would take its file. A temporary lives only
//!    while one output is encoded and written (seconds: it is written as it is encoded and
//!    renamed at once), and every write moves its modification time, so one untouched for
//!    minutes has no writer anywhere.
//!
//! Anything else (other names, directories, files of a live PID or fresh ones) is left alone.

use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use crate::error::{AnalysisError, Result};

/// How long a temporary must have gone unmodified before a dead writer's file is removed.
pub const STALE_AFTER: Duration = Duration::from_secs(300);

/// How deep below the directory given the temporaries are looked for: enough for a sweep's
/// `points/KEY/renders/`.
const MAX_DEPTH: usize = 3;

/// The writer's PID of a temporary's file name `.NAME.tmpPID`, if it is one.
pub fn temporary_writer(file_name: &str) -> Option<u32> {
    let rest = file_name.strip_prefix('.')?;
    let (name, pid) = rest.rsplit_once(".tmp")?;
    if name.is_empty() || pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    pid.parse().ok()
}

/// Whether a process with `pid` is alive on this machine; `None` where that cannot be told.
fn process_is_alive(pid: u32) -> Option<bool> {
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return None;
    }
    Some(proc.join(pid.to_string()).exists())
}

/// Removes the temporaries of dead writers (see the module docs for the rule) in `dir` and
/// its subdirectories down to three levels; returns the files removed. A missing `dir` has
/// none; a temporary another run removes first is not an error.
pub fn remove_stale_temporaries(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut removed = Vec::new();
    remove_in(dir, MAX_DEPTH, SystemTime::now(), &mut removed)?;
    Ok(removed)
}

fn remove_in(dir: &Path, depth: usize, now: SystemTime, removed: &mut Vec<PathBuf>) -> Result<()> {
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(AnalysisError::io(dir, e)),
    };
    for entry in entries {
        let entry = entry.map_err(|e| AnalysisError::io(dir, e))?;
        let path = entry.path();
        let Ok(kind) = entry.file_type() else {
            continue;
        };
        if kind.is_dir() {
            if depth > 0 {
                remove_in(&path, depth - 1, now, removed)?;
            }
            continue;
        }
        if !kind.is_file() {
            continue;
        }
        let Some(pid) = entry.file_name().to_str().and_then(temporary_writer) else {
            continue;
        };
        if process_is_alive(pid) != Some(false) {
            continue;
        }
        let Ok(modified) = entry.metadata().and_then(|m| m.modified()) else {
            continue;
        };
        // A modification time in the future (another machine's clock) is not stale.
        if now
            .duration_since(modified)
            .is_ok_and(|age| age >= STALE_AFTER)
        {
            match std::fs::remove_file(&path) {
                Ok(()) => removed.push(path),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(AnalysisError::io(&path, e)),
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_atomic_writers_temporaries_are_recognised() {
        let tmp = renderer::output::temporary_sibling(Path::new("cube/1-9-9.obj"));
        let name = tmp.file_name().unwrap().to_str().unwrap();
        assert_eq!(temporary_writer(name), Some(std::process::id()));
        assert_eq!(temporary_writer(".1-9-9.obj.tmp24155"), Some(24155));
        for other in [
            "1-9-9.obj",
            ".1-9-9.obj.tmp",
            ".1-9-9.obj.tmp12a",
            "1-9-9.obj.tmp123",
            "..tmp5",
            ".x.tmp99999999999",
        ] {
            assert_eq!(temporary_writer(other), None, "{other}");
        }
    }
}
