//! `gen montecarlo`: a campaign of dispersed closed-loop flights of the first-stage burn, fc-core
//! running the tables on the full flexible plant, each flight judged against the vehicle's limits.
//!
//! A run draws every parameter of the vehicle's `[dispersions]` (the same table `gen design`
//! verifies against: the design's parameters and what only a flight has, see
//! `plant_sim::dispersion`), one of the campaign's winds, and the seed of its sensor noise and
//! turbulence, from the ChaCha8 stream `CAMPAIGN_STREAM + i` of the campaign seed: run i depends
//! on (seed, i) only, so it can be flown alone, on any thread or on any machine of a cluster
//! (`--shard K/M`, merged by `table::merge`) with the same result. The bending modes are solved
//! once for the campaign (`ModeGrid`); each run builds its dispersed coefficients from them.
//!
//! `table` is the results table (one CSV row per run) and its shards; `envelopes` every run's
//! per-second peaks and their percentiles over time; `summary` the campaign's percentiles,
//! failing runs and the ranking of the parameters that drive the limits.

pub mod envelopes;
pub mod summary;
pub mod table;

use crate::{diagnosis, flight};
use fc_core::msg::Control;
use hil_bridge::remote::{Bridge, BridgeOptions, Where};
use plant_sim::Model;
use plant_sim::coefficients::{Coefficients, ModeGrid};
use plant_sim::dispersion::{Dispersions, FlightParameter, Parameter, Values, dispersed_coefficients};
use plant_sim::log::write_atomically;
use plant_sim::scenario::{Perturbation, Scenario};
use plant_sim::summary::Summary;
use plant_sim::wind::Wind;
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

/// The first ChaCha8 stream of a campaign's runs: far above the streams of `gen design`'s draws
/// (`2 point + plane`), so a campaign never repeats a design draw.
pub const CAMPAIGN_STREAM: u64 = 1 << 32;

/// The flight-only parameters drawn as one value per run (the misalignment is drawn per engine
/// and plane, the biases per sensor).
pub const SCALAR_FLIGHT_PARAMETERS: [FlightParameter; 6] = [
    FlightParameter::DragCoefficient,
    FlightParameter::GimbalRateLimit,
    FlightParameter::WindSpeed,
    FlightParameter::GustAltitude,
    FlightParameter::SensorNoise,
    FlightParameter::MassFlow,
];

/// What one run draws.
#[derive(Debug, Clone, PartialEq)]
pub struct RunDraw {
    /// The design's parameters, in the order of `Parameter::ALL`.
    pub design: Values,
    /// Drag, gimbal rate limit and wind speed factors, the gusts' altitude shift (m), the
    /// sensors' noise factor and the engines' mass-flow factor (`SCALAR_FLIGHT_PARAMETERS`).
    pub flight: [f64; 6],
    /// Per engine, the added thrust misalignment (pitch, yaw), deg.
    pub misalignment_deg: Vec<[f64; 2]>,
    /// Per sensor, the added bias in its kind's parameter unit (deg, deg/s, m/s^2:
    /// `FlightParameter::bias_of`).
    pub sensor_bias: Vec<f64>,
    /// Index of the campaign wind flown (0 when the campaign has none: calm air).
    pub wind: usize,
    /// Seed of the run's sensor noise and turbulence.
    pub seed: u64,
}

/// One flown run.
#[derive(Debug, Clone)]
pub struct Run {
    pub index: usize,
    pub draw: RunDraw,
    pub summary: Summary,
    pub command_digest: u64,
    /// What the flight exceeded (`Summary::exceeded`); empty when it passes.
    pub exceeded: Vec<String>,
    /// A run that fails on a ringing mode is flown again with its actuators' free play and
    /// friction removed (`Perturbation::smooth_actuators`, the actuator of the linear models):
    /// the ringing modes that still fail it (empty: the free play drove them). `None` for a run
    /// that fails on no ringing mode.
    pub ringing_without_free_play: Option<Vec<String>>,
    /// For a run whose modes still ring without the free play: the draw's linear loop's least
    /// closed-loop damping of those modes over their structural damping
    /// (`diagnosis::damping_fractions`, the least over the calls; NaN when the draw has no
    /// linear model). `None` for every other run.
    pub ringing_linear_damping_fraction: Option<f64>,
}

