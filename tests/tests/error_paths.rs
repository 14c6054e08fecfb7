//! The documented error behaviour of the three programs (docs/cli.md): unusable arguments exit
//! 2; a run that cannot go on exits 1 with one line naming the file, field or frame; no output
//! is left half-written, and every output replaces its file whole (a rename, never an
//! overwrite in place).

use std::io::{Read, Write};
use std::os::unix::fs::MetadataExt;
use std::path::Path;
use tests::{example, example_tables, run};

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The one line of a failed run: exit 1, a single `error: ` line containing every `part`.
fn fails_in_one_line(out: &std::process::Output, parts: &[&str]) {
    let text = stderr(out);
    assert_eq!(out.status.code(), Some(1), "{text}");
    let lines: Vec<&str> = text.lines().filter(|l| !l.starts_with("warning: ")).collect();
    assert_eq!(lines.len(), 1, "{text}");
    assert!(lines[0].starts_with("error: "), "{text}");
    for part in parts {
        assert!(lines[0].contains(part), "{:?} does not name {part:?}", lines[0]);
    }
}

#[test]
fn unusable_arguments_exit_2() {
    for (program, args) in [
        ("gen", &["design"][..]),
        ("gen", &["modes", "v.toml", "--no-such-flag"]),
        ("plant-sim", &["run"]),
        ("plant-sim", &["run", "v.toml", "--duration", "soon"]),
        ("hil-bridge", &["controller", "--no-such-flag"]),
    ] {
        let out = run(program, args);
        assert_eq!(out.status.code(), Some(2), "{program} {args:?}: {}", stderr(&out));
        assert!(stderr(&out).starts_with("error: "), "{program} {args:?}: {}", stderr(&out));
    }
}

/// Tables made for another controller rate than the vehicle's are refused before the flight.
#[test]
fn tables_for_another_controller_rate_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for entry in std::fs::read_dir(example("launcher")).unwrap() {
        let path = entry.unwrap().path();
        let mut text = std::fs::read_to_string(&path).unwrap();
        if path.file_name().unwrap() == "kestrel2.toml" {
            assert!(text.contains("controller_rate_hz = 100.0"));
            text = text.replacen("controller_rate_hz = 100.0", "controller_rate_hz = 50.0", 1);
        }
        std::fs::write(dir.path().join(path.file_name().unwrap()), text).unwrap();
    }
    let vehicle = dir.path().join("kestrel2.toml");
    let tables = example_tables().to_str().unwrap();
    let log = dir.path().join("run.log");
    let out = run("plant-sim", &["run", vehicle.to_str().unwrap(), "--tables", tables, "--log", log.to_str().unwrap()]);
    fails_in_one_line(&out, &[tables, "100 Hz", "50 Hz"]);
    assert!(!log.exists());
}

/// A state that turns non-finite (a gust of 1e30 m/s) ends the run with exit 1 at the time it
/// happened; the log of the flight up to then is written whole, for diagnosis, and named.
#[test]
fn a_non_finite_state_fails_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let wind = dir.path().join("storm.toml");
    std::fs::write(
        &wind,
        "[[gusts]]\naltitude_m = 1000.0\nlength_m = 200.0\namplitude_m_s = 1e30\ndirection_deg = 270.0\n",
    )
    .unwrap();
    let log = dir.path().join("run.log");
    let vehicle = example("launcher/kestrel2.toml");
    let args = ["run", vehicle.to_str().unwrap(), "--wind", wind.to_str().unwrap(), "--duration", "30", "--log"];
    let out = run("plant-sim", &[&args[..], &[log.to_str().unwrap()]].concat());
    fails_in_one_line(&out, &["kestrel2.toml", "non-finite at t = ", log.to_str().unwrap()]);
    let written = plant_sim::log::LogFile::from_bytes(&std::fs::read(&log).unwrap()).unwrap();
    let last = written.rows.last().unwrap()[0];
    assert!(last > 5.0 && last < 30.0, "the log ends at {last} s");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "only the wind and the log");
}

