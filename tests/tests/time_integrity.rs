//! The flight-software review's finding (issue 12): one CRC-valid frame whose time jumps 1000 s
//! ahead, a third of the way up, once moved the schedule to its last segment for the rest of the
//! flight (the pitch gimbal at its -6 deg limit two seconds later where the undisturbed replay
//! commanded +1.2 deg, mode Nominal). Replayed here through fc-core's tick on the example's
//! tables and a logged flight through the design wind: the jump is refused with its fault bit,
//! and the flight after it stays with the undisturbed one.

use fc_core::msg::{Mode, fault};
use fc_core::table::Table;
use fc_core::tick::Controller;
use plant_sim::log::LogFile;
use tests::{example_flight, example_tables, run};

#[test]
fn a_frame_a_thousand_seconds_ahead_is_refused_and_the_flight_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let log_path = dir.path().join("run.log");
    let mut args = example_flight("80");
    args.extend(["--log".to_owned(), log_path.to_str().unwrap().to_owned()]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = run("plant-sim", &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let log = LogFile::from_bytes(&std::fs::read(&log_path).unwrap()).unwrap();
    let bytes = std::fs::read(example_tables()).unwrap();
    let fly = |jump_at: Option<usize>| {
        let mut controller = Controller::new(Table::load(&bytes).unwrap()).unwrap();
        log.exchanges
            .iter()
            .enumerate()
            .map(|(k, (frame, _))| {
                let mut frame = *frame;
                if Some(k) == jump_at {
                    frame.time_us += 1_000_000_000;
                }
                controller.tick(&frame)
            })
            .collect::<Vec<_>>()
    };
    let calm = fly(None);
    // A third of the way up the first-stage burn, 50 s.
    let k = 5000;
    let jumped = fly(Some(k));
    assert_eq!(jumped[k].faults, fault::TIME_JUMP);
    assert_eq!(jumped[k].mode, Mode::Degraded);
    // Flown on the estimator's prediction: within one tick's rate limit of the last command.
    let step_rad = Table::load(&bytes).unwrap().limits.gimbal_rate_rad_s * 0.01;
    let (now, before) = (jumped[k].gimbal_rad.as_flattened(), jumped[k - 1].gimbal_rad.as_flattened());
    assert!(now.iter().zip(before).all(|(a, b)| (a - b).abs() <= step_rad * 1.0001), "{now:?} after {before:?}");
    // The frame after it is one gap after the timeline: flown, the gap reported.
    assert_eq!((jumped[k + 1].mode, jumped[k + 1].faults), (Mode::Nominal, fault::SEQUENCE_GAP));
    // From then on nominal, within 0.05 deg of the undisturbed flight on every engine and axis
    // (measured 0.025: the estimator predicted one tick without its measurement while the filters
    // skipped a sample), where the unguarded controller went 7 deg away, to the gimbal limit; and
    // the difference dies out: below 0.001 deg over the last 10 s of the log (measured 3e-5).
    let deviation_deg: Vec<f32> = (k + 2..jumped.len())
        .map(|i| {
            assert_eq!((jumped[i].mode, jumped[i].faults), (Mode::Nominal, 0), "tick {i}");
            let (a, b) = (jumped[i].gimbal_rad.as_flattened(), calm[i].gimbal_rad.as_flattened());
            a.iter().zip(b).map(|(x, y)| (x - y).abs().to_degrees()).fold(0.0f32, f32::max)
        })
        .collect();
    let worst_deg = deviation_deg.iter().copied().fold(0.0f32, f32::max);
    let late_deg = deviation_deg[deviation_deg.len() - 1000..].iter().copied().fold(0.0f32, f32::max);
    assert!(worst_deg < 0.05 && late_deg < 0.001, "{worst_deg} deg from the undisturbed flight, {late_deg} late");
    std::fs::remove_dir_all(&dir).unwrap();
}
