//! The flight processor's UART as a lockstep link: one sensor frame out, the actuator command
//! that answers it back.
//!
//! The byte stream is QEMU's UART0 behind a Unix socket
//! (`-chardev socket,id=s0,path=SOCK,server=on,wait=off -serial chardev:s0`) or a real serial
//! port (raw mode), with the same code path. Each exchange writes one framed `SensorFrame` and
//! reads until a framed `ActuatorCommand` with the same sequence number arrives; frames that fail
//! their CRC or answer another sequence number are skipped (the stream resynchronises at the next
//! delimiter), and silence longer than the timeout is an error. `hello` asks the firmware which
//! tables it flies (`Control::Hello`), `set_deadline` sets the processor's own deadline
//! (`Control::Deadline`), and `next_command` reads a command the processor sends unasked (a tick
//! without a frame). A processor that reports a fault (`Control::Fault`) fails the exchange.

use fc_core::frame::{Decoder, MAX_FRAME, encode};
use fc_core::msg::{ActuatorCommand, Control, SensorFrame};
use fc_core::port::{ControllerPort, safe_command};
use serde::Serialize;
use serde::de::DeserializeOwned;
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
    #[error("cannot set up the serial port {path}: {detail}")]
    Serial { path: String, detail: String },
    #[error("the flight processor reported a {what} (pc {pc:#010x}) and resets")]
    Fault { what: &'static str, pc: u32 },
}

/// A byte stream with a read timeout (a read that times out is an error, never `Ok(0)`).
trait Stream: Read + Write + Send {}
impl<T: Read + Write + Send> Stream for T {}

/// A serial port in raw mode whose reads time out.
struct Serial(std::fs::File);

impl Read for Serial {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        match self.0.read(buf)? {
            0 => Err(ErrorKind::TimedOut.into()),
            n => Ok(n),
        }
    }
}

impl Write for Serial {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.0.flush()
    }
}

/// A lockstep link to the controller behind a byte stream.
pub struct UartLink {
    stream: Box<dyn Stream>,
    decoder: Decoder,
    /// Bytes read but not yet given to the decoder.
    pending: Vec<u8>,
    timeout: Duration,
}

impl UartLink {
    /// Connects to the socket (a refused connection retried for up to `timeout`); `timeout`
    /// bounds the wait for each command.
    pub fn connect(path: &Path, timeout: Duration) -> Result<Self, LinkError> {
        let connect_error = |source| LinkError::Connect { path: path.display().to_string(), source };
        // QEMU's socket file appears when it binds, a moment before it listens: a connection in
        // between is refused. Retried for up to `timeout`; any other error is final.
        let until = std::time::Instant::now() + timeout;
        let stream = loop {
            match UnixStream::connect(path) {
                Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused && std::time::Instant::now() < until => {
                    std::thread::sleep(Duration::from_millis(5));
                }
                other => break other.map_err(connect_error)?,
            }
        };
        stream.set_read_timeout(Some(timeout)).map_err(connect_error)?;
        Ok(Self::over(Box::new(stream), timeout))
    }

    /// Opens the serial port `path` in raw mode (the baud rate as the port is set up); `timeout`
    /// bounds the wait for each command, at most 25.5 s (the terminal's limit).
    pub fn open_serial(path: &Path, timeout: Duration) -> Result<Self, LinkError> {
        use rustix::termios::{OptionalActions, SpecialCodeIndex, tcgetattr, tcsetattr};
        let serial_error = |detail: String| LinkError::Serial { path: path.display().to_string(), detail };
        let file =
            std::fs::OpenOptions::new().read(true).write(true).open(path).map_err(|e| serial_error(e.to_string()))?;
        let mut termios = tcgetattr(&file).map_err(|e| serial_error(e.to_string()))?;
        termios.make_raw();
        termios.special_codes[SpecialCodeIndex::VMIN] = 0;
        termios.special_codes[SpecialCodeIndex::VTIME] = (timeout.as_millis() / 100).clamp(1, 255) as u8;
        tcsetattr(&file, OptionalActions::Now, &termios).map_err(|e| serial_error(e.to_string()))?;
        Ok(Self::over(Box::new(Serial(file)), timeout))
    }

