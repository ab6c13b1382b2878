//! Ctrl-C (SIGINT), SIGTERM and SIGHUP.
//!
//! One handler for the whole process ([`install`]), in two modes:
//! - A command that can stop cleanly takes the [`stop_flag`] (`gprl train`, `gprl mbrl` (after
//!   the episode in progress), `gprl compare --suite
//!   cartpole|lunarlander`, `gprl` alone): the first signal only sets it, the run stops at its
//!   next env step and the command says what it kept, exiting with [`EXIT_INTERRUPTED`].
//! - Any other command, and any command on a second signal, stops at once: the temporary files
//!   and folders this process was writing (`.NAME.tmp-PID-N…` in the folders registered with
//!   [`watch_dir`]) are removed, one `error: ` line says so, and the exit status is
//!   [`EXIT_INTERRUPTED`].
//!
//! The handler runs on a thread of its own (the `ctrlc` crate), not in signal context, so it
//! may take locks and touch the file system.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// The exit status of an interrupted command (128 + SIGINT, as shells report it).
pub const EXIT_INTERRUPTED: i32 = 130;

static STOP: AtomicBool = AtomicBool::new(false);
static COOPERATIVE: AtomicBool = AtomicBool::new(false);
static SIGNALS: AtomicUsize = AtomicUsize::new(0);
static QUIET: AtomicBool = AtomicBool::new(false);
static JSON: AtomicBool = AtomicBool::new(false);
/// Folders in which this process may have temporary entries; also held while exiting.
static WATCHED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// An interruption that a command handled: the message says what was kept and what was lost;
/// `main` prints it as the error line and exits with [`EXIT_INTERRUPTED`].
#[derive(Debug)]
pub struct Interrupted(pub String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "interrupted: {}", self.0)
    }
}

impl std::error::Error for Interrupted {}

/// Install the handler (once, before the command runs). Where it cannot be installed the
/// signals keep their default action.
pub fn install(quiet: bool, json: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
    JSON.store(json, Ordering::Relaxed);
    let _ = ctrlc::set_handler(on_signal);
}

/// The flag a cooperative command polls; taking it makes the first signal set it instead of
/// ending the process.
pub fn stop_flag() -> &'static AtomicBool {
    COOPERATIVE.store(true, Ordering::SeqCst);
    &STOP
}

/// Whether a stop has been requested.
pub fn requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// Remove, on an immediate stop, this process's temporary entries in `dir` (names starting
/// with `.` and holding `.tmp-PID-`, as [`crate::output::write_new_file`],
/// [`crate::output::write_new_dir`] and run folders name them).
pub fn watch_dir(dir: &Path) {
    let dir = if dir.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        dir.to_path_buf()
    };
    if let Ok(mut w) = WATCHED.lock() {
        if !w.contains(&dir) {
            w.push(dir);
        }
    }
}

/// Wait here while the handler is ending the process (so that `main` does not report an error
/// caused by the cleanup, or exit with another status meanwhile).
pub fn hold_if_exiting() {
    if SIGNALS.load(Ordering::SeqCst) > 0 {
        // The handler holds this lock from its cleanup to the exit.
        drop(WATCHED.lock());
    }
}

fn on_signal() {
    let n = SIGNALS.fetch_add(1, Ordering::SeqCst) + 1;
    if n == 1 && COOPERATIVE.load(Ordering::SeqCst) {
        STOP.store(true, Ordering::SeqCst);
        if !QUIET.load(Ordering::Relaxed) {
            eprintln!("\ngprl: stopping at the next step (interrupt again to quit at once)");
        }
        return;
    }
    // Stop at once: hold the lock until the exit, so `main` waits instead of racing us.
    let watched = WATCHED.lock().unwrap_or_else(|e| e.into_inner());
    let mut removed = 0usize;
    for dir in watched.iter() {
        removed += remove_own_temp_entries(dir);
    }
    let msg = if n == 1 {
        "interrupted: stopped at once; nothing more is written"
    } else {
        "interrupted again: stopped at once; what the run had not yet written is lost"
    };
    let msg = if removed > 0 {
        format!("{msg} (removed {removed} unfinished temporary file(s) or folder(s))")
    } else {
        msg.to_string()
    };
    eprintln!("\nerror: {msg}");
    crate::error_line::json_error(JSON.load(Ordering::Relaxed), &msg);
    std::process::exit(EXIT_INTERRUPTED);
}

/// Remove the entries `.NAME.tmp-PID-…` of this process in `dir`; returns how many.
fn remove_own_temp_entries(dir: &Path) -> usize {
    let tag = format!(".tmp-{}-", std::process::id());
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut n = 0;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !(name.starts_with('.') && name.contains(&tag)) {
            continue;
        }
        let is_dir = e.file_type().map(|t| t.is_dir()).unwrap_or(false);
        let gone = if is_dir {
            std::fs::remove_dir_all(e.path())
        } else {
            std::fs::remove_file(e.path())
        };
        n += usize::from(gone.is_ok());
    }
    n
}
