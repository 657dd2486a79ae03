//! Long calls (`run`, `batch`) that behave like Python: the work runs on a worker thread while the calling thread
//! waits detached from the interpreter (other Python threads run, and two calls in two threads use two cores), and
//! attaches every [`TICK`] to let Python run its signal handlers. When a handler raises (Ctrl-C's
//! `KeyboardInterrupt`), the stop flag the work polls is set: a run stops at its next control tick, a batch starts
//! no further episode. The worker is waited for (the library removes what it left unfinished), then the exception
//! is raised.
//!
//! Python handles signals only in its main thread: a call from another thread is not interrupted by Ctrl-C (as for
//! any Python code), but still releases the interpreter while it works.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::time::Duration;

use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;

use crate::errors;

/// How often the waiting thread lets Python handle signals.
pub const TICK: Duration = Duration::from_millis(50);

/// The worker's stack: a main thread's on Linux.
const WORKER_STACK: usize = 8 << 20;

/// Runs `work` on a worker thread, handing each message it sends to `on_message` on the calling thread (attached);
/// returns what `work` returned. An exception from a signal handler or from `on_message` sets `stop`, waits for the
/// worker and is raised; a panic of the worker is raised as `InternalError`.
pub fn long_call<'py, T, M, W, H>(py: Python<'py>, stop: &Arc<AtomicBool>, work: W, mut on_message: H) -> PyResult<T>
where
    T: Send,
    M: Send,
    W: FnOnce(&Sender<M>) -> T + Send,
    H: FnMut(Python<'py>, M) -> PyResult<()>,
{
    std::thread::scope(|scope| {
        let (sender, receiver) = mpsc::channel::<M>();
        // The sender goes with the work and is dropped when it ends, however it ends: that is how the wait ends.
        // The stack of a main thread (8 MiB), where the CLI does the same work: translation and search recurse over
        // the formula (up to 256 levels deep).
        let worker = std::thread::Builder::new()
            .name("ltl_twin-call".into())
            .stack_size(WORKER_STACK)
            .spawn_scoped(scope, move || work(&sender))
            .map_err(|e| PyOSError::new_err(format!("could not start a worker thread: {e}")))?;
        let mut raised: Option<PyErr> = None;
        let mut receiver = receiver;
        loop {
            let (got, back) = py.detach(move || (receiver.recv_timeout(TICK), receiver));
            receiver = back;
            let handled = match got {
                Ok(message) if raised.is_none() => on_message(py, message),
                Ok(_) => Ok(()),
                Err(RecvTimeoutError::Timeout) if raised.is_none() => py.check_signals(),
                Err(RecvTimeoutError::Timeout) => Ok(()),
                Err(RecvTimeoutError::Disconnected) => break,
            };
            if let Err(e) = handled {
                stop.store(true, Ordering::SeqCst);
                raised = Some(e);
            }
        }
        // The worker has dropped its sender, so it is ending or has ended.
        let outcome = py.detach(move || worker.join());
        match (raised, outcome) {
            (Some(e), _) => Err(e),
            (None, Ok(value)) => Ok(value),
            (None, Err(payload)) => Err(errors::panicked(py, &*payload)),
        }
    })
}
