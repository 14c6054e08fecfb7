//! The vehicle description as written in the TOML file (see `docs/vehicle-format.md`).
//!
//! These structs mirror the file one to one: every field name carries its unit, every table
//! refuses unknown fields (typo protection), and optional fields hold `Option` so that the
//! model can say when it falls back to a default theory. Values are checked in `validate`.

use serde::Deserialize;

/// The whole vehicle file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    #[serde(default)]
    pub vehicle: VehicleInfo,
    /// Outer mould line from the nose aft. Absent for a bare structure.
    #[serde(default)]
    pub sections: Vec<Section>,
    pub structure: StructureSpec,
    #[serde(default)]
    pub stages: Vec<Stage>,
    #[serde(default)]
    pub point_masses: Vec<PointMass>,
    #[serde(default)]
    pub tanks: Vec<Tank>,
    #[serde(default)]
    pub engines: Vec<Engine>,
    #[serde(default)]
    pub aero: AeroSpec,
    #[serde(default)]
    pub sensors: Vec<Sensor>,
    pub flight_program: Option<FlightProgram>,
    #[serde(default)]
    pub design: Design,
    #[serde(default)]
    pub limits: FlightLimits,
    /// The uncertain parameters and their distributions (`dispersion`).
    #[serde(default)]
    pub dispersions: crate::dispersion::Dispersions,
    #[serde(default)]
    pub corrections: Corrections,
    #[serde(default)]
    pub vibration_tests: Vec<VibrationTest>,
}

/// What a closed-loop flight must stay within (a verification flight fails otherwise). Each limit
/// is checked only when given; the gimbal limits are the engines'.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlightLimits {
    /// Largest angle between the body attitude and the attitude program, deg.
    pub attitude_error_deg: Option<f64>,
    /// Largest total angle of attack while the dynamic pressure exceeds 1 kPa, deg.
    pub alpha_deg: Option<f64>,
    /// Largest product of dynamic pressure and total angle of attack, Pa rad.
    pub q_alpha_pa_rad: Option<f64>,
    /// Largest bending coordinate of any mode (the modes' own normalization, as `gen modes`).
    pub modal_amplitude: Option<f64>,
    /// Stations where a flight sums the bending moment (`loads`), each with its allowable when
    /// there is one.
    #[serde(default)]
    pub bending_moment: Vec<BendingMomentLimit>,
    /// The share of a station's allowable bending moment from which a ringing mode fails a
    /// flight (`crate::ringing`); `None` is [`DEFAULT_RINGING_MOMENT_FRACTION`].
    pub ringing_moment_fraction: Option<f64>,
}

/// A ringing mode whose oscillation carries less than this share of every allowable is reported,
/// not failed: an oscillation under 1 % of an allowable is below what a loads analysis resolves,
/// and the random decrement calls such barely moving modes ringing too (docs/models.md,
/// "Ringing modes").
pub const DEFAULT_RINGING_MOMENT_FRACTION: f64 = 0.01;

impl FlightLimits {
    /// The ringing floor in force (the file's, or the default).
    pub fn ringing_floor(&self) -> f64 {
        self.ringing_moment_fraction.unwrap_or(DEFAULT_RINGING_MOMENT_FRACTION)
    }
}

/// A station whose bending moment a flight reports, and the moment it must stay below.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct BendingMomentLimit {
    pub station_m: f64,
    /// Largest bending moment (both planes combined), N m.
    pub limit_n_m: Option<f64>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleInfo {
    #[serde(default)]
    pub name: String,
    /// Reference diameter for aerodynamic coefficients; default: the largest section diameter.
    pub reference_diameter_m: Option<f64>,
}