/// Where each run's controller runs; the results do not depend on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ControllerPlace {
    /// fc-core's tick in this process.
    InProcess,
    /// fc-core's tick in a `hil-bridge controller` process per run, over iceoryx2 (lockstep).
    Ipc,
}

/// A campaign: the vehicle, the tables it flies, its winds and seed.
pub struct Campaign<'m> {
    pub model: &'m Model<'m>,
    grid: ModeGrid,
    /// The nominal vehicle's coefficients on `grid`, which every run's dispersed ones start from.
    coefficients: Coefficients,
    pub tables: Vec<u8>,
    /// The tables' file: the bridge's controller process loads it.
    pub tables_file: PathBuf,
    /// The tables' hello, which the bridge's controller must answer.
    hello: Control,
    pub controller: ControllerPlace,
    /// Named wind environments; a run flies one of them, its speeds scaled by its draw.
    pub winds: Vec<(String, Wind)>,
    pub seed: u64,
    pub gimbal_limit_deg: f64,
}

impl<'m> Campaign<'m> {
    /// Reads the tables, checks that they load and solves the modes; `seed` defaults to the
    /// dispersions'.
    pub fn new(
        model: &'m Model<'m>,
        tables_file: &Path,
        controller: ControllerPlace,
        winds: Vec<(String, Wind)>,
        seed: Option<u64>,
    ) -> Result<Self, String> {
        let tables = std::fs::read(tables_file).map_err(|e| format!("{}: cannot read: {e}", tables_file.display()))?;
        let table = fc_core::table::Table::load(&tables)
            .map_err(|e| format!("{}: the tables do not load: {e:?}", tables_file.display()))?;
        let gimbal_limit_deg = f64::from(table.limits.gimbal_rad).to_degrees();
        let (modes, end_s) = (model.vehicle.spec.design.bending_modes, model.vehicle.first_stage_end_s());
        let grid = ModeGrid::until(model, modes, end_s).map_err(|e| e.to_string())?;
        let coefficients = Coefficients::from_modes(model, &grid);
        let seed = seed.unwrap_or(model.vehicle.spec.dispersions.seed);
        let (tables_file, hello) = (tables_file.to_path_buf(), table.hello(std::process::id()));
        Ok(Self { model, grid, coefficients, tables, tables_file, hello, controller, winds, seed, gimbal_limit_deg })
    }

    fn dispersions(&self) -> &Dispersions {
        &self.model.vehicle.spec.dispersions
    }

    /// Run i's draw: the ChaCha8 stream `CAMPAIGN_STREAM + i` of the campaign seed.
    pub fn draw(&self, index: usize) -> RunDraw {
        let d = self.dispersions();
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(CAMPAIGN_STREAM + index as u64);
        let design = d.draw(&mut rng);
        let flight = SCALAR_FLIGHT_PARAMETERS.map(|p| d.of_flight(p).sample(&mut rng));
        let misalignment = d.of_flight(FlightParameter::ThrustMisalignment);
        let misalignment_deg = (0..self.model.vehicle.spec.engines.len())
            .map(|_| [misalignment.sample(&mut rng), misalignment.sample(&mut rng)])
            .collect();
        let sensor_bias = (self.model.vehicle.spec.sensors.iter())
            .map(|s| d.of_flight(FlightParameter::bias_of(s.kind).0).sample(&mut rng))
            .collect();
        let wind = if self.winds.len() > 1 { rng.random_range(0..self.winds.len()) } else { 0 };
        RunDraw { design, flight, misalignment_deg, sensor_bias, wind, seed: rng.next_u64() }
    }

