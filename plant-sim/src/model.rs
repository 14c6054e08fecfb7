//! The vehicle's mathematical model at any flight time: mass properties, bending modes, slosh
//! pendulums, aerodynamic coefficients and the flight condition, with the corrections applied
//! and the origin of every value stated.
//!
//! `Model::new` does the work that is shared by all times (burn windows, the point-mass ascent);
//! each query then builds what that time needs. Bending modes are tracked from the start of the
//! current stage at steps of at most `TRACK_STEP_S`, so their order and sign at a time never
//! depend on which other times were asked for.

use crate::aero::{self, Coefficients, Strip};
use crate::ascent::{Ascent, FlightCondition};
use crate::beam::{AxialLoad, Beam, BeamSpec, JointSpring, LineMass, PointMass, ZoneFactor};
use crate::burn::Burn;
use crate::error::ModelError;
use crate::interp;
use crate::mass::{self, MassProperties};
use crate::modes::{self, ModeSet};
use crate::provenance::{Origin, Source};
use crate::slosh::{self, SloshInput, TankSlosh};
use crate::slosh_fem::{self, FillTable};
use crate::tank::{self, Liquid};
use crate::updating::{self, ModeMatch, Update};
use crate::vehicle::spec::{Bottom, NormalForce, SloshModel, Tank};
use crate::vehicle::{Vehicle, density_kg_m3, kinematic_viscosity_m2_s};
use rayon::prelude::*;
use serde::Serialize;

/// Largest flight-time step between two mode solutions that are matched by MAC.
pub const TRACK_STEP_S: f64 = 1.0;
/// Extra candidate modes solved for so that a mode entering from above can be tracked.
const EXTRA_MODES: usize = 4;
const DEFAULT_ELEMENTS: usize = 100;
const DEFAULT_MODAL_DAMPING: f64 = 0.005;
const DEFAULT_AERO_STATIONS: usize = 50;

/// The model of one vehicle.
#[derive(Debug, Clone)]
pub struct Model<'v> {
    pub vehicle: &'v Vehicle,
    pub burn: Burn,
    pub ascent: Ascent,
    /// An error applied to the distributed normal force (none by default): for the design's
    /// sensitivity study, the same vehicle with a different aerodynamic slope or centre of
    /// pressure.
    pub aero_error: AeroError,
    /// Each tank's slosh modes over fill, solved in its meridian (`None`: closed form).
    slosh_tables: Vec<Option<FillTable>>,
    /// The structure's zone factors and joint stiffnesses: the file's, or the vibration tests'.
    pub stiffness: Stiffness,
    /// The update to the vibration tests, when the vehicle has tests and free parameters.
    pub structural_update: Option<Result<Update, ModelError>>,
}

/// The adjustable stiffness of the structure, in the order of `structure.zones` and
/// `structure.joints`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stiffness {
    pub zone_factors: Vec<f64>,
    pub joint_stiffness_n_m_per_rad: Vec<f64>,
}

/// A change of the distributed normal force: every strip's slope times `cn_alpha_factor`, every
/// strip moved aft by `x_shift_m` (which moves the centre of pressure by the same distance).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AeroError {
    pub cn_alpha_factor: f64,
    pub x_shift_m: f64,
}

impl Default for AeroError {
    fn default() -> Self {
        Self { cn_alpha_factor: 1.0, x_shift_m: 0.0 }
    }
}

/// Aerodynamics at one time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Aero {
    pub reference_area_m2: f64,
    pub reference_diameter_m: f64,
    pub mach: f64,
    pub dynamic_pressure_pa: f64,
    pub drag_coefficient: f64,
    pub coefficients: Coefficients,
    /// Centre of pressure aft of the centre of mass, in reference diameters (negative: unstable).
    pub static_margin_cal: f64,
    /// Real root of rigid pitch divergence `sqrt(C_N_alpha q S (x_cg - x_cp) / I)` (0 if stable).
    pub divergence_rad_s: f64,
    pub strips: Vec<Strip>,
}

/// Bending modes over a set of flight times, tracked.
#[derive(Debug, Clone)]
pub struct ModeHistory {
    pub times_s: Vec<f64>,
    pub sets: Vec<ModeSet>,
    /// Modal damping per time and mode.
    pub damping: Vec<Vec<f64>>,
    /// Smallest MAC of each mode with its predecessor on the way to each time (1 at a stage start).
    pub tracking_mac: Vec<Vec<f64>>,
}