/// One body section of the outer mould line.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum Section {
    /// Pointed cone from diameter 0 to `diameter_m`.
    Cone {
        length_m: f64,
        diameter_m: f64,
    },
    Cylinder {
        length_m: f64,
        diameter_m: f64,
    },
    /// Linear change from `fore_diameter_m` to `aft_diameter_m` (flare or boat-tail).
    Frustum {
        length_m: f64,
        fore_diameter_m: f64,
        aft_diameter_m: f64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MassMatrix {
    /// Hermite-consistent element mass matrix.
    #[default]
    Consistent,
    /// HRZ diagonal lumping of the consistent matrix (keeps element mass and rotary terms).
    Lumped,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StructureSpec {
    /// CSV with `x_m, mass_per_length_kg_m, ei_n_m2` and optional `ga_n` (shear stiffness kappa*G*A).
    pub table: String,
    /// Number of beam finite elements over the body (default 100).
    pub elements: Option<usize>,
    #[serde(default)]
    pub mass_matrix: MassMatrix,
    /// Timoshenko shear flexibility from the `ga_n` column.
    #[serde(default)]
    pub shear: bool,
    /// Modal damping ratio of every bending mode unless corrected (default 0.005).
    pub modal_damping: Option<f64>,
    /// The geometric stiffness of the axial compression in flight (default true).
    #[serde(default = "yes")]
    pub axial_load: bool,
    /// Stretches of the body whose bending stiffness a vibration test may scale.
    #[serde(default)]
    pub zones: Vec<StiffnessZone>,
    /// Rotational springs in the beam (bolted joints, interstages).
    #[serde(default)]
    pub joints: Vec<Joint>,
}

/// A stretch `[x_from_m, x_to_m]` whose EI is the table's times `ei_factor`; `update` (default
/// true) lets a vibration test change the factor.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StiffnessZone {
    pub name: String,
    pub x_from_m: f64,
    pub x_to_m: f64,
    #[serde(default = "one")]
    pub ei_factor: f64,
    #[serde(default = "yes")]
    pub update: bool,
}

/// A rotational spring at `station_m` in series with the beam: its stiffness is the estimate a
/// vibration test may update (`update`, default true).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Joint {
    pub name: String,
    pub station_m: f64,
    pub stiffness_n_m_per_rad: f64,
    #[serde(default = "yes")]
    pub update: bool,
}

fn yes() -> bool {
    true
}

/// A ground vibration test of the vehicle as it is at flight time `time_s` (its mass state),
/// free-free: the measured modes, and where shapes were measured, the stations.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VibrationTest {
    pub time_s: f64,
    #[serde(default)]
    pub shape_stations_m: Vec<f64>,
    pub modes: Vec<MeasuredMode>,
    #[serde(default)]
    pub note: String,
}

/// One measured mode: frequency, and optionally damping and the lateral deflection at the
/// test's `shape_stations_m` (any scale and sign).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasuredMode {
    pub freq_hz: f64,
    pub damping: Option<f64>,
    #[serde(default)]
    pub shape: Vec<f64>,
}

