//! The emulated flight processor's UART as a lockstep link: one sensor frame out, the actuator
//! command that answers it back.
//!
//! QEMU connects the board's UART0 to a Unix socket
//! (`-chardev socket,id=s0,path=SOCK,server=on,wait=off -serial chardev:s0`). Each exchange writes
//! one framed `SensorFrame` and reads until a framed `ActuatorCommand` with the same sequence
//! number arrives; frames that fail their CRC or answer another sequence number are skipped (the
//! stream resynchronises at the next delimiter), and silence longer than the timeout is an error.

use fc_core::frame::{Decoder, MAX_FRAME, encode};
use fc_core::msg::{ActuatorCommand, SensorFrame};
use std::io::{ErrorKind, Read, Write};
use std::os::unix::net::UnixStream;
use std::path::Path;
use std::time::Duration;

/// Why an exchange failed.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    #[error("cannot connect to {path}: {source}")]
    Connect { path: String, source: std::io::Error },
    #[error("no command for frame {sequence} within {timeout_ms} ms")]
    Timeout { sequence: u32, timeout_ms: u128 },
    #[error("the link closed before the command for frame {sequence}")]
    Closed { sequence: u32 },
    #[error("link i/o: {0}")]
    Io(#[from] std::io::Error),
    #[error("frame {sequence} does not fit a frame")]
    Encode { sequence: u32 },
}

/// A lockstep link to the controller behind a Unix socket.
pub struct UartLink {
    stream: UnixStream,
    decoder: Decoder,
    /// Bytes read but not yet given to the decoder.
    pending: Vec<u8>,
    timeout: Duration,
}

impl UartLink {
    /// Connects to the socket; `timeout` bounds the wait for each command.
    pub fn connect(path: &Path, timeout: Duration) -> Result<Self, LinkError> {
        let connect_error = |source| LinkError::Connect { path: path.display().to_string(), source };
        let stream = UnixStream::connect(path).map_err(connect_error)?;
        stream.set_read_timeout(Some(timeout)).map_err(connect_error)?;
        Ok(Self { stream, decoder: Decoder::new(), pending: Vec::new(), timeout })
    }

    /// Sends `frame` and returns the command that answers it.
    pub fn exchange(&mut self, frame: &SensorFrame) -> Result<ActuatorCommand, LinkError> {
        let sequence = frame.sequence;
        let mut out = [0u8; MAX_FRAME];
        let n = encode(sequence, frame, &mut out).map_err(|_| LinkError::Encode { sequence })?;
        self.stream.write_all(out.get(..n).unwrap_or_default())?;
        let mut buf = [0u8; 256];
        loop {
            let mut used = 0;
            let mut answer = None;
            for &b in &self.pending {
                used += 1;
                if let Some(Ok(f)) = self.decoder.push(b)
                    && let Ok(command) = f.message::<ActuatorCommand>()
                    && command.sequence == sequence
                {
                    answer = Some(command);
                    break;
                }
            }
            self.pending.drain(..used);
            if let Some(command) = answer {
                return Ok(command);
            }
            match self.stream.read(&mut buf) {
                Ok(0) => return Err(LinkError::Closed { sequence }),
                Ok(k) => self.pending.extend_from_slice(buf.get(..k).unwrap_or_default()),
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    return Err(LinkError::Timeout { sequence, timeout_ms: self.timeout.as_millis() });
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(e.into()),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::net::UnixListener;

    /// A stand-in processor on the other end: garbage first, then a command for another frame,
    /// then the answer; the link skips to the answer.
    #[test]
    fn the_link_finds_its_answer_in_a_noisy_stream() {
        let dir = std::env::temp_dir().join(format!("hil-bridge-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("uart.sock");
        let _ = std::fs::remove_file(&path);
        let listener = UnixListener::bind(&path).unwrap();
        let server = std::thread::spawn(move || {
            let (mut s, _) = listener.accept().unwrap();
            let mut d = Decoder::new();
            let mut byte = [0u8; 1];
            let frame = loop {
                s.read_exact(&mut byte).unwrap();
                if let Some(Ok(f)) = d.push(byte[0]) {
                    break f.message::<SensorFrame>().unwrap();
                }
            };
            let mut out = [0u8; MAX_FRAME];
            s.write_all(&[0x42, 0x17, 0x00]).unwrap();
            let other = ActuatorCommand { sequence: frame.sequence + 5, ..ActuatorCommand::default() };
            let n = encode(other.sequence, &other, &mut out).unwrap();
            s.write_all(&out[..n]).unwrap();
            let answer =
                ActuatorCommand { sequence: frame.sequence, time_us: frame.time_us, ..ActuatorCommand::default() };
            let n = encode(answer.sequence, &answer, &mut out).unwrap();
            s.write_all(&out[..n]).unwrap();
        });
        let mut link = UartLink::connect(&path, Duration::from_secs(5)).unwrap();
        let frame = SensorFrame { sequence: 7, time_us: 70_000, ..SensorFrame::default() };
        let command = link.exchange(&frame).unwrap();
        assert_eq!((command.sequence, command.time_us), (7, 70_000));
        server.join().unwrap();
        // The other end has gone: the next exchange says so.
        let err = link.exchange(&frame).unwrap_err();
        assert!(matches!(err, LinkError::Closed { .. } | LinkError::Io(_)), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
