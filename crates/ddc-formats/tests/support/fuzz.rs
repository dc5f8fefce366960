//! A small deterministic mutation fuzzer for the readers, on stable Rust.
//!
//! Inputs are mutants of a seed corpus of valid files (made by the writers): byte flips and
//! sets, inserts and deletes of runs and interesting tokens, duplicated and spliced ranges,
//! truncation, integer fields overwritten with boundary values (binary formats), numeric
//! tokens replaced by boundary values and lines duplicated, dropped or swapped (text
//! formats). Mutations are drawn from `ddc_core::rng::SplitMix64`, so a run is reproducible
//! from its seed: execution `i` of target `t` always sees the same input.
//!
//! Every execution runs under `catch_unwind` and a counting global allocator (per thread),
//! and fails the run on a panic (also one a reader catches itself: a panic hook counts them),
//! on a single allocation over [`MAX_ALLOCATION`] bytes, on a peak heap over [`MAX_PEAK`]
//! bytes, on an execution slower than [`MAX_EXEC_SECONDS`], or when the target reports a
//! broken invariant (e.g. an error that does not name the file). The failing input is written
//! to `$CARGO_TARGET_TMPDIR/fuzz-failures/<target>-<execution>.bin`.
//!
//! Environment: `DDC_FUZZ_EXECS` (executions per target, default given by the caller),
//! `DDC_FUZZ_SEED` (default 1).

#![allow(dead_code)]

use ddc_core::rng::SplitMix64;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::{Cell, RefCell};
use std::panic::AssertUnwindSafe;
use std::path::PathBuf;
use std::time::Instant;

/// Largest single allocation an execution may make.
pub const MAX_ALLOCATION: usize = 256 << 20;
/// Largest heap an execution may hold at once (over its own allocations).
pub const MAX_PEAK: usize = 1 << 30;
/// Slowest execution accepted.
pub const MAX_EXEC_SECONDS: f64 = 5.0;

thread_local! {
    static LIVE: Cell<usize> = const { Cell::new(0) };
    static PEAK: Cell<usize> = const { Cell::new(0) };
    static LARGEST: Cell<usize> = const { Cell::new(0) };
    static PANICS: Cell<usize> = const { Cell::new(0) };
    static FUZZING: Cell<bool> = const { Cell::new(false) };
    static LAST_PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

fn grow(size: usize) {
    let _ = LIVE.try_with(|l| {
        let v = l.get().saturating_add(size);
        l.set(v);
        let _ = PEAK.try_with(|p| p.set(p.get().max(v)));
    });
    let _ = LARGEST.try_with(|m| m.set(m.get().max(size)));
}

fn shrink(size: usize) {
    let _ = LIVE.try_with(|l| l.set(l.get().saturating_sub(size)));
}

/// The system allocator, counting each thread's live bytes, peak and largest request.
pub struct CountingAlloc;

// SAFETY: every method forwards to `System` with the caller's layout and pointer unchanged;
// the bookkeeping touches only const-initialised thread-locals without destructors, which
// never allocate.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller upholds `GlobalAlloc::alloc`'s contract, passed on unchanged.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            grow(layout.size());
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as for `alloc`.
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            grow(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by this allocator (hence by `System`) with `layout`.
        unsafe { System.dealloc(ptr, layout) };
        shrink(layout.size());
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller upholds `GlobalAlloc::realloc`'s contract, passed on unchanged.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            shrink(layout.size());
            grow(new_size);
        }
        p
    }
}

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

/// Installs (once) a panic hook that counts the panics of fuzzing threads silently and
/// leaves every other thread's panics to the default hook.
fn install_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if FUZZING.with(Cell::get) {
                PANICS.with(|p| p.set(p.get() + 1));
                let msg = format!("{info}");
                LAST_PANIC.with(|l| *l.borrow_mut() = Some(msg));
            } else {
                default(info);
            }
        }));
    });
}

/// CPU seconds this thread has used (Linux; `None` elsewhere).
pub fn thread_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    // Fields after the parenthesised command name: state is field 3, utime 14, stime 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Interesting text tokens for inserts and numeric replacements.
const TOKENS: &[&str] = &[
    "0",
    "-1",
    "1",
    "-0",
    "nan",
    "inf",
    "-inf",
    "1e39",
    "1e-45",
    "1e308",
    "3.4e38",
    "65535",
    "65536",
    "2147483647",
    "2147483648",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "18446744073709551616",
    "99999999999999999999",
    "0.0000001",
    "",
    " ",
    "\n",
    "\r\n",
    "\t",
    "#",
    "/",
    "..",
    "../",
    "/dev/zero",
    "%",
    "%ff",
    "{",
    "}",
    "[",
    "]",
    ",",
    "\"",
    ":",
    "=",
    "\u{feff}",
    "\u{fffd}",
    "none",
    "list",
    "end_header",
    "JOINT",
    "End Site",
    "data:;base64,",
    "file:///etc/passwd",
];