/// A stage: everything aft of `separation_station_m` leaves the vehicle at `separation_time_s`.
/// Stages are listed first stage first; the last stage has neither field.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stage {
    pub name: String,
    pub separation_station_m: Option<f64>,
    pub separation_time_s: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointMass {
    pub name: String,
    pub station_m: f64,
    pub mass_kg: f64,
    /// Pitch/yaw moment of inertia about the mass's own centre (default 0).
    #[serde(default)]
    pub inertia_kg_m2: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Bottom {
    #[default]
    Flat,
    /// Ellipsoidal domes of height `dome_height_m` at both ends.
    Dome,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Propellant {
    Lox,
    Rp1,
    Lh2,
    Water,
    /// Give `density_kg_m3` and `kinematic_viscosity_m2_s`.
    Custom,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tank {
    pub name: String,
    pub propellant: Propellant,
    pub density_kg_m3: Option<f64>,
    pub kinematic_viscosity_m2_s: Option<f64>,
    pub radius_m: f64,
    /// Station of the lowest (aftmost) point of the tank: the flat bottom, or the dome apex.
    pub bottom_station_m: f64,
    /// Length of the cylindrical barrel.
    pub cylinder_length_m: f64,
    #[serde(default)]
    pub bottom: Bottom,
    #[serde(default)]
    pub dome_height_m: f64,
    /// Propellant loaded at lift-off.
    pub initial_mass_kg: f64,
    /// Engines that drain the tank, and the share of their mass flow it supplies.
    #[serde(default)]
    pub engines: Vec<String>,
    #[serde(default = "one")]
    pub flow_fraction: f64,
    /// Number of slosh harmonics kept per plane (default 1).
    pub slosh_harmonics: Option<usize>,
    /// Slosh damping ratio; default from the Mikishev-Dorozhkin correlation.
    pub slosh_damping: Option<f64>,
    /// How a domed tank's slosh modes are found (a flat tank's are exact in closed form).
    #[serde(default)]
    pub slosh_model: SloshModel,
}

/// The slosh model of a domed tank.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SloshModel {
    /// Numerical solution in the tank's real meridian, tabulated over fill.
    #[default]
    Meridian,
    /// The flat-bottom cylinder of the same liquid volume (the older approximation).
    EquivalentColumn,
}

fn one() -> f64 {
    1.0
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Engine {
    pub name: String,
    pub gimbal_station_m: f64,
    /// CSV `time_s, thrust_vac_n, mass_flow_kg_s` (time from ignition). Or the three constants below.
    pub thrust_table: Option<String>,
    pub thrust_vac_n: Option<f64>,
    pub mass_flow_kg_s: Option<f64>,
    pub burn_time_s: Option<f64>,
    /// Nozzle exit area: thrust = vacuum thrust - ambient pressure * exit area.
    #[serde(default)]
    pub exit_area_m2: f64,
    #[serde(default)]
    pub ignition_time_s: f64,
    pub mass_kg: f64,
    /// Engine centre of mass aft of the gimbal point.
    #[serde(default)]
    pub cg_aft_of_gimbal_m: f64,
    /// Moment of inertia of the engine about the gimbal point.
    #[serde(default)]
    pub inertia_about_gimbal_kg_m2: f64,
    pub gimbal_limit_deg: f64,
    pub gimbal_rate_limit_deg_s: f64,
    pub actuator_bandwidth_hz: f64,
    pub actuator_damping: f64,
    #[serde(default)]
    pub misalignment_deg: f64,
    /// Stiffness of the actuator and its backup structure between the servo's rod and the
    /// nozzle, about the gimbal; absent: rigid (the nozzle is the rod).
    pub actuator_stiffness_n_m_per_rad: Option<f64>,
    /// Damping ratio of the nozzle on that spring (default 0.05).
    pub actuator_load_damping: Option<f64>,
    /// Free play between rod and nozzle, total width (default 0).
    #[serde(default)]
    pub backlash_deg: f64,
    /// Coulomb friction torque of the gimbal bearing (default 0).
    #[serde(default)]
    pub friction_n_m: f64,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeroSpec {
    /// CSV of dC_N/dalpha per unit length (1/rad/m, on the reference area): `x_m` then one
    /// column per Mach number named `mach_<M>`, e.g. `mach_0.8`. Default: slender-body theory.
    pub cn_table: Option<String>,
    /// Theory for c_n(x, M) when no `cn_table` is given (default slender-body theory).
    #[serde(default)]
    pub normal_force: NormalForce,
    /// CSV `mach, cd`. Default: a generic launch-vehicle drag curve.
    pub cd_table: Option<String>,
    /// Number of aerodynamic stations for the distributed load (default 50).
    pub stations: Option<usize>,
    /// Local loads from vortices shed at junctions (cone-cylinder, diameter changes).
    #[serde(default)]
    pub vortex_loads: Vec<VortexLoad>,
}

/// Where the normal-force distribution comes from when no table is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NormalForce {
    /// `c_n = (2/S) dA/dx` at every Mach number (`aero`).
    #[default]
    SlenderBody,
    /// Slender-body theory to Mach 1, linearized supersonic theory above (`aero_supersonic`).
    LinearTheory,
}

/// A lateral force `coefficient q S_ref sin(2 pi f t + phase)` at `station_m`, shed at
/// `f = strouhal V / D` (D the body's diameter there) while the Mach number lies in
/// `[mach_from, mach_to]`; the yaw plane's lags the pitch plane's by a quarter period.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VortexLoad {
    pub name: String,
    pub station_m: f64,
    /// Amplitude of the force coefficient on the reference area.
    pub coefficient: f64,
    /// Shedding Strouhal number on the local diameter (default 0.2).
    pub strouhal: Option<f64>,
    #[serde(default)]
    pub mach_from: f64,
    pub mach_to: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    /// Inertial attitude (rad).
    Ins,
    /// Rate gyro (rad/s).
    RateGyro,
    /// Lateral accelerometer (m/s^2).
    Accelerometer,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sensor {
    pub name: String,
    pub kind: SensorKind,
    pub station_m: f64,
    /// White-noise standard deviation in the sensor's unit (rad, rad/s or m/s^2).
    #[serde(default)]
    pub noise_std: f64,
    #[serde(default)]
    pub bias: f64,
    #[serde(default = "one")]
    pub scale_factor: f64,
    /// Quantization step in the sensor's unit (0: none).
    #[serde(default)]
    pub quantization: f64,
    /// The sensor's own first-order low-pass, run at its sample rate (an INS has none).
    pub bandwidth_hz: f64,
    /// Analog second-order Butterworth low-pass before the sampler (default: none).
    pub anti_alias_hz: Option<f64>,
    pub sample_rate_hz: f64,
    #[serde(default)]
    pub delay_s: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlightProgram {
    #[serde(default)]
    pub launch_latitude_deg: f64,
    #[serde(default)]
    pub launch_longitude_deg: f64,
    #[serde(default = "ninety")]
    pub launch_azimuth_deg: f64,
    #[serde(default)]
    pub launch_altitude_m: f64,
    /// Vertical rise, then a linear pitch-over by `pitch_kick_deg` over `kick_duration_s`, then
    /// a zero-angle-of-attack gravity turn. Or a tabulated program (`pitch_table`).
    pub vertical_rise_s: Option<f64>,
    pub pitch_kick_deg: Option<f64>,
    pub kick_duration_s: Option<f64>,
    /// CSV `time_s, pitch_deg` (pitch from the local horizontal; 90 is vertical).
    pub pitch_table: Option<String>,
}

fn ninety() -> f64 {
    90.0
}

/// Design schedule and margin targets.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Design {
    /// Schedule flight times; default 31 evenly spaced points over the first-stage burn.
    pub schedule_times_s: Option<Vec<f64>>,
    #[serde(default = "default_rate")]
    pub controller_rate_hz: f64,
    #[serde(default = "default_gm")]
    pub rigid_gain_margin_db: f64,
    #[serde(default = "default_pm")]
    pub rigid_phase_margin_deg: f64,
    #[serde(default = "default_gm")]
    pub flex_attenuation_db: f64,
    #[serde(default = "default_pm")]
    pub flex_phase_margin_deg: f64,
    /// Bending modes per plane in the plant (default 4).
    #[serde(default = "default_modes")]
    pub bending_modes: usize,
    /// The targets under dispersions (`[dispersions]`): rigid 3 dB / 20 deg, flexible modes
    /// gain-stabilized 3 dB below 0 dB or phase-stabilized with 20 deg (launch-vehicle practice).
    #[serde(default = "default_dispersed_gm")]
    pub dispersed_rigid_gain_margin_db: f64,
    #[serde(default = "default_dispersed_pm")]
    pub dispersed_rigid_phase_margin_deg: f64,
    #[serde(default = "default_dispersed_gm")]
    pub dispersed_flex_attenuation_db: f64,
    #[serde(default = "default_dispersed_pm")]
    pub dispersed_flex_phase_margin_deg: f64,
    /// Bending modes the filters notch (default 1): the first over its frequency range across the
    /// schedule interval, each further one over that range widened by the bending-frequency
    /// dispersion, so that it stays gain-stabilized in every dispersed vehicle.
    #[serde(default = "default_notched")]
    pub notched_bending_modes: usize,
    /// Least damping ratio of the slosh pendulums in the LQG estimator's model (default 0.03; 0
    /// keeps the tanks' own): a lightly damped copy of a pendulum in the controller makes its
    /// phase swing across the pendulum's dispersed frequency band (docs/design.md).
    #[serde(default = "default_slosh_estimate_damping")]
    pub slosh_estimate_damping: f64,
    /// Whether the controller's rate measurement blends two rate gyros whose slopes of bending
    /// mode 1 have opposite signs, in the proportion that cancels the mode (default true; with
    /// one gyro, or none such pair, the first gyro alone).
    #[serde(default = "default_blend_gyros")]
    pub blend_gyros: bool,
}

fn default_blend_gyros() -> bool {
    true
}

fn default_slosh_estimate_damping() -> f64 {
    0.03
}

fn default_notched() -> usize {
    1
}

fn default_dispersed_gm() -> f64 {
    3.0
}
fn default_dispersed_pm() -> f64 {
    20.0
}

fn default_rate() -> f64 {
    100.0
}
fn default_gm() -> f64 {
    6.0
}
fn default_pm() -> f64 {
    30.0
}
fn default_modes() -> usize {
    4
}

impl Default for Design {
    fn default() -> Self {
        Self {
            schedule_times_s: None,
            controller_rate_hz: default_rate(),
            rigid_gain_margin_db: default_gm(),
            rigid_phase_margin_deg: default_pm(),
            flex_attenuation_db: default_gm(),
            flex_phase_margin_deg: default_pm(),
            bending_modes: default_modes(),
            dispersed_rigid_gain_margin_db: default_dispersed_gm(),
            dispersed_rigid_phase_margin_deg: default_dispersed_pm(),
            dispersed_flex_attenuation_db: default_dispersed_gm(),
            dispersed_flex_phase_margin_deg: default_dispersed_pm(),
            notched_bending_modes: default_notched(),
            slosh_estimate_damping: default_slosh_estimate_damping(),
            blend_gyros: default_blend_gyros(),
        }
    }
}

/// Measured data that overrides model values.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Corrections {
    #[serde(default)]
    pub bending: Vec<BendingCorrection>,
    #[serde(default)]
    pub slosh: Vec<SloshCorrection>,
    #[serde(default)]
    pub table: Vec<TableCorrection>,
}

/// Measured frequency (scales that mode's modal stiffness) and/or damping of bending mode `mode`
/// (1 = first flexible mode). Ratios at several times are interpolated in time.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BendingCorrection {
    pub mode: usize,
    pub time_s: f64,
    pub measured_freq_hz: Option<f64>,
    pub damping: Option<f64>,
    #[serde(default)]
    pub note: String,
}

/// Measured slosh frequency (at a flight time) and/or damping of a tank's harmonic.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SloshCorrection {
    pub tank: String,
    #[serde(default = "first")]
    pub harmonic: usize,
    pub time_s: Option<f64>,
    pub measured_freq_hz: Option<f64>,
    pub damping: Option<f64>,
    #[serde(default)]
    pub note: String,
}

fn first() -> usize {
    1
}

/// Replaces one value of a CSV table: the file as named in the vehicle file, the CSV line
/// (header is line 1) and the column.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableCorrection {
    pub file: String,
    pub line: usize,
    pub column: String,
    pub value: f64,
    #[serde(default)]
    pub note: String,
}