/// A flight processor on the `--pil` socket that answers 50 frames and then goes silent: the
/// run fails after the link's 10 s timeout, naming the socket and the frame it waited for.
#[test]
fn a_processor_that_stops_answering_fails_the_run() {
    use fc_core::frame::{Decoder, MAX_FRAME, encode};
    use fc_core::msg::{ActuatorCommand, Control, SensorFrame};
    let dir = tempfile::tempdir().unwrap();
    let socket = dir.path().join("uart.sock");
    let listener = std::os::unix::net::UnixListener::bind(&socket).unwrap();
    let processor = std::thread::spawn(move || {
        let (mut s, _) = listener.accept().unwrap();
        let (mut decoder, mut byte, mut out, mut answered) = (Decoder::new(), [0u8; 1], [0u8; MAX_FRAME], 0);
        while s.read_exact(&mut byte).is_ok() {
            let Some(Ok(frame)) = decoder.push(byte[0]) else { continue };
            let n = if let Ok(c) = frame.message::<Control>() {
                encode(&c, &mut out).unwrap()
            } else if let Ok(f) = frame.message::<SensorFrame>() {
                if answered == 50 {
                    continue;
                }
                answered += 1;
                encode(&ActuatorCommand { sequence: f.sequence, time_us: f.time_us, ..Default::default() }, &mut out)
                    .unwrap()
            } else {
                continue;
            };
            if s.write_all(&out[..n]).is_err() {
                break;
            }
        }
        answered
    });
    let vehicle = example("launcher/kestrel2.toml");
    let out =
        run("plant-sim", &["run", vehicle.to_str().unwrap(), "--pil", socket.to_str().unwrap(), "--duration", "5"]);
    // Frames 0 to 49 were answered: frame 50 is the one waited for.
    fails_in_one_line(
        &out,
        &[socket.to_str().unwrap(), "stopped answering", "no command for frame 50 within 10000 ms"],
    );
    assert_eq!(processor.join().unwrap(), 50);
}

/// `--plot` writes its figure through a temporary file: a plot that cannot be written and a
/// command that fails leave nothing, and a written one replaces the file whole.
#[test]
fn a_failed_plot_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let vehicle = example("launcher/kestrel2.toml");
    let nowhere = dir.path().join("missing/modes.svg");
    let out = run("gen", &["modes", vehicle.to_str().unwrap(), "--plot", nowhere.to_str().unwrap()]);
    fails_in_one_line(&out, &["missing/modes.svg"]);
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "name = 3\n").unwrap();
    let figure = dir.path().join("modes.svg");
    let out = run("gen", &["modes", bad.to_str().unwrap(), "--plot", figure.to_str().unwrap()]);
    fails_in_one_line(&out, &["bad.toml"]);
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, ["bad.toml"]);
}

/// Each output file is replaced by a rename: a file already at the path, hard-linked to a
/// witness, keeps the witness's bytes (an in-place write would change both), and no
/// temporary file stays beside it.
fn replaced_whole(outputs: &[&Path], command: impl FnOnce()) {
    let folder = outputs[0].parent().unwrap();
    let witnesses = folder.join("witnesses");
    std::fs::create_dir_all(&witnesses).unwrap();
    for (k, path) in outputs.iter().enumerate() {
        let witness = witnesses.join(k.to_string());
        std::fs::write(&witness, b"the old file").unwrap();
        std::fs::hard_link(&witness, path).unwrap();
    }
    command();
    for (k, path) in outputs.iter().enumerate() {
        let witness = witnesses.join(k.to_string());
        assert_eq!(std::fs::read(&witness).unwrap(), b"the old file", "{} was written in place", path.display());
        assert_ne!(std::fs::metadata(path).unwrap().ino(), std::fs::metadata(&witness).unwrap().ino());
        assert!(std::fs::metadata(path).unwrap().len() > 100, "{}", path.display());
    }
    let stray: Vec<_> = std::fs::read_dir(folder)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("partial") || n.contains("tmp"))
        .collect();
    assert!(stray.is_empty(), "{stray:?}");
}