impl<'v> Model<'v> {
    pub fn new(vehicle: &'v Vehicle) -> Self {
        let burn = Burn::new(vehicle);
        // The reference ascent and each tank's slosh table (the larger part of a model's set-up)
        // are independent: solved side by side.
        let (ascent, slosh_tables) = rayon::join(
            || Ascent::fly(vehicle, &burn, vehicle.end_time_s()),
            || vehicle.spec.tanks.par_iter().map(slosh_table).collect(),
        );
        let st = &vehicle.spec.structure;
        let stiffness = Stiffness {
            zone_factors: st.zones.iter().map(|z| z.ei_factor).collect(),
            joint_stiffness_n_m_per_rad: st.joints.iter().map(|j| j.stiffness_n_m_per_rad).collect(),
        };
        let mut model = Self {
            vehicle,
            burn,
            ascent,
            aero_error: AeroError::default(),
            slosh_tables,
            stiffness,
            structural_update: None,
        };
        model.structural_update = updating::update(&model).map(|result| {
            result.map(|(stiffness, update)| {
                model.stiffness = stiffness;
                update
            })
        });
        model
    }

    /// Checks that t lies in the vehicle's life.
    pub fn check_time(&self, t_s: f64) -> Result<(), ModelError> {
        let end_s = self.vehicle.end_time_s();
        let static_vehicle = self.vehicle.spec.engines.is_empty();
        if !(t_s >= 0.0 && (static_vehicle || t_s <= end_s + 1e-9)) {
            return Err(ModelError::TimeOutOfRange { time_s: t_s, end_s });
        }
        Ok(())
    }

    /// The smallest gimbal limit of the engines that burn during [t0, t1], deg (infinite when
    /// none does): the limit a flight over that interval is checked against.
    pub fn gimbal_limit_deg(&self, t0_s: f64, t1_s: f64) -> f64 {
        let engines = self.vehicle.spec.engines.iter().enumerate();
        engines
            .filter(|(e, _)| self.burn.burns_during(*e, t0_s, t1_s))
            .map(|(_, e)| e.gimbal_limit_deg)
            .fold(f64::INFINITY, f64::min)
    }

    pub fn flight(&self, t_s: f64) -> FlightCondition {
        self.ascent.at(t_s)
    }

    pub fn mass(&self, t_s: f64) -> MassProperties {
        mass::at(self.vehicle, &self.burn, t_s)
    }

    /// Slosh analog of every attached tank without slosh frequency corrections.
    fn slosh_uncorrected(&self, t_s: f64) -> Vec<TankSlosh> {
        self.tank_states(t_s).into_iter().map(|(_, _, s)| s).collect()
    }

    /// Settled liquid and slosh analog of every attached tank.
    fn tank_states(&self, t_s: f64) -> Vec<(usize, Liquid, TankSlosh)> {
        let v = self.vehicle;
        let g = self.flight(t_s).axial_accel_m_s2;
        v.spec
            .tanks
            .iter()
            .enumerate()
            .filter(|(_, t)| v.attached(t.bottom_station_m, t_s))
            .map(|(k, t)| {
                let liquid = tank::liquid(t, density_kg_m3(t), self.burn.remaining_kg(v, k, t_s));
                let damping = v
                    .spec
                    .corrections
                    .slosh
                    .iter()
                    .filter(|c| c.tank == t.name && c.damping.is_some())
                    .find_map(|c| c.damping)
                    .or(t.slosh_damping);
                let modes = match &self.slosh_tables[k] {
                    Some(table) => table.at(liquid.depth_m),
                    None => slosh::flat_bottom_modes(t.radius_m, liquid.equivalent_depth_m, slosh_harmonics(t)),
                };
                let analog = slosh::analog(
                    &t.name,
                    &SloshInput {
                        modes: &modes,
                        density_kg_m3: density_kg_m3(t),
                        surface_station_m: liquid.surface_station_m,
                        radius_m: t.radius_m,
                        depth_m: liquid.equivalent_depth_m,
                        liquid_mass_kg: liquid.mass_kg,
                        liquid_cg_station_m: liquid.cg_station_m,
                        axial_accel_m_s2: g,
                        kinematic_viscosity_m2_s: kinematic_viscosity_m2_s(t),
                        damping,
                    },
                );
                (k, liquid, analog)
            })
            .collect()
    }

