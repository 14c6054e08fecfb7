//! The debugger as the firmware's host, through ARM semihosting: a line of text out, a file
//! read in, the exit status. Only the self-test uses it (semihosting stops a real processor
//! without a debugger attached).

use cortex_m_semihosting::{debug, hio, nr, syscall};

/// Writes bytes to the host's standard output (lost if there is none).
pub fn print(bytes: &[u8]) {
    if let Ok(mut out) = hio::hstdout() {
        // Nothing can be reported about a failed report.
        let _ = out.write_all(bytes);
    }
}

/// Ends the run; the host (QEMU) exits 0 for success, 1 otherwise.
pub fn exit(success: bool) -> ! {
    debug::exit(if success { debug::EXIT_SUCCESS } else { debug::EXIT_FAILURE });
    // Only reached without a debugger.
    loop {
        cortex_m::asm::wfi();
    }
}

/// A host file open for reading.
pub struct File(usize);

impl File {
    /// Opens `name` (NUL-terminated) relative to the host's working directory.
    pub fn open(name: &[u8]) -> Option<Self> {
        let len = name.len().checked_sub(1)?;
        if name.last() != Some(&0) {
            return None;
        }
        // SAFETY: SYS_OPEN reads `len` bytes of the NUL-terminated name.
        match unsafe { syscall!(OPEN, name.as_ptr(), nr::open::R_BINARY, len) } as isize {
            -1 => None,
            fd => Some(Self(fd as usize)),
        }
    }

    /// Reads into `buf`; returns the bytes read (0 at the end of the file).
    pub fn read(&mut self, buf: &mut [u8]) -> usize {
        // SAFETY: SYS_READ writes at most `buf.len()` bytes into `buf` and returns how many it
        // did not write.
        let not_read = unsafe { syscall!(READ, self.0, buf.as_mut_ptr(), buf.len()) };
        buf.len().saturating_sub(not_read)
    }
}
