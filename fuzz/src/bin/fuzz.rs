//! `fuzz`: mutation-fuzz every input parser for a bounded time (see the crate docs).
//!
//! ```sh
//! cargo run --release -p shapecube-fuzz --bin fuzz -- --seconds 150 --seed 1
//! ```
//!
//! The time is shared equally by the targets (`--targets` picks some). Each target first runs
//! its seeds unchanged, then mutated cases until its share is spent (or `--cases N` of them,
//! for a run that is the same on every machine). Cases run in a worker process (this binary
//! with `--worker`) so that a case over the time limit can be killed and an abort does not end
//! the run. Prints, per target, cases run and failures; saves each failing input under the
//! regression corpus; exits 1 if anything failed.

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::{BufReader, Read, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, ExitCode, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

use clap::Parser;
use shapecube_fuzz::mutate::Rng;
use shapecube_fuzz::targets::regression_dir;
use shapecube_fuzz::{
    Outcome, Scratch, TARGETS, fingerprint, make_case, run_case, save_regression,
};

/// The heap a process may hold: an allocation beyond it is refused (the worker then aborts,
/// and the case is reported as a crash) instead of taking the machine down.
const HEAP_LIMIT: usize = 2 << 30;

struct CappedAllocator;

static LIVE: AtomicUsize = AtomicUsize::new(0);

fn reserve(size: usize) -> bool {
    if LIVE.fetch_add(size, Ordering::Relaxed) + size > HEAP_LIMIT {
        LIVE.fetch_sub(size, Ordering::Relaxed);
        false
    } else {
        true
    }
}

/// A new block of `size` bytes from `allocate`, counted, or null (without calling it) when the
/// block would take the live total over the limit.
fn capped(size: usize, allocate: impl FnOnce() -> *mut u8) -> *mut u8 {
    if !reserve(size) {
        return std::ptr::null_mut();
    }
    let p = allocate();
    if p.is_null() {
        LIVE.fetch_sub(size, Ordering::Relaxed);
    }
    p
}

// SAFETY: every call is forwarded to `System` with the same layout; the counter only decides
// whether to forward an allocation or refuse it (return null, which the caller handles).
unsafe impl GlobalAlloc for CappedAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: same contract as the caller's.
        capped(layout.size(), || unsafe { System.alloc(layout) })
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: same contract as the caller's.
        capped(layout.size(), || unsafe { System.alloc_zeroed(layout) })
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `System` with `layout`.
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let old = layout.size();
        if new_size > old && !reserve(new_size - old) {
            return std::ptr::null_mut();
        }
        // SAFETY: `ptr` was allocated by `System` with `layout`.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if p.is_null() {
            if new_size > old {
                LIVE.fetch_sub(new_size - old, Ordering::Relaxed);
            }
        } else if new_size < old {
            LIVE.fetch_sub(old - new_size, Ordering::Relaxed);
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: CappedAllocator = CappedAllocator;

/// Mutation-fuzz shapecube's input parsers.
#[derive(Debug, Parser)]
#[command(name = "fuzz", version)]
struct Cli {
    /// Total seconds, shared equally by the targets.
    #[arg(long, default_value_t = 60.0)]
    seconds: f64,
    /// Seed of the mutations (same seed, same cases).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Run exactly this many mutated cases per target instead of a time budget.
    #[arg(long)]
    cases: Option<u64>,
    /// Comma-separated targets (default: all).
    #[arg(long, value_delimiter = ',')]
    targets: Vec<String>,
    /// Seconds a case may take before it counts as a hang.
    #[arg(long, default_value_t = 2.0)]
    case_seconds: f64,
    /// Where failing inputs are saved [default: the crate's corpus/regressions].
    #[arg(long)]
    corpus: Option<PathBuf>,
    /// Print every target's list and exit.
    #[arg(long)]
    list: bool,
    /// Run these saved cases in this process (with `--targets`: one target) and print each
    /// outcome, with the normal panic message and backtrace.
    #[arg(long, num_args = 1..)]
    replay: Vec<PathBuf>,
    /// Run as the worker process (reads cases on stdin).
    #[arg(long, hide = true)]
    worker: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if cli.worker {
        return worker();
    }
    if !cli.replay.is_empty() {
        return replay(&cli);
    }
    if cli.list {
        for t in TARGETS {
            println!("{:<11} {}", t.name, t.about);
        }
        return ExitCode::SUCCESS;
    }
    match drive(&cli) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("fuzz: error: {e}");
            ExitCode::from(2)
        }
    }
}