    /// Slosh analog of every attached tank, with measured frequencies applied as ratios.
    pub fn slosh(&self, t_s: f64) -> Vec<TankSlosh> {
        let mut tanks = self.slosh_uncorrected(t_s);
        for c in self.vehicle.spec.corrections.slosh.iter() {
            let (Some(f_meas), Some(tc)) = (c.measured_freq_hz, c.time_s) else {
                continue;
            };
            let at_tc = self.slosh_uncorrected(tc);
            let f_model = at_tc
                .iter()
                .find(|s| s.tank == c.tank)
                .and_then(|s| s.pendulums.get(c.harmonic - 1))
                .map(|p| p.freq_hz);
            let Some(f_model) = f_model.filter(|f| *f > 0.0) else {
                continue;
            };
            let ratio = f_meas / f_model;
            if let Some(p) =
                tanks.iter_mut().find(|s| s.tank == c.tank).and_then(|s| s.pendulums.get_mut(c.harmonic - 1))
            {
                p.freq_hz *= ratio;
                p.omega_rad_s *= ratio;
            }
        }
        tanks
    }

    /// The beam at time t: structure still attached, point masses, engines, and the
    /// non-sloshing part of each tank's liquid (the sloshing part is the pendulums).
    pub fn beam(&self, t_s: f64) -> Beam {
        self.beam_with(t_s, &self.stiffness, true)
    }

    /// The beam at time t with the given zone factors and joint stiffnesses, compressed as in
    /// flight (`in_flight`, when the vehicle file keeps the axial load) or unloaded as in a
    /// vibration test.
    pub fn beam_with(&self, t_s: f64, stiffness: &Stiffness, in_flight: bool) -> Beam {
        let v = self.vehicle;
        let st = &v.structure;
        let st_spec = &v.spec.structure;
        let mut point_masses: Vec<PointMass> = v
            .spec
            .point_masses
            .iter()
            .filter(|p| v.attached(p.station_m, t_s))
            .map(|p| PointMass { x_m: p.station_m, mass_kg: p.mass_kg, inertia_kg_m2: p.inertia_kg_m2 })
            .collect();
        for item in mass::items(v, &self.burn, t_s).iter().filter(|i| i.kind == mass::MassKind::Engine) {
            point_masses.push(PointMass {
                x_m: item.cg_station_m,
                mass_kg: item.mass_kg,
                inertia_kg_m2: item.inertia_kg_m2,
            });
        }
        let x_aft = v.aft_station_at_m(t_s);
        let mut line_masses = Vec::new();
        let tanks = self.tank_states(t_s);
        // A vehicle without engines is a bare structure: nothing compresses it.
        let flies = in_flight && st_spec.axial_load && !v.spec.engines.is_empty();
        let axial_load = flies.then(|| self.axial_load(t_s, &point_masses, &tanks));
        for (k, liquid, s) in tanks {
            if s.fixed_mass_kg <= 0.0 {
                continue;
            }
            // A uniform line mass centred on the fixed mass, as long as the liquid column allows:
            // it keeps the fixed mass and its centre exactly.
            let bottom = v.spec.tanks[k].bottom_station_m;
            let half = (s.fixed_mass_station_m - liquid.surface_station_m).min(bottom - s.fixed_mass_station_m);
            if half > 1e-6 {
                let (x0, x1) = (s.fixed_mass_station_m - half, (s.fixed_mass_station_m + half).min(x_aft));
                line_masses.push(LineMass { x0_m: x0, x1_m: x1, kg_per_m: s.fixed_mass_kg / (x1 - x0) });
            } else {
                point_masses.push(PointMass {
                    x_m: s.fixed_mass_station_m,
                    mass_kg: s.fixed_mass_kg,
                    inertia_kg_m2: 0.0,
                });
            }
        }
        Beam::assemble(&BeamSpec {
            x_fore_m: v.fore_station_m(),
            x_aft_m: x_aft,
            elements: v.spec.structure.elements.unwrap_or(DEFAULT_ELEMENTS),
            stations_m: st.column("x_m"),
            mass_per_length_kg_m: st.column("mass_per_length_kg_m"),
            ei_n_m2: st.column("ei_n_m2"),
            ga_n: v.spec.structure.shear.then(|| st.column("ga_n")),
            point_masses,
            line_masses,
            mass_matrix: v.spec.structure.mass_matrix,
            zones: st_spec
                .zones
                .iter()
                .zip(&stiffness.zone_factors)
                .map(|(z, &factor)| ZoneFactor { x0_m: z.x_from_m, x1_m: z.x_to_m, factor })
                .collect(),
            joints: st_spec
                .joints
                .iter()
                .zip(&stiffness.joint_stiffness_n_m_per_rad)
                .map(|(j, &k)| JointSpring { x_m: j.station_m, stiffness_n_m_per_rad: k })
                .collect(),
            axial_load,
        })
    }