#[test]
fn every_output_replaces_its_file_whole() {
    let dir = tempfile::tempdir().unwrap();
    let file = |name: &str| dir.path().join(name);
    let vehicle = example("launcher/kestrel2.toml");
    let v = vehicle.to_str().unwrap();
    let ok = |out: std::process::Output| assert!(out.status.success(), "{}", stderr(&out));
    let (csv, bin) = (file("ref.csv"), file("ref.bin"));
    replaced_whole(&[&csv, &bin], || ok(run("gen", &["trajectory", v, "-o", csv.to_str().unwrap()])));
    let (log, frames, log_csv) = (file("run.log"), file("run.frames"), file("run.csv"));
    let tables = example_tables().to_str().unwrap();
    replaced_whole(&[&log, &frames], || {
        let (l, f) = (log.to_str().unwrap(), frames.to_str().unwrap());
        ok(run("plant-sim", &["run", v, "--tables", tables, "--duration", "2", "--log", l, "--record-frames", f]))
    });
    replaced_whole(&[&log_csv], || {
        ok(run("plant-sim", &["csv", log.to_str().unwrap(), "-o", log_csv.to_str().unwrap()]))
    });
    let (linear, figure) = (file("pitch60.json"), file("modes.svg"));
    replaced_whole(&[&linear], || ok(run("gen", &["linearize", v, "--time", "60", "-o", linear.to_str().unwrap()])));
    replaced_whole(&[&figure], || ok(run("gen", &["modes", v, "--plot", figure.to_str().unwrap()])));
}

#[test]
fn gen_design_replaces_each_output_whole() {
    let dir = tempfile::tempdir().unwrap();
    let names = ["tables.bin", "tables.json", "margins.json", "flights.json"];
    let outputs: Vec<_> = names.iter().map(|n| dir.path().join(n)).collect();
    let vehicle = example("launcher/kestrel2.toml");
    replaced_whole(&outputs.iter().map(|p| p.as_path()).collect::<Vec<_>>(), || {
        // Without the dispersed Monte Carlo: what is checked is how the files are replaced.
        let out =
            run("gen", &["design", vehicle.to_str().unwrap(), "-o", dir.path().to_str().unwrap(), "--draws", "0"]);
        assert!(out.status.success(), "{}", stderr(&out));
    });
}

/// A trade study's grid the vehicle file could not hold is refused before any design, in one
/// line naming the option and the value, and no output directory is made.
#[test]
fn trade_studies_refuse_values_the_vehicle_could_not_hold() {
    let vehicle = example("launcher/kestrel2.toml");
    let v = vehicle.to_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("trade");
    let o = out_dir.to_str().unwrap();
    for (args, parts) in [
        (&["sensor", v, "--stations", "60", "-o", o][..], &["--stations", "60 m", "outside the body", "50 m"][..]),
        (
            &["sensor", v, "--stations", "20", "--sensor", "lateral accelerometer", "-o", o],
            &["--sensor", "`lateral accelerometer`", "not one the controller measures with", "INS"],
        ),
        (&["sensor", v, "--stations", "20", "--sensor", "star tracker", "-o", o], &["kestrel2.toml", "`star tracker`"]),
        (&["actuator", v, "-o", o], &["--bandwidth-hz or --rate-limit-deg-s"]),
        (&["actuator", v, "--bandwidth-hz", "0", "-o", o], &["--bandwidth-hz", "0 must be positive"]),
        (&["actuator", v, "--rate-limit-deg-s", "10", "--engine", "S3", "-o", o], &["--engine", "`S3`"]),
        (&["program", v, "--pitch-kick-deg", "95", "-o", o], &["--pitch-kick-deg", "95", "below 90"]),
    ] {
        let out = run("gen", &[&["trade"][..], args].concat());
        fails_in_one_line(&out, parts);
        assert!(!out_dir.exists(), "{args:?} made {o}");
    }
}
