//! Recording the frames a controller received, as the byte stream a transport carries, for
//! replay on another target (`plant-sim replay`, the firmware's self-test).

use fc_core::msg::{ActuatorCommand, SensorFrame};
use fc_core::port::ControllerPort;

/// A port that records every frame it passes on as the byte stream a transport carries
/// (`fc_core::frame`: COBS and CRC), for replay on another target;
/// `stream` is `None` when nothing is to be recorded.
pub struct Recorded<'c> {
    pub inner: &'c mut dyn ControllerPort,
    pub stream: Option<Vec<u8>>,
}

impl<'c> Recorded<'c> {
    pub fn new(inner: &'c mut dyn ControllerPort, record: bool) -> Self {
        Self { inner, stream: record.then(Vec::new) }
    }
}

impl ControllerPort for Recorded<'_> {
    fn tick(&mut self, frame: &SensorFrame) -> ActuatorCommand {
        if let Some(stream) = self.stream.as_mut() {
            let mut buf = [0u8; fc_core::frame::MAX_FRAME];
            // A sensor frame always fits a frame buffer (its size is fixed by its fields).
            if let Ok(n) = fc_core::frame::encode(frame, &mut buf) {
                stream.extend_from_slice(buf.get(..n).unwrap_or_default());
            }
        }
        self.inner.tick(frame)
    }

    fn failure(&self) -> Option<&dyn core::fmt::Display> {
        self.inner.failure()
    }
}