    /// The loads that compress the beam at t: the rigid masses where they sit, each tank's
    /// liquid on its bottom (the liquid's weight under acceleration bears on the aft dome, not
    /// on the walls), the drag on the forebody where the cross-section grows (pressure drag).
    fn axial_load(&self, t_s: f64, point_masses: &[PointMass], tanks: &[(usize, Liquid, TankSlosh)]) -> AxialLoad {
        let v = self.vehicle;
        let flight = self.flight(t_s);
        let mut masses: Vec<(f64, f64)> = point_masses.iter().map(|p| (p.x_m, p.mass_kg)).collect();
        masses.extend(tanks.iter().map(|(k, liquid, _)| (v.spec.tanks[*k].bottom_station_m, liquid.mass_kg)));
        let mut drag = Vec::new();
        if let Some(body) = &v.body {
            let strips = self.strips(t_s, flight.mach);
            let area = |x: f64| body.radius_m(x).powi(2);
            let growth: Vec<(f64, f64)> =
                strips.iter().map(|s| (s.x_center_m, (area(s.x_aft_m) - area(s.x_fore_m)).max(0.0))).collect();
            let total: f64 = growth.iter().map(|(_, g)| g).sum();
            if total > 0.0 {
                drag = growth.into_iter().map(|(x, g)| (x, flight.drag_n * g / total)).collect();
            }
        }
        AxialLoad { accel_m_s2: flight.axial_accel_m_s2, masses, drag }
    }

    /// Flight time at which the stage flying at t started (0 or the last separation before t).
    fn stage_start_s(&self, t_s: f64) -> f64 {
        self.vehicle.spec.stages.iter().filter_map(|s| s.separation_time_s).filter(|&ts| ts <= t_s).fold(0.0, f64::max)
    }