    fn over(stream: Box<dyn Stream>, timeout: Duration) -> Self {
        Self { stream, decoder: Decoder::new(), pending: Vec::new(), timeout }
    }

    /// Sends `frame` and returns the command that answers it.
    pub fn exchange(&mut self, frame: &SensorFrame) -> Result<ActuatorCommand, LinkError> {
        self.request(frame.sequence, frame, |c: &ActuatorCommand| c.sequence == frame.sequence)
    }

    /// Asks the flight processor which tables it flies: its `Control::Hello`, or
    /// `Control::Refused` with the code of the error its loader found in them.
    pub fn hello(&mut self, ours: &Control) -> Result<Control, LinkError> {
        self.request(0, ours, |c: &Control| matches!(c, Control::Hello { .. } | Control::Refused { .. }))
    }

    /// Sets the processor's deadline (us after its last tick; 0 suspends it) and waits for the
    /// processor to confirm it.
    pub fn set_deadline(&mut self, us: u32) -> Result<(), LinkError> {
        self.request(0, &Control::Deadline { us }, |c: &Control| *c == Control::Deadline { us }).map(|_| ())
    }

    /// The next command the processor sends, asked for or not, for a tick after `after` (a late
    /// answer to an earlier frame is skipped).
    pub fn next_command(&mut self, after: u32) -> Result<ActuatorCommand, LinkError> {
        let sequence = after.wrapping_add(1);
        self.receive(sequence, |c: &ActuatorCommand| (c.sequence.wrapping_sub(after) as i32) > 0)
    }

    /// Sends `msg` as frame `sequence` and reads until an answer of type `A` that `wanted` takes.
    fn request<M: Serialize, A: DeserializeOwned>(
        &mut self,
        sequence: u32,
        msg: &M,
        wanted: impl Fn(&A) -> bool,
    ) -> Result<A, LinkError> {
        let mut out = [0u8; MAX_FRAME];
        let n = encode(msg, &mut out).map_err(|_| LinkError::Encode { sequence })?;
        self.stream.write_all(out.get(..n).unwrap_or_default())?;
        self.receive(sequence, wanted)
    }