    /// What a draw flies: its vehicle's coefficients and its scenario (with the actuators' free
    /// play).
    pub fn flight_of(&self, draw: &RunDraw) -> (Coefficients, Scenario) {
        let coefficients = dispersed_coefficients(self.model, &self.grid, &self.coefficients, &draw.design);
        let value = |p: Parameter| draw.design[p.index()];
        let wind = self
            .winds
            .get(draw.wind)
            .map_or_else(Wind::default, |(_, w)| w.scaled(draw.flight[2]).with_gusts_raised(draw.flight[3]));
        let mut scenario = flight::first_stage(self.model, &wind, draw.seed);
        // A faster flow burns the first stage out before its separation time: the flight ends
        // there, where the stage would separate (its pendulums have no axial load to ride on).
        let burn = &self.model.burn;
        let lift_off_engines = (0..burn.cutoff_s.len()).filter(|&e| burn.burning(e, 0.0));
        let cutoff_s = lift_off_engines.map(|e| burn.cutoff_s[e]).fold(0.0, f64::max);
        scenario.duration_s = scenario.duration_s.min(cutoff_s / draw.flight[5]);
        scenario.perturbation = Perturbation {
            thrust_factor: value(Parameter::Thrust),
            mass_flow_factor: draw.flight[5],
            actuator_bandwidth_factor: value(Parameter::ActuatorBandwidth),
            drag_factor: draw.flight[0],
            gimbal_rate_limit_factor: draw.flight[1],
            misalignment_deg: draw.misalignment_deg.clone(),
            sensor_noise_factor: draw.flight[4],
            sensor_bias: (self.model.vehicle.spec.sensors.iter().zip(&draw.sensor_bias))
                .map(|(s, b)| b * FlightParameter::bias_of(s.kind).1)
                .collect(),
            smooth_actuators: false,
        };
        (coefficients, scenario)
    }

    /// Flies run i.
    pub fn fly(&self, index: usize) -> Result<Run, String> {
        let draw = self.draw(index);
        let (coefficients, scenario) = self.flight_of(&draw);
        let for_diagnosis = scenario.clone();
        let (summary, command_digest) = match self.controller {
            ControllerPlace::InProcess => flight::fly(self.model, &coefficients, &self.tables, scenario)?,
            ControllerPlace::Ipc => {
                let period_s = scenario.controller_period_us as f64 * 1e-6;
                let options = BridgeOptions::default();
                let mut bridge = Bridge::start(Where::Ipc, &self.tables_file, self.hello, &options, period_s)
                    .map_err(|e| format!("run {index}: {e:#}"))?;
                let flown = flight::fly_with(self.model, &coefficients, &mut bridge.port, scenario);
                bridge.finish();
                flown
            }
        };
        let limits = &self.model.vehicle.spec.limits;
        let exceeded = summary.exceeded(limits, self.gimbal_limit_deg);
        // The diagnosis flies in this process whatever the run's controller place: the results
        // do not depend on it.
        let diagnosis = diagnosis::diagnose(
            self.model,
            &coefficients,
            &self.tables,
            &for_diagnosis,
            &summary,
            &format!("run {index}"),
        )?;
        let (ringing_without_free_play, ringing_linear_damping_fraction) = diagnosis::Diagnosis::fields(diagnosis);
        Ok(Run {
            index,
            draw,
            summary,
            command_digest,
            exceeded,
            ringing_without_free_play,
            ringing_linear_damping_fraction,
        })
    }

    /// Flies the runs `indices` on `threads` threads (0: rayon's default), in index order.
    pub fn fly_all(&self, indices: &[usize], threads: usize, progress: &(dyn Fn() + Sync)) -> Result<Vec<Run>, String> {
        use rayon::prelude::*;
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| e.to_string())?;
        pool.install(|| {
            indices
                .par_iter()
                .map(|&i| {
                    let run = self.fly(i);
                    progress();
                    run
                })
                .collect()
        })
    }
}

impl Campaign<'_> {
    /// The campaign's identity for `campaign.json` (`shard`: `K/M`, or none for all its runs).
    pub fn identity(&self, runs: usize, shard: Option<(usize, usize)>) -> table::Identity {
        let v = self.model.vehicle;
        let l = &v.spec.limits;
        table::Identity {
            vehicle: v.file.clone(),
            tables_crc: format!("{:08x}", fc_core::frame::crc32(&self.tables)),
            seed: self.seed,
            runs,
            winds: self.winds.iter().map(|(n, _)| n.clone()).collect(),
            limits: summary::Limits {
                attitude_error_deg: l.attitude_error_deg,
                alpha_deg: l.alpha_deg,
                q_alpha_pa_rad: l.q_alpha_pa_rad,
                gimbal_deg: self.gimbal_limit_deg,
                modal_amplitude: l.modal_amplitude,
                ringing_moment_fraction: l.ringing_floor(),
                bending_moment: l.bending_moment.clone(),
            },
            shard: shard.map(|(k, m)| format!("{k}/{m}")),
        }
    }
}