/// Boundary values for binary integer fields.
fn boundary_u32(rng: &mut SplitMix64, len: usize) -> u32 {
    const V: [u32; 12] = [
        0,
        1,
        2,
        3,
        4,
        0x7f,
        0xff,
        0xffff,
        0x7fff_ffff,
        0x8000_0000,
        0xffff_fffe,
        0xffff_ffff,
    ];
    match rng.below(4) {
        0 => len as u32,
        1 => (len as u32).wrapping_add(1 + rng.below(16) as u32),
        2 => rng.next_u64() as u32,
        _ => V[rng.below(V.len())],
    }
}

/// The mutator: a seeded generator over a corpus.
pub struct Mutator<'a> {
    rng: SplitMix64,
    corpus: &'a [Vec<u8>],
    text: bool,
    max_len: usize,
}

impl<'a> Mutator<'a> {
    /// Mutants of `corpus`; `text` enables the token and line mutations.
    pub fn new(seed: u64, corpus: &'a [Vec<u8>], text: bool) -> Self {
        let longest = corpus.iter().map(Vec::len).max().unwrap_or(0);
        Mutator {
            rng: SplitMix64::new(seed),
            corpus,
            text,
            max_len: 2 * longest + 4096,
        }
    }

    /// The next input: a corpus entry with 1–16 stacked mutations (mostly few).
    pub fn next_input(&mut self) -> Vec<u8> {
        let r = &mut self.rng;
        let mut v = self.corpus[r.below(self.corpus.len())].clone();
        let n = if r.below(4) == 0 {
            1 + r.below(16)
        } else {
            1 + r.below(3)
        };
        for _ in 0..n {
            self.mutate(&mut v);
        }
        v.truncate(self.max_len);
        v
    }

    fn pos(&mut self, v: &[u8]) -> usize {
        self.rng.below(v.len() + 1)
    }

    fn mutate(&mut self, v: &mut Vec<u8>) {
        let ops = if self.text { 12 } else { 9 };
        match self.rng.below(ops) {
            0 if !v.is_empty() => {
                let i = self.rng.below(v.len());
                v[i] ^= 1 << self.rng.below(8);
            }
            1 if !v.is_empty() => {
                let i = self.rng.below(v.len());
                const B: [u8; 12] = [
                    0, 0xff, 0x7f, 0x80, b'\n', b' ', b'-', b'9', b'.', b'e', b'/', 0x20,
                ];
                v[i] = if self.rng.below(2) == 0 {
                    B[self.rng.below(B.len())]
                } else {
                    self.rng.next_u64() as u8
                };
            }
            2 => {
                let i = self.pos(v);
                let n = 1 + self.rng.below(8);
                let bytes: Vec<u8> = (0..n).map(|_| self.rng.next_u64() as u8).collect();
                v.splice(i..i, bytes);
            }
            3 if !v.is_empty() => {
                let i = self.rng.below(v.len());
                let max = if self.rng.below(8) == 0 { v.len() } else { 64 };
                let n = 1 + self.rng.below(max.min(v.len() - i));
                v.drain(i..i + n);
            }
            4 if !v.is_empty() => {
                let i = self.rng.below(v.len());
                let n = 1 + self.rng.below(256.min(v.len() - i));
                let chunk = v[i..i + n].to_vec();
                let j = self.pos(v);
                v.splice(j..j, chunk);
            }
            5 => {
                let other = &self.corpus[self.rng.below(self.corpus.len())];
                let i = self.pos(v);
                let j = self.rng.below(other.len() + 1);
                v.truncate(i);
                v.extend_from_slice(&other[j..]);
            }
            6 => {
                let i = self.pos(v);
                v.truncate(i);
            }
            7 | 8 if v.len() >= 4 => {
                // An integer field: little-endian u32, u16 or u8 at any offset (binary headers
                // are mostly 4-aligned; every third draw aligns).
                let mut i = self.rng.below(v.len() - 3);
                if self.rng.below(3) == 0 {
                    i &= !3;
                }
                let x = boundary_u32(&mut self.rng, v.len());
                match self.rng.below(3) {
                    0 => v[i..i + 4].copy_from_slice(&x.to_le_bytes()),
                    1 => v[i..i + 2].copy_from_slice(&(x as u16).to_le_bytes()),
                    _ => v[i] = x as u8,
                }
            }
            9 => {
                // Insert an interesting token at a token boundary (or anywhere).
                let t = TOKENS[self.rng.below(TOKENS.len())].as_bytes();
                let mut i = self.pos(v);
                if self.rng.below(2) == 0 {
                    while i < v.len() && !v[i].is_ascii_whitespace() {
                        i += 1;
                    }
                }
                let mut t = t.to_vec();
                if self.rng.below(2) == 0 {
                    t.insert(0, b' ');
                }
                v.splice(i..i, t);
            }
            10 => self.replace_number(v),
            11 => self.line_op(v),
            _ => {
                let i = self.pos(v);
                v.insert(i, self.rng.next_u64() as u8);
            }
        }
    }

