//! Child processes that a run starts (the bridge, the emulator) and always ends.
//!
//! A child is started in a process group of its own, so that what it starts in turn (QEMU under
//! the bridge) goes with it: dropping the guard kills the whole group and reaps the child, on
//! success, on error and on an early return alike. Ctrl-C reaches only the plant's own group,
//! whose handler ends the run through the port (`ipc::plant::IpcPort::interrupt_on`), and the
//! guards then end the children.

use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// A running child, and its process group when it leads one.
pub struct ChildGuard {
    child: Child,
    what: String,
    own_group: bool,
}

impl ChildGuard {
    /// Starts `command`, in a new process group if `own_group` (else in ours, so that it goes
    /// with our group); `what` names it in messages.
    pub fn spawn(mut command: Command, what: &str, own_group: bool) -> Result<Self, String> {
        use std::os::unix::process::CommandExt;
        if own_group {
            command.process_group(0);
        }
        let child = command.spawn().map_err(|e| format!("cannot start {what}: {e}"))?;
        Ok(Self { child, what: what.to_owned(), own_group })
    }

    /// Whether the child has exited, and how.
    pub fn exited(&mut self) -> Option<std::process::ExitStatus> {
        self.child.try_wait().ok().flatten()
    }

    /// Waits up to `grace` for the child to exit by itself; dropping the guard then ends its
    /// group (and the child, if it is still running).
    pub fn finish(mut self, grace: Duration) {
        let until = Instant::now() + grace;
        while Instant::now() < until && self.exited().is_none() {
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    fn kill_group(&mut self) {
        if !self.own_group {
            return;
        }
        if let Some(pid) = rustix::process::Pid::from_raw(self.child.id() as i32) {
            // The group may be gone already; nothing to do then.
            let _ = rustix::process::kill_process_group(pid, rustix::process::Signal::KILL);
        }
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        self.kill_group();
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = self.child.kill();
        }
        if self.child.wait().is_err() {
            eprintln!("warning: could not reap {}", self.what);
        }
    }
}