fn replay(cli: &Cli) -> ExitCode {
    let [name] = cli.targets.as_slice() else {
        eprintln!("fuzz: --replay needs one --targets NAME");
        return ExitCode::from(2);
    };
    let Some(target) = shapecube_fuzz::target(name) else {
        eprintln!("fuzz: no target {name:?}");
        return ExitCode::from(2);
    };
    let scratch = match Scratch::new() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("fuzz: {e}");
            return ExitCode::from(2);
        }
    };
    let mut clean = true;
    for path in &cli.replay {
        let bytes = match std::fs::read(path) {
            Ok(b) => b,
            Err(e) => {
                eprintln!("fuzz: {}: {e}", path.display());
                return ExitCode::from(2);
            }
        };
        let outcome = run_case(target, &bytes, &scratch);
        clean &= !outcome.is_failure();
        println!("{}: {outcome:?}", path.display());
    }
    if clean {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

// ---------------------------------------------------------------------------------------------
// The worker: `[target u8][len u32 LE][bytes]` in, `FZR1 [kind u8][len u32 LE][message]` out.

/// Starts every reply, so that stray output on the worker's stdout is noticed.
const REPLY_MAGIC: &[u8; 4] = b"FZR1";
/// The reply kind the worker sends once, when it is set up.
const READY: u8 = 255;

fn worker() -> ExitCode {
    shapecube_fuzz::install_quiet_panic_hook();
    let scratch = match Scratch::new() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("fuzz worker: {e}");
            return ExitCode::from(2);
        }
    };
    let mut input = BufReader::new(std::io::stdin().lock());
    let mut output = std::io::stdout().lock();
    // Ready: the set-up time does not count against the first case's limit.
    let mut ready = REPLY_MAGIC.to_vec();
    ready.extend_from_slice(&[READY, 0, 0, 0, 0]);
    if output
        .write_all(&ready)
        .and_then(|_| output.flush())
        .is_err()
    {
        return ExitCode::from(2);
    }
    loop {
        let mut head = [0u8; 5];
        if input.read_exact(&mut head).is_err() {
            return ExitCode::SUCCESS;
        }
        let len = u32::from_le_bytes([head[1], head[2], head[3], head[4]]) as usize;
        let mut bytes = vec![0u8; len];
        if input.read_exact(&mut bytes).is_err() {
            return ExitCode::from(2);
        }
        let Some(target) = TARGETS.get(head[0] as usize) else {
            return ExitCode::from(2);
        };
        let (kind, message) = match run_case(target, &bytes, &scratch) {
            Outcome::Accepted => (0u8, String::new()),
            Outcome::Rejected(m) => (1, m),
            Outcome::Unclear(m) => (2, m),
            Outcome::Panic(m) => (3, m),
            Outcome::Timeout | Outcome::Crash(_) => unreachable!("run_case reports neither"),
        };
        let m = message.as_bytes();
        let m = &m[..m.len().min(64 * 1024)];
        let mut reply = Vec::with_capacity(9 + m.len());
        reply.extend_from_slice(REPLY_MAGIC);
        reply.push(kind);
        reply.extend_from_slice(&(m.len() as u32).to_le_bytes());
        reply.extend_from_slice(m);
        if output
            .write_all(&reply)
            .and_then(|_| output.flush())
            .is_err()
        {
            return ExitCode::from(2);
        }
    }
}

struct Worker {
    child: Child,
    stdin: ChildStdin,
    replies: mpsc::Receiver<(u8, String)>,
    stderr: Arc<Mutex<String>>,
}