    /// Replaces the numeric token around a random position by an interesting token.
    fn replace_number(&mut self, v: &mut Vec<u8>) {
        if v.is_empty() {
            return;
        }
        let start = self.rng.below(v.len());
        let is_num = |b: u8| b.is_ascii_digit() || matches!(b, b'-' | b'+' | b'.' | b'e' | b'E');
        let Some(k) = (start..v.len())
            .chain(0..start)
            .find(|&k| v[k].is_ascii_digit())
        else {
            return;
        };
        let (mut a, mut b) = (k, k);
        while a > 0 && is_num(v[a - 1]) {
            a -= 1;
        }
        while b < v.len() && is_num(v[b]) {
            b += 1;
        }
        let t = TOKENS[self.rng.below(21)].as_bytes().to_vec();
        v.splice(a..b, t);
    }

    /// Duplicates, drops or swaps lines.
    fn line_op(&mut self, v: &mut Vec<u8>) {
        let mut lines: Vec<Vec<u8>> = v.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
        if lines.is_empty() {
            return;
        }
        let i = self.rng.below(lines.len());
        match self.rng.below(4) {
            0 => {
                let l = lines[i].clone();
                let n = if self.rng.below(8) == 0 { 64 } else { 1 };
                for _ in 0..n {
                    lines.insert(i, l.clone());
                }
            }
            1 => {
                lines.remove(i);
            }
            2 => {
                let j = self.rng.below(lines.len());
                lines.swap(i, j);
            }
            _ => {
                let other = &self.corpus[self.rng.below(self.corpus.len())];
                let o: Vec<&[u8]> = other.split(|&b| b == b'\n').collect();
                let l = o[self.rng.below(o.len())].to_vec();
                lines.insert(i, l);
            }
        }
        *v = lines.join(&b'\n');
    }
}

/// What one fuzz run saw.
#[derive(Debug, Default)]
pub struct Report {
    /// The target's name.
    pub name: String,
    /// Executions run.
    pub execs: usize,
    /// Wall seconds.
    pub seconds: f64,
    /// CPU seconds of the fuzzing thread, when known.
    pub cpu_seconds: Option<f64>,
    /// Inputs the reader accepted.
    pub accepted: usize,
    /// Inputs refused with a typed error.
    pub refused: usize,
    /// Largest single allocation of any execution, bytes.
    pub largest_allocation: usize,
    /// Largest peak heap of any execution, bytes.
    pub peak_heap: usize,
    /// Slowest execution, seconds.
    pub slowest: f64,
    /// Failures: `(execution, what, saved input)`.
    pub failures: Vec<(usize, String, PathBuf)>,
}

impl Report {
    /// One line for the log.
    pub fn line(&self) -> String {
        let cpu = self.cpu_seconds.map_or("?".into(), |c| format!("{c:.1}"));
        format!(
            "fuzz {}: {} execs in {:.1} s (CPU {cpu} s, {:.0} µs/exec): {} accepted, {} typed \
             errors, {} failures; largest allocation {:.1} MiB, peak heap {:.1} MiB, slowest \
             exec {:.1} ms",
            self.name,
            self.execs,
            self.seconds,
            1e6 * self.seconds / self.execs.max(1) as f64,
            self.accepted,
            self.refused,
            self.failures.len(),
            self.largest_allocation as f64 / (1 << 20) as f64,
            self.peak_heap as f64 / (1 << 20) as f64,
            1e3 * self.slowest,
        )
    }
}