/// A campaign's results: the table and the runs' envelopes.
#[derive(Debug, Clone)]
pub struct Results {
    pub table: table::Table,
    pub envelopes: envelopes::Envelopes,
}

impl Results {
    pub fn from_runs(campaign: &Campaign, runs: &[Run]) -> Self {
        Self { table: table::Table::from_runs(campaign, runs), envelopes: envelopes::Envelopes::from_runs(runs) }
    }
}

/// Writes `campaign.json`, `results.csv`, `results.parquet`, `envelopes.csv` and `summary.json`
/// into `dir` (each file whole or not at all) and returns the summary.
pub fn write(dir: &Path, identity: &table::Identity, results: &Results) -> Result<summary::Summary, String> {
    let table = &results.table;
    let mut summary = summary::summarize(table, &identity.limits);
    summary.envelopes = results.envelopes.bands();
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let files = [
        ("campaign.json", pretty(identity)?.into_bytes()),
        ("results.csv", table.to_csv()?.into_bytes()),
        ("results.parquet", table.to_parquet()?),
        ("envelopes.csv", results.envelopes.to_csv()?.into_bytes()),
        ("summary.json", pretty(&summary)?.into_bytes()),
    ];
    for (name, bytes) in files {
        let path = dir.join(name);
        write_atomically(&path, &bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    Ok(summary)
}

fn pretty<T: serde::Serialize>(value: &T) -> Result<String, String> {
    serde_json::to_string_pretty(value).map(|t| t + "\n").map_err(|e| e.to_string())
}

/// Reads a campaign directory's identity and results.
pub fn read(dir: &Path) -> Result<(table::Identity, Results), String> {
    let path = dir.join("campaign.json");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let identity = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let table = table::Table::read(&dir.join("results.csv"))?;
    Ok((identity, Results { table, envelopes: envelopes::Envelopes::read(&dir.join("envelopes.csv"))? }))
}

/// The shards' results merged into the whole campaign's (`table::merge`, `Envelopes::merge`).
pub fn merge(parts: Vec<(table::Identity, Results)>) -> Result<(table::Identity, Results), String> {
    let (tables, envelopes): (Vec<_>, Vec<_>) = parts.into_iter().map(|(id, r)| ((id, r.table), r.envelopes)).unzip();
    let (identity, table) = table::merge(tables)?;
    Ok((identity, Results { table, envelopes: envelopes::Envelopes::merge(envelopes) }))
}

/// `K/M` of `--shard`: the runs i with i mod M == K - 1.
pub fn shard_indices(runs: usize, shard: Option<(usize, usize)>) -> Vec<usize> {
    match shard {
        Some((k, m)) => (0..runs).filter(|i| i % m == k - 1).collect(),
        None => (0..runs).collect(),
    }
}

/// Parses `K/M` (1 <= K <= M).
pub fn parse_shard(text: &str) -> Result<(usize, usize), String> {
    let parsed = text.split_once('/').and_then(|(k, m)| Some((k.trim().parse().ok()?, m.trim().parse().ok()?)));
    match parsed {
        Some((k, m)) if (1..=m).contains(&k) => Ok((k, m)),
        _ => Err(format!("--shard: `{text}` is not K/M with 1 <= K <= M")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_runs() {
        let all: Vec<usize> = (1..=3).flat_map(|k| shard_indices(10, Some((k, 3)))).collect();
        let mut sorted = all.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..10).collect::<Vec<_>>());
        assert_eq!(shard_indices(10, Some((2, 3))), [1, 4, 7]);
        assert_eq!(parse_shard("2/3"), Ok((2, 3)));
        for bad in ["0/3", "4/3", "a/b", "3"] {
            assert!(parse_shard(bad).unwrap_err().contains(bad), "{bad}");
        }
    }
}
