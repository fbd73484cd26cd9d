//! Recording files whose failures are seen. Rerun's own file sink reports a failed write only
//! in its log, and ends the file (the end-of-stream marker and footer) only when the last clone
//! of the stream is dropped: a full disk gave a torn `.rrd` and no error, and a file moved into
//! place before the drop had no end yet. Here the encoder is the recorder's: every write error is
//! kept, and `finish` ends the file and returns the first error.

use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::Path;
use std::sync::{Arc, Mutex};

use rerun::external::re_log_encoding::{
    CrateVersion, DecoderApp, Encoder, EncodingOptions, StreamFooter,
};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};

use crate::RecordError;

struct State {
    /// None once the file is finished.
    encoder: Option<Encoder<BufWriter<File>>>,
    /// The first error writing the file.
    error: Option<String>,
}

impl State {
    fn keep(&mut self, result: Result<(), String>) {
        if let Err(e) = result
            && self.error.is_none()
        {
            self.error = Some(e);
        }
    }

    fn result(&self) -> Result<(), String> {
        self.error.clone().map_or(Ok(()), Err)
    }
}

/// A recording file: its sink goes to the recording stream, the recorder keeps a clone.
#[derive(Clone)]
pub(crate) struct RecordingFile(Arc<Mutex<State>>);

impl RecordingFile {
    pub(crate) fn create(path: &Path) -> Result<RecordingFile, RecordError> {
        let file = File::create(path)
            .map_err(|e| RecordError::Write(format!("cannot create {}: {e}", path.display())))?;
        let encoder = Encoder::new_eager(
            CrateVersion::LOCAL,
            EncodingOptions::PROTOBUF_COMPRESSED,
            BufWriter::new(file),
        )
        .map_err(|e| RecordError::Write(e.to_string()))?;
        Ok(RecordingFile(Arc::new(Mutex::new(State {
            encoder: Some(encoder),
            error: None,
        }))))
    }

    fn state(&self) -> std::sync::MutexGuard<'_, State> {
        self.0.lock().expect("not poisoned")
    }

    pub(crate) fn sink(&self) -> Box<dyn LogSink> {
        Box::new(Sink(self.clone()))
    }

    /// Ends the file (its end-of-stream marker and footer, the buffers written out); the first
    /// error of any write, this one's included. What is logged afterwards is dropped.
    pub(crate) fn finish(&self) -> Result<(), RecordError> {
        let mut state = self.state();
        if let Some(mut encoder) = state.encoder.take() {
            let ended = encoder
                .finish()
                .and_then(|()| encoder.into_inner())
                .map_err(|e| e.to_string())
                .and_then(|w| w.into_inner().map_err(|e| e.error().to_string()))
                .map(drop);
            state.keep(ended);
        }
        state.result().map_err(RecordError::Write)
    }
}

struct Sink(RecordingFile);

impl LogSink for Sink {
    fn send(&self, msg: LogMsg) {
        let mut state = self.0.state();
        if state.error.is_some() {
            return;
        }
        if let Some(encoder) = state.encoder.as_mut() {
            let appended = encoder.append(&msg).map(drop).map_err(|e| e.to_string());
            state.keep(appended);
        }
    }

    fn flush_blocking(&self, _timeout: std::time::Duration) -> Result<(), SinkFlushError> {
        let mut state = self.0.state();
        if let Some(encoder) = state.encoder.as_mut() {
            let flushed = encoder.flush_blocking().map_err(|e| e.to_string());
            state.keep(flushed);
        }
        state.result().map_err(SinkFlushError::failed)
    }

    fn defers_finalization_to_shutdown(&self) -> bool {
        true
    }
}

/// Reads a recording file through: every message decodes and the file ends with rerun's
/// stream footer (a file cut short anywhere fails). Returns the number of messages.
pub fn read_recording(path: &Path) -> Result<usize, RecordError> {
    let name = path.display();
    let bad = |what: String| RecordError::Read(format!("{name}: {what}"));
    let bytes = std::fs::read(path).map_err(|e| bad(e.to_string()))?;
    let mut messages = 0;
    for msg in DecoderApp::decode_eager(BufReader::new(bytes.as_slice()))
        .map_err(|e| bad(e.to_string()))?
    {
        let _message = msg.map_err(|e| bad(e.to_string()))?;
        messages += 1;
    }
    // The stream footer's fixed part ends the file: `RRF2`, `FOOT`, the number of footers.
    let tail = bytes.len().checked_sub(12).map(|at| &bytes[at..at + 8]);
    if bytes.len() < StreamFooter::ENCODED_SIZE_BYTES || tail != Some(b"RRF2FOOT".as_slice()) {
        return Err(bad("no end-of-stream footer: the file was cut short".into()));
    }
    Ok(messages)
}
