//! Progress on stderr (episodes done, SR so far, ETA) from the evaluation's events, and Ctrl-C.

use std::io::{IsTerminal, Write};
use std::sync::{Mutex, Once, PoisonError};

use crate::eval::CancelToken;
use std::time::{Duration, Instant};

/// Plain (non-TTY) progress lines at most this often.
const PLAIN_EVERY: Duration = Duration::from_secs(10);

/// The progress display.
pub(super) struct Progress {
    total: usize,
    done: usize,
    successes: usize,
    /// Episodes finished before this process started (resumed), not counted for the ETA.
    resumed: usize,
    started: Instant,
    last_plain: Option<Instant>,
    tty: bool,
    enabled: bool,
}

impl Progress {
    pub(super) fn new(total: usize, done: usize, successes: usize, enabled: bool) -> Self {
        Self {
            total,
            done,
            successes,
            resumed: done,
            started: Instant::now(),
            last_plain: None,
            tty: std::io::stderr().is_terminal(),
            enabled,
        }
    }

    fn line(&self) -> String {
        let sr = if self.done == 0 { 0.0 } else { self.successes as f64 / self.done as f64 };
        let fresh = self.done - self.resumed;
        let eta = if fresh == 0 {
            "-".to_owned()
        } else {
            let per = self.started.elapsed().as_secs_f64() / fresh as f64;
            let left = per * (self.total - self.done) as f64;
            format!("{}:{:02}", (left / 60.0) as u64, (left % 60.0) as u64)
        };
        format!("{}/{} episodes  SR {sr:.3}  ETA {eta}", self.done, self.total)
    }

    /// One more episode finished.
    pub(super) fn advance(&mut self, success: bool) {
        self.done += 1;
        self.successes += usize::from(success);
        if !self.enabled {
            return;
        }
        let mut err = std::io::stderr().lock();
        if self.tty {
            let _ = write!(err, "\r\x1b[2K{}", self.line());
            let _ = err.flush();
        } else if self.done == self.total
            || self.last_plain.is_none_or(|t| t.elapsed() >= PLAIN_EVERY)
        {
            self.last_plain = Some(Instant::now());
            let _ = writeln!(err, "{}", self.line());
        }
    }

    /// Ends the in-place line.
    pub(super) fn finish(&self) {
        if self.enabled && self.tty {
            let _ = writeln!(std::io::stderr());
        }
    }
}

/// The token of the run in progress, which Ctrl-C cancels. One process may run several
/// evaluations one after another (`eval ablations`) but installs the handler only once.
static CURRENT: Mutex<Option<CancelToken>> = Mutex::new(None);

/// Installs the Ctrl-C handler, once per process.
static HANDLER: Once = Once::new();

/// Makes Ctrl-C cancel `token` (the latest run's); a second Ctrl-C exits at once. The library
/// installs no handler: this is the command line's.
pub(super) fn cancel_on_ctrl_c(token: &CancelToken) {
    *CURRENT.lock().unwrap_or_else(PoisonError::into_inner) = Some(token.clone());
    HANDLER.call_once(|| {
        let installed = ctrlc::set_handler(|| {
            let current = CURRENT.lock().unwrap_or_else(PoisonError::into_inner).clone();
            let Some(token) = current else { return };
            if token.cancel() {
                eprintln!(
                    "\ninterrupted twice: exiting without waiting for the episodes in flight"
                );
                std::process::exit(130);
            }
            eprintln!("\ninterrupted: finishing the episodes in flight (Ctrl-C again to quit now)");
        });
        if let Err(e) = installed {
            tracing::warn!(
                "cannot handle Ctrl-C ({e}); an interrupt will lose the episodes in flight"
            );
        }
    });
}
