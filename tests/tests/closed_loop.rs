//! The customer's loop: the plant and the controller in two processes over iceoryx2, and the
//! determinism, fault and timing tests of it.
//!
//! Each test flies the example (Kestrel-2, its design tables, the design wind) with the release
//! programs: `plant-sim run --controller ...`, which starts `hil-bridge` itself, or a bridge the
//! test starts by hand (`--attach`). After each run nothing of its shared memory may be left
//! (`hil_bridge::ipc::leftover_files`). The flight processor behind the same bridge is in
//! `tests/cross.sh` (it needs the cross-built firmware and QEMU).

use serde_json::Value;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tests::{example_flight as flight, example_tables, program, run};

/// `plant-sim` with the flight arguments and `extra`; the JSON summary on success.
fn fly(seconds: &str, extra: &[&str]) -> Value {
    let mut args = flight(seconds);
    args.extend(extra.iter().map(|s| (*s).to_owned()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = run("plant-sim", &args);
    assert!(out.status.success(), "plant-sim {extra:?}: {}", String::from_utf8_lossy(&out.stderr));
    let json: Value = serde_json::from_slice(&out.stdout).unwrap();
    // A bridge started by hand (`--attach`) is still running: its test checks after it ends.
    if let Some(run_id) = json["link"]["run_id"].as_str().filter(|_| !extra.contains(&"--attach")) {
        assert_no_leftovers(run_id);
    }
    json
}

fn assert_no_leftovers(run_id: &str) {
    let left = hil_bridge::ipc::leftover_files(run_id);
    assert!(left.is_empty(), "run {run_id} left {left:?}");
}

fn digest(json: &Value) -> &str {
    json["command_digest"].as_str().unwrap()
}

fn count(json: &Value, field: &str) -> u64 {
    json["link"][field].as_u64().unwrap_or_else(|| panic!("no link.{field} in {json}"))
}

/// A unique run id for a test.
fn run_id(test: &str) -> String {
    format!("{test}-{}", std::process::id())
}

/// `hil-bridge controller` started by hand for run `id`.
fn bridge(id: &str, extra: &[&str]) -> Child {
    Command::new(program("hil-bridge"))
        .args(["controller", "--tables", example_tables().to_str().unwrap(), "--run-id", id, "--json"])
        .args(extra)
        .stdin(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// `plant-sim` with the flight arguments and `extra`, in the background.
fn spawn_plant(seconds: &str, extra: &[&str], output: Stdio) -> Child {
    let mut args = flight(seconds);
    args.extend(extra.iter().map(|s| (*s).to_owned()));
    Command::new(program("plant-sim")).args(&args).stdout(output).stderr(Stdio::piped()).spawn().unwrap()
}

/// Waits up to `limit` for `child` to exit; its status, or `None` (then it is killed).
fn wait_for(child: &mut Child, limit: Duration) -> Option<std::process::ExitStatus> {
    let until = Instant::now() + limit;
    while Instant::now() < until {
        if let Some(status) = child.try_wait().unwrap() {
            return Some(status);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

/// 20 s of flight: the same vehicle, tables, wind and seed give the same command digest in
/// process and over iceoryx2, and twice in a row over iceoryx2, with a clean link.
#[test]
fn the_commands_are_bit_identical_in_process_and_over_ipc() {
    let in_process = fly("20", &["--controller", "in-process"]);
    let first = fly("20", &["--controller", "ipc"]);
    let second = fly("20", &["--controller", "ipc"]);
    assert_eq!(in_process["controller"], "in-process");
    assert_eq!(first["controller"], "ipc");
    assert_eq!(digest(&first), digest(&in_process));
    assert_eq!(digest(&second), digest(&in_process));
    // 100 Hz for 20 s: 2000 frames, every one answered.
    assert_eq!(first["ticks"], 2000);
    for field in ["lost_frames", "late_ticks", "corrupt", "stale", "outage_ticks"] {
        assert_eq!(count(&first, field), 0, "{field}");
    }
    // Another seed flies other commands: the digest sees the difference.
    let other = fly("20", &["--controller", "ipc", "--seed", "2"]);
    assert_ne!(digest(&other), digest(&in_process));
}

/// Every injected fault is detected at the frame it hits and accounted: a dropped, corrupted or
/// reordered message costs its frame's command (held command, `lost_frames`); a duplicated or
/// reordered one arrives for an earlier frame and is dropped (`stale`); a corrupted command is
/// refused by its CRC (`corrupt`). The bridge's own count of what it injected closes the books.
#[test]
fn injected_faults_are_detected_and_counted() {
    for (kind, spec) in [
        ("drop", "drop:0.02"),
        ("duplicate", "duplicate:0.02"),
        ("reorder", "reorder:0.02"),
        ("corrupt", "corrupt:0.02"),
    ] {
        let id = run_id(&format!("inject-{kind}"));
        let mut controller = bridge(&id, &["--inject", spec, "--inject-seed", "5"]);
        let json = fly("10", &["--controller", "ipc", "--attach", "--run-id", &id, "--timeout-ms", "100"]);
        assert!(
            wait_for(&mut controller, Duration::from_secs(10)).is_some_and(|s| s.success()),
            "{kind}: the bridge did not end cleanly"
        );
        let mut stderr = String::new();
        std::io::Read::read_to_string(controller.stderr.as_mut().unwrap(), &mut stderr).unwrap();
        let served: Value = serde_json::from_str(stderr.lines().last().unwrap()).unwrap();
        let injected = |field: &str| {
            served["injected_frames"][field].as_u64().unwrap() + served["injected_commands"][field].as_u64().unwrap()
        };
        let (dropped, duplicated, reordered, corrupted) =
            (injected("dropped"), injected("duplicated"), injected("reordered"), injected("corrupted"));
        assert!(dropped + duplicated + reordered + corrupted >= 10, "{kind}: too few faults injected: {served}");
        // A message held back for reordering at the very end may never be released.
        let lost = count(&json, "lost_frames");
        assert!(lost.abs_diff(dropped + corrupted + reordered) <= 1, "{kind}: lost {lost}, injected {served}");
        let stale = count(&json, "stale");
        assert!(stale.abs_diff(duplicated + reordered) <= 1, "{kind}: stale {stale}, injected {served}");
        assert_eq!(count(&json, "corrupt"), served["injected_commands"]["corrupted"].as_u64().unwrap(), "{kind}");
        assert_eq!(
            served["corrupt_frames"].as_u64().unwrap(),
            served["injected_frames"]["corrupted"].as_u64().unwrap()
        );
        // A lost frame is noticed at that frame: within the timeout, never a deadlock.
        assert_eq!(json["ticks"], 1000);
        assert_no_leftovers(&id);
    }
}

/// The controller process dies mid-flight (exits without clean-up after 500 ticks): the plant
/// notices at the next frame, flies the safe command, restarts it, and the new controller
/// resynchronises (hello, then the next frame).
#[test]
fn a_dead_controller_is_detected_restarted_and_resynchronised() {
    let json = fly("10", &["--controller", "ipc", "--crash-controller-after", "500", "--timeout-ms", "500"]);
    let events: Vec<&str> = json["link"]["events"].as_array().unwrap().iter().map(|e| e.as_str().unwrap()).collect();
    assert_eq!(events.len(), 3, "{events:?}");
    // Frame 499 is the first one the dead controller never answered: detected at that frame.
    assert!(events[0].contains("(frame 499)") && events[0].contains("died"), "{events:?}");
    assert!(events[1].contains("restarted") && events[2].contains("resynchronised"), "{events:?}");
    assert_eq!(count(&json, "resyncs"), 1);
    assert_eq!(json["ticks"], 1000);
    // The safe command of the frame it missed is reported as faulted.
    assert!(json["fault_ticks"].as_u64().unwrap() >= 1);
}

/// A controller started by hand and killed (SIGKILL) mid-flight in real time: the plant notices
/// within its timeout, and a controller started again resynchronises.
#[test]
fn a_killed_controller_is_noticed_and_a_new_one_taken_back() {
    let id = run_id("kill-controller");
    let mut first = bridge(&id, &[]);
    let mut plant =
        spawn_plant("6", &["--controller", "ipc", "--attach", "--run-id", &id, "--realtime"], Stdio::piped());
    std::thread::sleep(Duration::from_secs(2));
    first.kill().unwrap();
    first.wait().unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let mut second = bridge(&id, &[]);
    let out = {
        assert!(wait_for(&mut plant, Duration::from_secs(30)).is_some(), "the plant hung");
        let mut s = String::new();
        std::io::Read::read_to_string(plant.stdout.as_mut().unwrap(), &mut s).unwrap();
        s
    };
    assert!(wait_for(&mut second, Duration::from_secs(10)).is_some_and(|s| s.success()));
    let json: Value = serde_json::from_str(&out).unwrap();
    let events = json["link"]["events"].to_string();
    assert!(events.contains("died") && events.contains("resynchronised"), "{events}");
    assert_eq!(count(&json, "resyncs"), 1);
    // About half a second of flight on the safe command while no controller was there.
    let outage = count(&json, "outage_ticks");
    assert!((20..=150).contains(&outage), "{outage} outage ticks");
    assert_no_leftovers(&id);
}

/// The plant killed mid-flight: the controller side notices its peer dead, removes what it
/// left, and exits cleanly.
#[test]
fn a_killed_plant_lets_the_controller_exit_cleanly() {
    let id = run_id("kill-plant");
    let mut controller = bridge(&id, &[]);
    let mut plant =
        spawn_plant("20", &["--controller", "ipc", "--attach", "--run-id", &id, "--realtime"], Stdio::null());
    std::thread::sleep(Duration::from_millis(1500));
    plant.kill().unwrap();
    plant.wait().unwrap();
    let status = wait_for(&mut controller, Duration::from_secs(5));
    assert!(status.is_some_and(|s| s.success()), "the controller did not exit cleanly: {status:?}");
    let mut stderr = String::new();
    std::io::Read::read_to_string(controller.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert!(stderr.contains("the plant's process is dead"), "{stderr}");
    assert_no_leftovers(&id);
}

/// Ctrl-C (SIGINT to the plant alone, as a terminal sends it to the plant's process group) ends
/// the run through its link: one line, exit 1, the bridge it started ended, nothing left.
#[test]
fn ctrl_c_ends_the_run_and_everything_it_started() {
    let id = run_id("ctrl-c");
    let mut plant = spawn_plant("20", &["--controller", "ipc", "--run-id", &id, "--realtime"], Stdio::null());
    std::thread::sleep(Duration::from_millis(2000));
    let sent = Command::new("kill").args(["-INT", &plant.id().to_string()]).status().unwrap();
    assert!(sent.success());
    let status = wait_for(&mut plant, Duration::from_secs(5));
    assert_eq!(status.and_then(|s| s.code()), Some(1), "the plant did not end on SIGINT");
    let mut stderr = String::new();
    std::io::Read::read_to_string(plant.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert!(stderr.contains("interrupted"), "{stderr}");
    let bridges = Command::new("pgrep").args(["-f", &format!("--run-id {id}")]).output().unwrap();
    assert!(bridges.stdout.is_empty(), "bridge processes left: {}", String::from_utf8_lossy(&bridges.stdout));
    assert_no_leftovers(&id);
}

/// Real time on the host: a controller slowed past the period (15 ms against 10 ms) slips, and
/// each slip is counted and answered with the held command, never a crash. The nominal run (a
/// round trip of microseconds) keeps its deadlines on an idle machine; the test command shares
/// two cores between test binaries, so a stall may make a few ticks late, and the test asserts
/// only that slips are the slow controller's (a timing is no pass/fail criterion).
#[test]
fn real_time_counts_slips_of_a_slow_controller() {
    let nominal = fly("3", &["--controller", "ipc", "--realtime"]);
    assert!(
        count(&nominal, "late_ticks") <= 30,
        "{} of 300 ticks late with a nominal controller",
        count(&nominal, "late_ticks")
    );
    assert!(nominal["wall_s"].as_f64().unwrap() >= 2.9, "real time runs at wall clock");
    let slow = fly("3", &["--controller", "ipc", "--realtime", "--slow-controller-us", "15000"]);
    let late = count(&slow, "late_ticks");
    assert!(late >= 100, "{late} slips of 300 ticks with a 15 ms controller on a 10 ms period");
    assert_eq!(slow["ticks"], 300);
}

/// Replay: a logged run's frames fed again to the controller, in process and over iceoryx2,
/// reproduce its commands bit for bit; other tables are named at the first tick that differs.
#[test]
fn a_logged_run_replays_bit_for_bit() {
    let dir = std::env::temp_dir().join(format!("fc-tests-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("run.log");
    fly("5", &["--log", log.to_str().unwrap()]);
    let tables = example_tables().to_str().unwrap();
    for place in ["in-process", "ipc"] {
        let out = run("plant-sim", &["replay", log.to_str().unwrap(), "--tables", tables, "--controller", place]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{place}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(text.contains("replayed 500 ticks: every command bit-identical"), "{text}");
    }
    // Tables with another gimbal rate limit: a different controller, found at its first difference.
    let other = dir.join("other.bin");
    std::fs::write(&other, retabled(|limits| limits.gimbal_rate_rad_s *= 0.001)).unwrap();
    let out = run("plant-sim", &["replay", log.to_str().unwrap(), "--tables", other.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(err.contains("differ, the first at tick"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A controller flying other tables than the plant's is refused at hello, with one line that
/// names both CRCs.
#[test]
fn a_controller_with_other_tables_is_refused() {
    let dir = std::env::temp_dir().join(format!("fc-tests-mismatch-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let other = dir.join("other.bin");
    std::fs::write(&other, retabled(|limits| limits.gimbal_rate_rad_s *= 0.5)).unwrap();
    let id = run_id("mismatch");
    let mut controller = Command::new(program("hil-bridge"))
        .args(["controller", "--tables", other.to_str().unwrap(), "--run-id", &id])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut args = flight("1");
    args.extend(["--controller", "ipc", "--attach", "--run-id", &id].map(String::from));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = run("plant-sim", &args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("the controller flies tables with CRC") && err.contains("the plant was given"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    // The refusing controller exits too, and the refused run leaves nothing behind.
    assert!(wait_for(&mut controller, Duration::from_secs(5)).is_some_and(|s| !s.success()));
    assert_no_leftovers(&id);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The example's tables written again with `edit` applied to their limits (a new CRC).
fn retabled(edit: impl Fn(&mut fc_core::table::Limits)) -> Vec<u8> {
    let bytes = std::fs::read(example_tables()).unwrap();
    let table = fc_core::table::Table::load(&bytes).unwrap();
    let mut limits = table.limits;
    edit(&mut limits);
    let program: Vec<_> = (0..table.program_len()).map(|i| table.program(i).unwrap()).collect();
    let points: Vec<_> = (0..table.points()).map(|i| table.point(i).unwrap()).collect();
    let mut out = vec![0u8; bytes.len() + 1024];
    let h = &table.header;
    let contents = fc_core::table::Contents {
        vehicle: h.vehicle.as_str(),
        rate_hz: h.rate_hz,
        valid_s: h.valid_s,
        gyros: h.gyros,
        limits,
        program: &program,
        points: &points,
    };
    let n = fc_core::table::write(&contents, &mut out).unwrap();
    out.truncate(n);
    out
}
