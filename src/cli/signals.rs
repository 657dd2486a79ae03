//! SIGINT and SIGTERM: before a run creates its outputs they end the process; after, they stop the run.

use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering::SeqCst};

use signal_hook::consts::{SIGINT, SIGTERM};

/// SIGINT and SIGTERM. Until [`Signals::arm`], either ends the process at once with 130 or 143 (translation and
/// search do not poll, and nothing has been written yet). Once armed, they are flags: the first stops a run at its
/// next control tick (its recording closed whole, exit 130 or 143); a second one ends the process at once, leaving
/// no partial file ([`ltl_twin::abandon_unfinished_outputs`]).
///
/// On Unix a thread of its own counts them, so that removing files is not work for a signal handler: each
/// delivery's handler sends one byte on a socket the thread reads (signal-hook's self-pipe), so two deliveries are
/// two bytes (signal-hook's iterator merged a signal still pending in its own flag). The kernel itself still merges
/// a signal sent again before the first was delivered (two `kill`s in a row to a process not yet scheduled): that
/// second one is never seen, and the first stops the run as usual. Elsewhere, or if the
/// thread cannot be started, the handlers themselves set the flags and end the process, leaving the partial files.
pub struct Signals {
    /// True until the run polls `stop`.
    idle: Arc<AtomicBool>,
    /// Set by either signal.
    stop: Arc<AtomicBool>,
    /// Set by SIGTERM (to tell the exit codes apart).
    term: Arc<AtomicBool>,
}

impl Signals {
    pub fn install() -> Signals {
        let signals = Signals {
            idle: Arc::new(AtomicBool::new(true)),
            stop: Arc::new(AtomicBool::new(false)),
            term: Arc::new(AtomicBool::new(false)),
        };
        // Registration fails only for signals that may not be handled; these two may. A signal's actions run in
        // the order they were registered: SIGTERM's flag is set before anything acts on it.
        let _ = signal_hook::flag::register(SIGTERM, Arc::clone(&signals.term));
        #[cfg(unix)]
        if signals.count_in_a_thread().is_ok() {
            return signals;
        }
        for (signal, code) in [(SIGINT, 130), (SIGTERM, 143)] {
            let _ = signal_hook::flag::register_conditional_shutdown(signal, code, Arc::clone(&signals.idle));
            let _ = signal_hook::flag::register_conditional_shutdown(signal, code, Arc::clone(&signals.stop));
            let _ = signal_hook::flag::register(signal, Arc::clone(&signals.stop));
        }
        signals
    }

    /// Starts the thread that receives the signals (see [`Signals`]).
    #[cfg(unix)]
    fn count_in_a_thread(&self) -> std::io::Result<()> {
        use std::io::Read;
        let (mut received, sender) = std::os::unix::net::UnixStream::pair()?;
        let (idle, stop, term) = (Arc::clone(&self.idle), Arc::clone(&self.stop), Arc::clone(&self.term));
        let receive = move || {
            let mut byte = [0];
            while received.read_exact(&mut byte).is_ok() {
                if idle.load(SeqCst) || stop.swap(true, SeqCst) {
                    ltl_twin::abandon_unfinished_outputs();
                    std::process::exit(if term.load(SeqCst) { 143 } else { 130 });
                }
            }
        };
        std::thread::Builder::new().name("signals".into()).spawn(receive)?;
        for signal in [SIGINT, SIGTERM] {
            signal_hook::low_level::pipe::register(signal, sender.try_clone()?)?;
        }
        Ok(())
    }

    /// From now on a signal stops the run at its next control tick instead of ending the process: call it just
    /// before the run creates its outputs.
    pub fn arm(&self) {
        self.idle.store(false, SeqCst);
    }

    /// The flag a run or batch polls (set by either signal once armed).
    pub fn flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.stop)
    }

    pub fn stopped(&self) -> bool {
        self.stop.load(SeqCst)
    }

    /// 143 after SIGTERM, 130 after SIGINT.
    pub fn exit_code(&self) -> ExitCode {
        ExitCode::from(if self.term.load(SeqCst) { 143 } else { 130 })
    }
}
