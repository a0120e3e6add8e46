//! The worker-thread pool every binary sets up the same way (`--threads N`).

/// Sets rayon's global pool to `n` worker threads (at least one); `None` keeps rayon's default,
/// one per core. Fails when the global pool was already built (it can be set once per
/// process); the error says how many threads were asked for.
pub fn set_global(n: Option<usize>) -> crate::Result<(), String> {
    let Some(n) = n else {
        return Ok(());
    };
    let n = n.max(1);
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global()
        .map_err(|e| format!("cannot start {n} worker threads: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_the_pool_once() {
        assert_eq!(set_global(None), Ok(()));
        // The first explicit call builds the global pool (unless another test in this process
        // already used rayon); a second call then always fails, naming the count.
        let _ = set_global(Some(2));
        let e = set_global(Some(3)).unwrap_err();
        assert!(e.contains("3 worker threads"), "{e}");
    }
}