    /// Reads until an answer of type `A` that `wanted` takes (`sequence` names what is awaited
    /// in errors); a fault report ends the wait with its error. The timeout bounds the whole
    /// wait, not each read: a processor that trickles bytes that never make the answer times out
    /// too (a read may block one more timeout at most).
    fn receive<A: DeserializeOwned>(&mut self, sequence: u32, wanted: impl Fn(&A) -> bool) -> Result<A, LinkError> {
        let mut buf = [0u8; 256];
        let deadline = std::time::Instant::now() + self.timeout;
        loop {
            let mut used = 0;
            let mut answer = None;
            for &b in &self.pending {
                used += 1;
                let Some(Ok(f)) = self.decoder.push(b) else { continue };
                if let Ok(a) = f.message::<A>()
                    && wanted(&a)
                {
                    answer = Some(Ok(a));
                    break;
                }
                if let Ok(Control::Fault { kind, pc }) = f.message::<Control>() {
                    let what = if kind == fc_core::msg::FAULT_WATCHDOG { "watchdog timeout" } else { "HardFault" };
                    answer = Some(Err(LinkError::Fault { what, pc }));
                    break;
                }
            }
            self.pending.drain(..used);
            if let Some(a) = answer {
                return a;
            }
            if std::time::Instant::now() >= deadline {
                return Err(LinkError::Timeout { sequence, timeout_ms: self.timeout.as_millis() });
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

/// The flight processor behind a UART as a controller port. A link failure is kept, reported by
/// `failure`, and every later tick answered with the safe command.
pub struct UartPort {
    link: UartLink,
    error: Option<LinkError>,
}

impl UartPort {
    pub fn new(link: UartLink) -> Self {
        Self { link, error: None }
    }
}

impl ControllerPort for UartPort {
    fn tick(&mut self, frame: &SensorFrame) -> ActuatorCommand {
        if self.error.is_some() {
            return safe_command(frame);
        }
        self.link.exchange(frame).unwrap_or_else(|e| {
            self.error = Some(e);
            safe_command(frame)
        })
    }

    fn failure(&self) -> Option<&dyn core::fmt::Display> {
        self.error.as_ref().map(|e| e as &dyn core::fmt::Display)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::net::UnixListener;

    /// A stand-in processor on a Unix socket in a fresh folder: `serve` gets the connection.
    fn stand_in(
        name: &str,
        serve: impl FnOnce(UnixStream) + Send + 'static,
    ) -> (std::path::PathBuf, std::thread::JoinHandle<()>) {
        let dir = std::env::temp_dir().join(format!("hil-bridge-test-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("uart.sock");
        let _ = std::fs::remove_file(&path);
        let listener = UnixListener::bind(&path).unwrap();
        let server = std::thread::spawn(move || serve(listener.accept().unwrap().0));
        (dir, server)
    }

    /// Reads one sensor frame from the stand-in's end.
    fn read_frame(s: &mut UnixStream) -> SensorFrame {
        let mut d = Decoder::new();
        let mut byte = [0u8; 1];
        loop {
            s.read_exact(&mut byte).unwrap();
            if let Some(Ok(f)) = d.push(byte[0]) {
                return f.message::<SensorFrame>().unwrap();
            }
        }
    }

    /// Garbage first, then a command for another frame, then the answer: the link skips to the
    /// answer.
    #[test]
    fn the_link_finds_its_answer_in_a_noisy_stream() {
        let (dir, server) = stand_in("noisy", |mut s| {
            let frame = read_frame(&mut s);
            let mut out = [0u8; MAX_FRAME];
            s.write_all(&[0x42, 0x17, 0x00]).unwrap();
            let other = ActuatorCommand { sequence: frame.sequence + 5, ..ActuatorCommand::default() };
            let n = encode(&other, &mut out).unwrap();
            s.write_all(&out[..n]).unwrap();
            let answer =
                ActuatorCommand { sequence: frame.sequence, time_us: frame.time_us, ..ActuatorCommand::default() };
            let n = encode(&answer, &mut out).unwrap();
            s.write_all(&out[..n]).unwrap();
        });
        let mut link = UartLink::connect(&dir.join("uart.sock"), Duration::from_secs(5)).unwrap();
        let frame = SensorFrame { sequence: 7, time_us: 70_000, ..SensorFrame::default() };
        let command = link.exchange(&frame).unwrap();
        assert_eq!((command.sequence, command.time_us), (7, 70_000));
        server.join().unwrap();
        // The other end has gone: the next exchange says so.
        let err = link.exchange(&frame).unwrap_err();
        assert!(matches!(err, LinkError::Closed { .. } | LinkError::Io(_)), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A processor that trickles a garbage byte every 20 ms never answers: the exchange times out
    /// after its timeout (300 ms) plus at most one read's, not never.
    #[test]
    fn the_timeout_bounds_the_exchange_not_each_read() {
        let (dir, server) = stand_in("trickle", |mut s| {
            read_frame(&mut s);
            for _ in 0..100 {
                if s.write_all(&[0x42]).is_err() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        });
        let mut link = UartLink::connect(&dir.join("uart.sock"), Duration::from_millis(300)).unwrap();
        let started = std::time::Instant::now();
        let err = link.exchange(&SensorFrame::default()).unwrap_err();
        assert!(matches!(err, LinkError::Timeout { .. }), "{err}");
        assert!(started.elapsed() < Duration::from_millis(1500), "{:?}", started.elapsed());
        drop(link);
        server.join().unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A processor that reports a HardFault fails the exchange with it.
    #[test]
    fn a_fault_report_fails_the_exchange() {
        let (dir, server) = stand_in("fault", |mut s| {
            read_frame(&mut s);
            let mut out = [0u8; MAX_FRAME];
            let n = encode(&Control::Fault { kind: fc_core::msg::FAULT_HARD, pc: 0x515c }, &mut out).unwrap();
            s.write_all(&out[..n]).unwrap();
        });
        let mut link = UartLink::connect(&dir.join("uart.sock"), Duration::from_secs(5)).unwrap();
        let err = link.exchange(&SensorFrame::default()).unwrap_err();
        assert_eq!(err.to_string(), "the flight processor reported a HardFault (pc 0x0000515c) and resets");
        server.join().unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