    /// The first `count` flexible modes at each of `times_s` (any order), tracked.
    pub fn modes(&self, times_s: &[f64], count: usize) -> Result<ModeHistory, ModelError> {
        if let Some(Err(e)) = &self.structural_update {
            return Err(e.clone());
        }
        let corrections = &self.vehicle.spec.corrections.bending;
        let mut wanted: Vec<f64> = times_s.iter().copied().chain(corrections.iter().map(|c| c.time_s)).collect();
        for &t in &wanted {
            self.check_time(t)?;
        }
        wanted.sort_by(f64::total_cmp);
        wanted.dedup();
        // Walk each stage from its start through the wanted times at steps <= TRACK_STEP_S. The
        // eigen-solves along the walk are independent (tracking only pairs their modes), so they
        // are planned, solved in parallel, and tracked in order after: the same result on any
        // number of threads.
        let mut walks: Vec<(f64, bool, Vec<f64>)> = Vec::new();
        for (i, &t) in wanted.iter().enumerate() {
            let start = self.stage_start_s(t);
            let (mut t_now, mut times) = match i.checked_sub(1).map(|p| wanted[p]) {
                Some(tp) if self.stage_start_s(tp) == start => (tp, Vec::new()),
                _ => (start, vec![start]),
            };
            let restarts = !times.is_empty();
            while t_now < t {
                t_now = (t_now + TRACK_STEP_S).min(t);
                times.push(t_now);
            }
            walks.push((t, restarts, times));
        }
        let planned: Vec<f64> = walks.iter().flat_map(|(_, _, times)| times.iter().copied()).collect();
        let mut solutions = planned.par_iter().map(|&t| self.solve_at(t, count)).collect::<Vec<_>>().into_iter();
        // `worst` is the smallest step-to-step MAC since the previous wanted time.
        let mut solved: Vec<(f64, ModeSet, Vec<f64>)> = Vec::new();
        let mut walk: Option<ModeSet> = None;
        for (t, restarts, times) in walks {
            let mut steps = solutions.by_ref().take(times.len()).collect::<Result<Vec<_>, _>>()?.into_iter();
            let mut set = match (walk.take(), restarts) {
                (Some(set), false) => set,
                _ => {
                    let Some(mut set) = steps.next() else { unreachable!("a restart solves at its start") };
                    set.modes.truncate(count);
                    set
                }
            };
            let mut worst: Vec<f64> = vec![1.0; set.modes.len()];
            for next in steps {
                let (next, macs) = modes::track(&set, next, count);
                worst.iter_mut().zip(&macs).for_each(|(w, m)| *w = w.min(*m));
                set = next;
            }
            solved.push((t, set.clone(), worst));
            walk = Some(set);
        }
        let base_damping = self.vehicle.spec.structure.modal_damping.unwrap_or(DEFAULT_MODAL_DAMPING);
        let mut out =
            ModeHistory { times_s: Vec::new(), sets: Vec::new(), damping: Vec::new(), tracking_mac: Vec::new() };
        for &t in times_s {
            let Some((_, set, macs)) = solved.iter().find(|(ts, _, _)| *ts == t) else {
                continue;
            };
            let mut set = set.clone();
            let stage = self.stage_start_s(t);
            let mut damping = Vec::with_capacity(set.modes.len());
            for (k, mode) in set.modes.iter_mut().enumerate() {
                let in_stage =
                    || corrections.iter().filter(|c| c.mode == k + 1 && self.stage_start_s(c.time_s) == stage);
                // A measured frequency becomes a ratio to the model's frequency at that time.
                let ratios = in_stage().filter_map(|c| {
                    let (_, at, _) = solved.iter().find(|(ts, _, _)| *ts == c.time_s)?;
                    Some((c.time_s, c.measured_freq_hz? / at.modes.get(k)?.freq_hz()))
                });
                mode.omega_rad_s *= interpolate_in_time(ratios.collect(), t).unwrap_or(1.0);
                let dampings = in_stage().filter_map(|c| Some((c.time_s, c.damping?)));
                // A vibration test's measured damping, on the model mode it was paired with.
                let tested =
                    self.tested_modes().filter(|m| m.model_mode == k + 1 && self.stage_start_s(m.test_time_s) == stage);
                let dampings = dampings.chain(tested.filter_map(|m| Some((m.test_time_s, m.damping?))));
                damping.push(interpolate_in_time(dampings.collect(), t).unwrap_or(base_damping));
            }
            out.times_s.push(t);
            out.sets.push(set);
            out.damping.push(damping);
            out.tracking_mac.push(macs.clone());
        }
        Ok(out)
    }

    /// The measured modes of the vibration tests, paired with model modes (none without an
    /// update).
    fn tested_modes(&self) -> impl Iterator<Item = &ModeMatch> {
        self.structural_update.iter().flatten().flat_map(|u| u.modes.iter())
    }

    fn solve_at(&self, t_s: f64, count: usize) -> Result<ModeSet, ModelError> {
        let beam = self.beam(t_s);
        let available = beam.k.n - 2;
        modes::solve(beam, (count + EXTRA_MODES).min(available).max(count), t_s)
    }

    /// The strips of the distributed aerodynamic load at t and Mach number `mach`.
    pub fn strips(&self, t_s: f64, mach: f64) -> Vec<Strip> {
        let v = self.vehicle;
        let Some(body) = v.body.as_ref() else {
            return Vec::new();
        };
        let count = v.spec.aero.stations.unwrap_or(DEFAULT_AERO_STATIONS);
        let x_aft = v.aft_station_at_m(t_s);
        let mut strips = match &v.cn_table {
            Some(t) => aero::table_strips(t, mach, x_aft, count),
            None => aero::slender_body_strips(body, x_aft, count, v.reference_area_m2()),
        };
        let e = self.aero_error;
        if e != AeroError::default() {
            for s in &mut strips {
                s.cn_alpha_dx *= e.cn_alpha_factor;
                s.x_fore_m += e.x_shift_m;
                s.x_aft_m += e.x_shift_m;
                s.x_center_m += e.x_shift_m;
            }
        }
        strips
    }

