//! Behaviour tests of the whole product through its public interfaces.
//!
//! The tests live in `tests/tests/`: the shipped examples loaded through the public model API
//! with the physical checks of the model issue (`vehicle_model`), and the closed loop across
//! processes, its determinism, faults and timing (`closed_loop`), the controller's redundancy
//! management with a gyro failed in flight (`redundancy`), the review's time jump replayed
//! (`time_integrity`), one fc-core dependency tree across the lockfiles
//! (`flight_dependencies`), the README's figures flown again (`readme`), and `gen design`'s
//! verification flight against `plant-sim`'s (`verification_flight`), the documented error paths
//! and atomic outputs of the programs (`error_paths`), which drive the release
//! programs as a user does. Command-line tests of one program sit next to it (`gen/tests/`).
//! This library holds what the tests share: where the examples and the programs are, and the
//! example's tables, designed once per build for all the test binaries.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().map_or_else(|| PathBuf::from("."), PathBuf::from)
}

/// Path of a file under `examples/`.
pub fn example(rel: &str) -> PathBuf {
    root().join("examples").join(rel)
}

/// A release program of the workspace (`gen`, `plant-sim`, `hil-bridge`). The closed-loop tests
/// drive the programs a user runs; `tests/run.sh` builds them first.
pub fn program(name: &str) -> PathBuf {
    let path = root().join("target/release").join(name);
    assert!(
        path.is_file(),
        "{}: build the programs first: cargo build --release --bins (tests/run.sh does)",
        path.display()
    );
    path
}

/// Runs a release program with `args`.
pub fn run(name: &str, args: &[&str]) -> Output {
    Command::new(program(name)).args(args).output().unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The example's tables (`gen design` on Kestrel-2), designed once for every test binary of a
/// build (`design_once`).
pub fn example_tables() -> &'static Path {
    static DESIGN: OnceLock<PathBuf> = OnceLock::new();
    DESIGN.get_or_init(|| design_once("design", |text| text.to_owned()))
}

/// The tables of the example as it was until 2026-12-25, its filters notching bending mode 1
/// only (`notched_bending_modes = 1`): the design whose tables let the actuators' free play ring
/// mode 2 on a soft, half-damped structure (docs/design.md), designed once as the example's are.
pub fn one_notch_tables() -> &'static Path {
    static DESIGN: OnceLock<PathBuf> = OnceLock::new();
    DESIGN.get_or_init(|| {
        design_once("one-notch", |text| {
            let edited = text.replacen("notched_bending_modes = 2", "notched_bending_modes = 1", 1);
            assert_ne!(edited, text, "the example no longer notches two modes");
            edited
        })
    })
}

/// `gen design` of the example's launcher folder with `edit` applied to `kestrel2.toml`, once per
/// build: under `target/tests/KIND-KEY`, KEY a hash of the `gen` program and the edited files,
/// written into a folder of its own and renamed into place whole (so a test never reads a
/// half-written design); folders of the same kind with other keys, and those of test processes
/// that have ended, are removed. Returns the tables' path.
fn design_once(kind: &str, edit: fn(&str) -> String) -> PathBuf {
    use std::hash::{Hash, Hasher};
    let parent = root().join("target/tests");
    let mut hasher = std::collections::hash_map::DefaultHasher::new();
    std::fs::read(program("gen")).unwrap_or_default().hash(&mut hasher);
    let mut files: Vec<PathBuf> =
        std::fs::read_dir(example("launcher")).into_iter().flatten().flatten().map(|e| e.path()).collect();
    files.sort();
    let vehicle = example("launcher/kestrel2.toml");
    let contents: Vec<(PathBuf, Vec<u8>)> = files
        .into_iter()
        .map(|file| {
            let bytes = std::fs::read(&file).unwrap_or_default();
            let bytes = if file == vehicle { edit(&String::from_utf8_lossy(&bytes)).into_bytes() } else { bytes };
            (file, bytes)
        })
        .collect();
    for (file, bytes) in &contents {
        file.file_name().hash(&mut hasher);
        bytes.hash(&mut hasher);
    }
    let key = format!("{kind}-{:016x}", hasher.finish());
    for entry in std::fs::read_dir(&parent).into_iter().flatten().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let ended = name.rsplit_once('.').is_none_or(|(_, pid)| !Path::new("/proc").join(pid).exists());
        if name.starts_with(&format!("{kind}-")) && name != key && ended {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
    let dir = parent.join(&key);
    if !dir.join("tables.bin").is_file() {
        let fresh = parent.join(format!("{key}.{}", std::process::id()));
        // The edited folder beside the design, removed with it.
        let folder = fresh.join("vehicle");
        std::fs::create_dir_all(&folder).expect("the design's folder");
        for (file, bytes) in &contents {
            std::fs::write(folder.join(file.file_name().unwrap_or_default()), bytes).expect("the vehicle's copy");
        }
        let edited = folder.join("kestrel2.toml");
        let out = run(
            "gen",
            &[
                "design",
                edited.to_str().unwrap_or_default(),
                "-o",
                fresh.to_str().unwrap_or_default(),
                "--allow-violations",
                // The tables do not depend on the dispersed Monte Carlo (verification only).
                "--draws",
                "0",
            ],
        );
        assert!(out.status.success(), "gen design: {}", String::from_utf8_lossy(&out.stderr));
        // Another test process may have put the same design in place first: keep that one.
        if std::fs::rename(&fresh, &dir).is_err() {
            let _ = std::fs::remove_dir_all(&fresh);
        }
    }
    dir.join("tables.bin")
}

/// `plant-sim run` of the example (Kestrel-2, its tables, the design wind) for `seconds` of
/// flight with a JSON summary; the caller adds the controller's options.
pub fn example_flight(seconds: &str) -> Vec<String> {
    let vehicle = example("launcher/kestrel2.toml");
    let wind = example("wind/design-wind.toml");
    let path = |p: &Path| p.to_str().unwrap_or_default().to_owned();
    vec![
        "run".into(),
        path(&vehicle),
        "--tables".into(),
        path(example_tables()),
        "--wind".into(),
        path(&wind),
        "--duration".into(),
        seconds.into(),
        "--json".into(),
    ]
}
