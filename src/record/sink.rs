//! The recording's sink: rerun's encoder writing the stream, as it comes, into the recording's partial file
//! ([`crate::files::PartialFile`]), so that the recording is not held in memory (only the encoder's index of its
//! chunks, for the footer, grows with the episode). Rerun's own file sink writes in a thread of its own and keeps
//! its write errors there; this one keeps the first error, fails every flush after it, and hands it to
//! [`Recorder::finish`](super::Recorder::finish).

use std::io::BufWriter;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use re_sdk::external::re_log_encoding::{CrateVersion, EncodeError, Encoder, EncodingOptions};
use re_sdk::log::LogMsg;
use re_sdk::sink::{LogSink, SinkFlushError};

use crate::files::PartialFile;

type FileEncoder = Encoder<BufWriter<PartialFile>>;

/// What the sink and the recorder share.
struct State {
    /// `None` once [`Output::close`] took it.
    encoder: Option<FileEncoder>,
    /// The first error encoding or writing: nothing is written after it.
    error: Option<EncodeError>,
}

/// The recorder's handle on the sink's output.
pub(super) struct Output(Arc<Mutex<State>>);

/// The [`LogSink`] given to the recording stream.
struct Sink(Arc<Mutex<State>>);

/// Starts the stream's file: its header goes to `partial` at once.
pub(super) fn create(partial: PartialFile) -> Result<(Output, Box<dyn LogSink>), EncodeError> {
    let encoder =
        Encoder::new_eager(CrateVersion::LOCAL, EncodingOptions::PROTOBUF_COMPRESSED, BufWriter::new(partial))?;
    let state = Arc::new(Mutex::new(State { encoder: Some(encoder), error: None }));
    Ok((Output(state.clone()), Box::new(Sink(state))))
}

fn lock(state: &Mutex<State>) -> std::sync::MutexGuard<'_, State> {
    state.lock().unwrap_or_else(PoisonError::into_inner)
}

/// A recording dropped unfinished (its partial file is then removed) gets no footer: the encoder would build it
/// and write it to a file about to go.
impl Drop for State {
    fn drop(&mut self) {
        if let Some(encoder) = &mut self.encoder {
            encoder.do_not_emit_footer();
        }
    }
}

impl LogSink for Sink {
    fn send(&self, msg: LogMsg) {
        let mut state = lock(&self.0);
        if state.error.is_some() {
            return;
        }
        let written = match state.encoder.as_mut() {
            Some(encoder) => encoder.append(&msg).map(drop),
            None => Err(EncodeError::AlreadyFinished),
        };
        if let Err(e) = written {
            state.error = Some(e);
        }
    }

    fn flush_blocking(&self, _timeout: Duration) -> Result<(), SinkFlushError> {
        let mut state = lock(&self.0);
        if state.error.is_none()
            && let Some(Err(e)) = state.encoder.as_mut().map(FileEncoder::flush_blocking)
        {
            state.error = Some(e);
        }
        match &state.error {
            Some(e) => Err(SinkFlushError::failed(e.to_string())),
            None => Ok(()),
        }
    }
}

impl Output {
    /// Ends the stream (its footer) and returns the partial file to commit, or the first error. The stream must be
    /// flushed first: what it sends later is an error.
    pub(super) fn close(&self) -> Result<PartialFile, EncodeError> {
        let mut state = lock(&self.0);
        let encoder = state.encoder.take();
        if let Some(e) = state.error.take() {
            drop(state);
            if let Some(mut encoder) = encoder {
                encoder.do_not_emit_footer();
            }
            return Err(e);
        }
        drop(state);
        let mut encoder = encoder.ok_or(EncodeError::AlreadyFinished)?;
        encoder.finish()?;
        encoder.into_inner()?.into_inner().map_err(|e| EncodeError::Write(e.into_error()))
    }
}