impl Worker {
    fn spawn() -> Result<Worker, String> {
        let exe = std::env::current_exe().map_err(|e| format!("cannot find this program: {e}"))?;
        let mut child = Command::new(exe)
            .arg("--worker")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("cannot start the worker: {e}"))?;
        let stdin = child.stdin.take().expect("piped");
        let mut stdout = child.stdout.take().expect("piped");
        let mut stderr_pipe = child.stderr.take().expect("piped");
        let (tx, replies) = mpsc::channel();
        std::thread::spawn(move || {
            loop {
                let mut magic = [0u8; 4];
                // Anything else on the worker's stdout (a library printing) ends the link: the
                // case is reported as a crash rather than misread.
                if stdout.read_exact(&mut magic).is_err() || &magic != REPLY_MAGIC {
                    return;
                }
                let mut head = [0u8; 5];
                if stdout.read_exact(&mut head).is_err() {
                    return;
                }
                let len = u32::from_le_bytes([head[1], head[2], head[3], head[4]]) as usize;
                let mut m = vec![0u8; len];
                if stdout.read_exact(&mut m).is_err() {
                    return;
                }
                if tx
                    .send((head[0], String::from_utf8_lossy(&m).into_owned()))
                    .is_err()
                {
                    return;
                }
            }
        });
        let stderr = Arc::new(Mutex::new(String::new()));
        let tail = Arc::clone(&stderr);
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n) = stderr_pipe.read(&mut buf) {
                if n == 0 {
                    return;
                }
                let mut t = tail.lock().expect("stderr buffer");
                t.push_str(&String::from_utf8_lossy(&buf[..n]));
                if t.len() > 8192 {
                    let cut = t.len() - 4096;
                    let cut = (cut..t.len()).find(|&i| t.is_char_boundary(i)).unwrap_or(0);
                    t.drain(..cut);
                }
            }
        });
        match replies.recv_timeout(Duration::from_secs(120)) {
            Ok((READY, _)) => {}
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                let tail = stderr.lock().map(|t| t.clone()).unwrap_or_default();
                return Err(format!("the worker did not start: {}", tail.trim()));
            }
        }
        Ok(Worker {
            child,
            stdin,
            replies,
            stderr,
        })
    }

    /// Runs one case; on a hang or a death the worker is replaced.
    fn run(&mut self, target: usize, bytes: &[u8], limit: Duration) -> Result<Outcome, String> {
        let mut msg = Vec::with_capacity(5 + bytes.len());
        msg.push(target as u8);
        msg.extend_from_slice(&(bytes.len() as u32).to_le_bytes());
        msg.extend_from_slice(bytes);
        let sent = self.stdin.write_all(&msg).and_then(|_| self.stdin.flush());
        let reply = match sent {
            Ok(()) => self.replies.recv_timeout(limit),
            Err(_) => Err(mpsc::RecvTimeoutError::Disconnected),
        };
        let outcome = match reply {
            Ok((0, _)) => return Ok(Outcome::Accepted),
            Ok((1, m)) => return Ok(Outcome::Rejected(m)),
            Ok((2, m)) => return Ok(Outcome::Unclear(m)),
            Ok((_, m)) => return Ok(Outcome::Panic(m)),
            Err(mpsc::RecvTimeoutError::Timeout) => {
                let _ = self.child.kill();
                let _ = self.child.wait();
                Outcome::Timeout
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                let status = self.child.wait().map(|s| s.to_string()).unwrap_or_default();
                std::thread::sleep(Duration::from_millis(50));
                let tail = self.stderr.lock().map(|t| t.clone()).unwrap_or_default();
                let last = tail
                    .lines()
                    .rev()
                    .find(|l| !l.trim().is_empty())
                    .unwrap_or("");
                Outcome::Crash(format!("worker died ({status}): {last}"))
            }
        };
        *self = Worker::spawn()?;
        Ok(outcome)
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

// ---------------------------------------------------------------------------------------------
// The driver.

#[derive(Default)]
struct Tally {
    cases: u64,
    accepted: u64,
    rejected: u64,
    failures: Vec<(String, PathBuf)>,
    slowest: Duration,
}

fn drive(cli: &Cli) -> Result<bool, String> {
    let chosen: Vec<usize> = if cli.targets.is_empty() {
        (0..TARGETS.len()).collect()
    } else {
        cli.targets
            .iter()
            .map(|name| {
                TARGETS.iter().position(|t| t.name == name).ok_or_else(|| {
                    let all: Vec<&str> = TARGETS.iter().map(|t| t.name).collect();
                    format!("no target {name:?} (targets: {})", all.join(", "))
                })
            })
            .collect::<Result<_, _>>()?
    };
    if !(cli.seconds >= 0.0 && cli.seconds.is_finite() && cli.case_seconds > 0.0) {
        return Err("--seconds must be ≥ 0 and --case-seconds > 0".into());
    }
    let corpus = cli.corpus.clone().unwrap_or_else(regression_dir);
    let scratch = Scratch::new()?;
    let limit = Duration::from_secs_f64(cli.case_seconds);
    let share = Duration::from_secs_f64(cli.seconds / chosen.len() as f64);
    let mut worker = Worker::spawn()?;
    let started = Instant::now();
    let mut all_clean = true;
    let mut total_cases = 0;
    println!(
        "fuzz: seed {}, {} target(s), {}",
        cli.seed,
        chosen.len(),
        match cli.cases {
            Some(n) => format!("{n} mutated cases each"),
            None => format!("{:.1} s each", share.as_secs_f64()),
        }
    );
    for &k in &chosen {
        let target = &TARGETS[k];
        let seeds = shapecube_fuzz::seeds::seeds(target.name, &scratch);
        if seeds.is_empty() {
            return Err(format!("{}: no seeds", target.name));
        }
        let mut rng = Rng::new(
            cli.seed ^ u64::from_str_radix(&fingerprint(target.name.as_bytes()), 16).unwrap_or(0),
        );
        let mut tally = Tally::default();
        let mut seen = std::collections::BTreeSet::new();
        let deadline = Instant::now() + share;
        let mut mutated = 0u64;
        let mut i = 0usize;
        loop {
            let case = if i < seeds.len() {
                seeds[i].clone()
            } else {
                let done = match cli.cases {
                    Some(n) => mutated >= n,
                    None => Instant::now() >= deadline,
                };
                if done {
                    break;
                }
                mutated += 1;
                make_case(&mut rng, target, &seeds)
            };
            i += 1;
            let t0 = Instant::now();
            let outcome = worker.run(k, &case, limit)?;
            tally.slowest = tally.slowest.max(t0.elapsed());
            tally.cases += 1;
            match &outcome {
                Outcome::Accepted => tally.accepted += 1,
                Outcome::Rejected(_) => tally.rejected += 1,
                failure => {
                    let signature = failure.signature();
                    let path = save_regression(&corpus, target.name, &case)
                        .map_err(|e| format!("cannot save a failing case: {e}"))?;
                    if seen.insert(signature.clone()) {
                        println!(
                            "  {}: FAILURE {signature}\n    {failure:?}\n    saved {}",
                            target.name,
                            path.display()
                        );
                    }
                    tally.failures.push((signature, path));
                }
            }
        }
        total_cases += tally.cases;
        println!(
            "{:<11} {:>7} cases ({} seeds): {} accepted, {} rejected cleanly, {} failure(s) \
             ({} distinct); slowest case {:.3} s",
            target.name,
            tally.cases,
            seeds.len(),
            tally.accepted,
            tally.rejected,
            tally.failures.len(),
            seen.len(),
            tally.slowest.as_secs_f64()
        );
        all_clean &= tally.failures.is_empty();
    }
    println!(
        "fuzz: {total_cases} cases in {:.1} s, {}",
        started.elapsed().as_secs_f64(),
        if all_clean {
            "no failures".to_string()
        } else {
            format!("failures saved under {}", corpus.display())
        }
    );
    Ok(all_clean)
}