    /// Aerodynamics at t about the current centre of mass.
    pub fn aero(&self, t_s: f64) -> Option<Aero> {
        let v = self.vehicle;
        v.body.as_ref()?;
        let flight = self.flight(t_s);
        let mass = self.mass(t_s);
        let s_ref = v.reference_area_m2();
        let d = v.reference_diameter_m();
        let strips = self.strips(t_s, flight.mach);
        let coefficients = aero::coefficients(&strips, mass.cg_station_m, d);
        let arm = mass.cg_station_m - coefficients.x_cp_m;
        let k = coefficients.cn_alpha_per_rad * flight.dynamic_pressure_pa * s_ref * arm / mass.pitch_inertia_kg_m2;
        Some(Aero {
            reference_area_m2: s_ref,
            reference_diameter_m: d,
            mach: flight.mach,
            dynamic_pressure_pa: flight.dynamic_pressure_pa,
            drag_coefficient: aero::drag_coefficient(v.cd_table.as_ref(), flight.mach),
            coefficients,
            static_margin_cal: -arm / d,
            divergence_rad_s: k.max(0.0).sqrt(),
            strips,
        })
    }

    /// Where the model's values come from.
    pub fn sources(&self) -> Vec<Source> {
        let v = self.vehicle;
        let s = &v.spec;
        let mut out = vec![Source::new("structure (m', EI)", Origin::Data, v.structure.file.clone())];
        match s.structure.elements {
            Some(n) => out.push(Source::new("beam mesh", Origin::Data, format!("{n} elements"))),
            None => out.push(Source::new("beam mesh", Origin::Default, format!("{DEFAULT_ELEMENTS} elements"))),
        }
        match s.structure.modal_damping {
            Some(z) => out.push(Source::new("modal damping", Origin::Data, format!("{z}"))),
            None => out.push(Source::new(
                "modal damping",
                Origin::Default,
                format!("{DEFAULT_MODAL_DAMPING} for every mode (typical launch-vehicle structure)"),
            )),
        }
        match &self.structural_update {
            Some(Ok(u)) => {
                let names: Vec<&str> = u.parameters.iter().map(|p| p.name.as_str()).collect();
                out.push(Source::new(
                    "bending stiffness",
                    Origin::Correction,
                    format!(
                        "{} updated to {} measured modes (rms frequency error {:.2} % -> {:.2} %)",
                        names.join(", "),
                        u.modes.len(),
                        u.rms_freq_error_before_pct,
                        u.rms_freq_error_after_pct
                    ),
                ));
            }
            Some(Err(e)) => {
                out.push(Source::new("bending stiffness", Origin::Correction, format!("update failed: {e}")))
            }
            None => {}
        }
        for c in &s.corrections.bending {
            let what = match (c.measured_freq_hz, c.damping) {
                (Some(f), Some(z)) => format!("measured {f} Hz, damping {z}"),
                (Some(f), None) => {
                    format!("measured {f} Hz scales the modal stiffness (one ratio: no structural update)")
                }
                (None, Some(z)) => format!("damping {z}"),
                (None, None) => "no value".into(),
            };
            out.push(Source::new(
                format!("bending mode {} at {} s", c.mode, c.time_s),
                Origin::Correction,
                format!("{what} {}", c.note).trim().to_owned(),
            ));
        }
        if v.body.is_some() {
            match &v.cn_table {
                Some(_) if v.spec.aero.normal_force == NormalForce::LinearTheory => out.push(Source::new(
                    "normal-force distribution c_n(x)",
                    Origin::Default,
                    "slender-body theory to Mach 1, linearized supersonic theory above (Tsien 1938)",
                )),
                Some(t) => out.push(Source::new("normal-force distribution c_n(x)", Origin::Data, t.file.clone())),
                None => out.push(Source::new(
                    "normal-force distribution c_n(x)",
                    Origin::Default,
                    "slender-body theory, Mach independent",
                )),
            }
            match &v.cd_table {
                Some(t) => out.push(Source::new("drag coefficient", Origin::Data, t.file.clone())),
                None => {
                    out.push(Source::new("drag coefficient", Origin::Default, "generic launch-vehicle C_D(Mach) curve"))
                }
            }
        }
        for t in &s.tanks {
            let origin = |given: bool| if given { Origin::Data } else { Origin::Default };
            out.push(Source::new(
                format!("{} density", t.name),
                origin(t.density_kg_m3.is_some()),
                format!("{} kg/m^3", density_kg_m3(t)),
            ));
            let damping = s.corrections.slosh.iter().find(|c| c.tank == t.name && c.damping.is_some());
            match (damping, t.slosh_damping) {
                (Some(c), _) => out.push(Source::new(
                    format!("{} slosh damping", t.name),
                    Origin::Correction,
                    format!("{} {}", c.damping.unwrap_or_default(), c.note).trim().to_owned(),
                )),
                (None, Some(z)) => {
                    out.push(Source::new(format!("{} slosh damping", t.name), Origin::Data, format!("{z}")))
                }
                (None, None) => out.push(Source::new(
                    format!("{} slosh damping", t.name),
                    Origin::Default,
                    format!("Mikishev-Dorozhkin correlation, nu = {:e} m^2/s", kinematic_viscosity_m2_s(t)),
                )),
            }
            let pendulums = match (t.bottom, t.slosh_model) {
                (Bottom::Flat, _) => "pendulum analog of the flat-bottom cylinder, closed form (NASA SP-106)",
                (Bottom::Dome, SloshModel::Meridian) => {
                    "pendulum analog from the linear sloshing modes of the domed tank, finite elements over fill"
                }
                (Bottom::Dome, SloshModel::EquivalentColumn) => {
                    "pendulum analog of the flat-bottom column of the same volume (NASA SP-106)"
                }
            };
            out.push(Source::new(format!("{} slosh pendulums", t.name), Origin::Default, pendulums));
            for c in s.corrections.slosh.iter().filter(|c| c.tank == t.name && c.measured_freq_hz.is_some()) {
                out.push(Source::new(
                    format!("{} slosh harmonic {} frequency", t.name, c.harmonic),
                    Origin::Correction,
                    format!(
                        "measured {} Hz at {} s scales the analog's frequency {}",
                        c.measured_freq_hz.unwrap_or_default(),
                        c.time_s.unwrap_or_default(),
                        c.note
                    )
                    .trim()
                    .to_owned(),
                ));
            }
        }
        for c in &s.corrections.table {
            out.push(Source::new(
                format!("{} line {} `{}`", c.file, c.line, c.column),
                Origin::Correction,
                format!("{} {}", c.value, c.note).trim().to_owned(),
            ));
        }
        if !s.engines.is_empty() {
            out.push(Source::new(
                "flight condition",
                Origin::Default,
                "point-mass ascent along the flight program (US 1976 atmosphere)",
            ));
        }
        out
    }
}

/// Harmonics kept per plane (default 1).
fn slosh_harmonics(tank: &Tank) -> usize {
    tank.slosh_harmonics.unwrap_or(1)
}

/// The fill table of a domed tank whose slosh is solved in its meridian.
fn slosh_table(t: &Tank) -> Option<FillTable> {
    (t.bottom == Bottom::Dome && t.slosh_model == SloshModel::Meridian).then(|| {
        FillTable::new(
            &|y| tank::wall_radius_m(t, y),
            tank::length_m(t),
            t.radius_m,
            &tank::wall_breaks_m(t),
            slosh_harmonics(t),
            slosh_fem::MESH,
        )
    })
}

/// Linear interpolation in time of (time, value) points, constant outside; `None` if empty.
fn interpolate_in_time(mut points: Vec<(f64, f64)>, t_s: f64) -> Option<f64> {
    if points.is_empty() {
        return None;
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (ts, vs): (Vec<f64>, Vec<f64>) = points.into_iter().unzip();
    Some(interp::linear(&ts, &vs, t_s))
}
