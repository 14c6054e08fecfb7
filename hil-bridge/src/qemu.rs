//! The emulated flight processor: QEMU's `mps2-an386` (Cortex-M4F) running the `serve` firmware,
//! its UART0 on a Unix socket, in deterministic virtual time (`-icount shift=0`).

use crate::process::ChildGuard;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A running emulator and the socket of its UART.
pub struct Emulator {
    pub socket: PathBuf,
    /// Ended when dropped.
    _qemu: ChildGuard,
    dir: PathBuf,
}

impl Emulator {
    /// Starts `firmware` (an ELF) on `machine` with `cpu`, and waits up to `timeout` for its UART
    /// socket to appear.
    pub fn start(firmware: &Path, machine: &str, cpu: &str, timeout: Duration) -> Result<Self, String> {
        if !firmware.is_file() {
            return Err(format!("{}: no such firmware (build it: see docs/firmware.md)", firmware.display()));
        }
        let dir = std::env::temp_dir().join(format!("hil-bridge-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let socket = dir.join("uart.sock");
        let _ = std::fs::remove_file(&socket);
        let mut qemu = Command::new("qemu-system-arm");
        qemu.args(["-machine", machine, "-cpu", cpu, "-nographic", "-monitor", "none", "-icount", "shift=0"])
            .arg("-chardev")
            .arg(format!("socket,id=s0,path={},server=on,wait=off", socket.display()))
            .args(["-serial", "chardev:s0", "-kernel"])
            .arg(firmware)
            .stdin(Stdio::null())
            .stdout(Stdio::null());
        let mut guard = ChildGuard::spawn(qemu, "qemu-system-arm (is the qemu-system-arm package installed?)", false)?;
        let until = Instant::now() + timeout;
        while !socket.exists() {
            if let Some(status) = guard.exited() {
                return Err(format!("qemu-system-arm exited at start ({status})"));
            }
            if Instant::now() > until {
                return Err(format!("qemu-system-arm opened no UART socket within {} ms", timeout.as_millis()));
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        Ok(Self { socket, _qemu: guard, dir })
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}
