//! The run log: named channels sampled at every controller tick, as serde records, and every
//! frame the controller received with the command it gave (what `plant-sim replay` feeds to a
//! controller again).
//!
//! The binary form is postcard (`LogFile`: format version, channel names, rows), compact and
//! exact; `to_csv` writes the same data with a header of names, so any variable can be plotted
//! against any other. Files are written through a temporary name and renamed: a failed run leaves
//! no half-written log.

use fc_core::msg::{ActuatorCommand, SensorFrame};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Version of the binary log format.
pub const LOG_FORMAT_VERSION: u16 = 2;

/// A log in memory and on disk.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LogFile {
    pub version: u16,
    pub names: Vec<String>,
    pub rows: Vec<Vec<f64>>,
    /// Each logged tick's sensor frame and the command that answered it.
    pub exchanges: Vec<(SensorFrame, ActuatorCommand)>,
}

impl LogFile {
    pub fn new(names: Vec<String>) -> Self {
        Self { version: LOG_FORMAT_VERSION, names, rows: Vec::new(), exchanges: Vec::new() }
    }

    /// Values of one channel.
    pub fn channel(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.names.iter().position(|n| n == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }

    /// The postcard bytes of the log.
    pub fn to_bytes(&self) -> Result<Vec<u8>, String> {
        postcard::to_allocvec(self).map_err(|e| format!("cannot encode the log: {e}"))
    }

    pub fn from_bytes(bytes: &[u8]) -> Result<Self, String> {
        let log: Self = postcard::from_bytes(bytes).map_err(|e| format!("not a plant-sim log: {e}"))?;
        if log.version != LOG_FORMAT_VERSION {
            return Err(format!("log format version {} is not {LOG_FORMAT_VERSION}", log.version));
        }
        Ok(log)
    }

    /// CSV text: a header of names, one row per record.
    pub fn to_csv(&self) -> String {
        let mut out = self.names.join(",");
        out.push('\n');
        for row in &self.rows {
            let cells: Vec<String> = row.iter().map(|v| format!("{v}")).collect();
            out.push_str(&cells.join(","));
            out.push('\n');
        }
        out
    }
}

/// Writes bytes to `path` through a temporary file in the same folder, renamed over `path`
/// when complete: a reader sees the old file or the new one, and a failed write (a full disk)
/// leaves neither a partial file nor a changed one.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".partial");
    let written = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_converts() {
        let mut log = LogFile::new(vec!["t_s".into(), "x".into()]);
        log.rows.push(vec![0.0, 1.5]);
        log.rows.push(vec![0.01, -2.25]);
        let back = LogFile::from_bytes(&log.to_bytes().unwrap()).unwrap();
        assert_eq!(back, log);
        assert_eq!(log.to_csv(), "t_s,x\n0,1.5\n0.01,-2.25\n");
        assert_eq!(log.channel("x").unwrap(), vec![1.5, -2.25]);
        assert!(LogFile::from_bytes(b"garbage").is_err());
    }
}