/// `DDC_FUZZ_EXECS`, else `default`.
pub fn execs(default: usize) -> usize {
    std::env::var("DDC_FUZZ_EXECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// `DDC_FUZZ_SEED`, else 1.
pub fn seed() -> u64 {
    std::env::var("DDC_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1)
}

/// A fresh scratch folder for a target's files: on `/dev/shm` when it exists (a RAM file
/// system: rewriting a file there costs no disk flush), else in the system's temp folder.
pub fn scratch(name: &str) -> tempfile::TempDir {
    let shm = std::path::Path::new("/dev/shm");
    let base = if shm.is_dir() {
        shm.to_path_buf()
    } else {
        std::env::temp_dir()
    };
    tempfile::Builder::new()
        .prefix(&format!("ddc-fuzz-{name}-"))
        .tempdir_in(base)
        .expect("scratch folder")
}

/// Where failing inputs are saved.
pub fn failure_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fuzz-failures")
}

/// Runs `execs` mutants of `corpus` through `target`, which returns `Ok(true)` for an
/// accepted input, `Ok(false)` for a typed refusal and `Err(message)` for a broken
/// invariant. The corpus itself runs first (each entry must be accepted).
pub fn run(
    name: &str,
    corpus: &[Vec<u8>],
    text: bool,
    execs: usize,
    target: &dyn Fn(&[u8]) -> Result<bool, String>,
) -> Report {
    install_hook();
    let mut rep = Report {
        name: name.into(),
        ..Report::default()
    };
    for (i, c) in corpus.iter().enumerate() {
        match target(c) {
            Ok(true) => {}
            other => panic!("{name}: seed {i} is not accepted: {other:?}"),
        }
    }
    let seed =
        seed() ^ ddc_core::rng::splitmix64(name.len() as u64 * 131 + name.as_bytes()[0] as u64);
    let mut m = Mutator::new(seed, corpus, text);
    let cpu0 = thread_cpu_seconds();
    let t0 = Instant::now();
    FUZZING.with(|f| f.set(true));
    for i in 0..execs {
        let input = m.next_input();
        LIVE.with(|l| l.set(0));
        PEAK.with(|p| p.set(0));
        LARGEST.with(|l| l.set(0));
        PANICS.with(|p| p.set(0));
        let t = Instant::now();
        let out = std::panic::catch_unwind(AssertUnwindSafe(|| target(&input)));
        let dt = t.elapsed().as_secs_f64();
        let (largest, peak, panics) = (
            LARGEST.with(Cell::get),
            PEAK.with(Cell::get),
            PANICS.with(Cell::get),
        );
        rep.largest_allocation = rep.largest_allocation.max(largest);
        rep.peak_heap = rep.peak_heap.max(peak);
        rep.slowest = rep.slowest.max(dt);
        let mut whats = Vec::new();
        match out {
            Err(_) => whats.push(format!(
                "panic: {}",
                LAST_PANIC.with(|l| l.borrow().clone()).unwrap_or_default()
            )),
            Ok(Err(msg)) => whats.push(format!("invariant: {msg}")),
            Ok(Ok(_)) if panics > 0 => whats.push(format!(
                "a panic caught inside the reader: {}",
                LAST_PANIC.with(|l| l.borrow().clone()).unwrap_or_default()
            )),
            Ok(Ok(true)) => rep.accepted += 1,
            Ok(Ok(false)) => rep.refused += 1,
        }
        if largest > MAX_ALLOCATION {
            whats.push(format!("allocation of {largest} bytes"));
        }
        if peak > MAX_PEAK {
            whats.push(format!("peak heap of {peak} bytes"));
        }
        if dt > MAX_EXEC_SECONDS {
            whats.push(format!("execution took {dt:.2} s"));
        }
        for what in whats {
            let dir = failure_dir();
            let _ = std::fs::create_dir_all(&dir);
            let p = dir.join(format!("{name}-{i}.bin"));
            let _ = std::fs::write(&p, &input);
            rep.failures.push((i, what, p));
        }
        rep.execs += 1;
        if rep.failures.len() >= 20 {
            break;
        }
    }
    FUZZING.with(|f| f.set(false));
    rep.seconds = t0.elapsed().as_secs_f64();
    rep.cpu_seconds = match (cpu0, thread_cpu_seconds()) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    rep
}

/// Runs [`run`] and fails the test on any failure, printing the report line.
pub fn check(
    name: &str,
    corpus: &[Vec<u8>],
    text: bool,
    default_execs: usize,
    target: &dyn Fn(&[u8]) -> Result<bool, String>,
) {
    let rep = run(name, corpus, text, execs(default_execs), target);
    println!("{}", rep.line());
    for (i, what, p) in &rep.failures {
        println!("  exec {i}: {what} (input saved to {})", p.display());
    }
    assert!(
        rep.failures.is_empty(),
        "{}: {} failures, first: {:?}",
        name,
        rep.failures.len(),
        rep.failures.first()
    );
}
