//! Checks on a parsed vehicle: values in range, stations ordered, parts inside the body,
//! references resolved. The first violation is the error; plausibility findings are warnings.

use super::spec::{Bottom, Propellant, Section, SensorKind};
use super::{Vehicle, field_at};
use crate::error::InputError;
use crate::table::Table;
use crate::tank;

/// Young's modulus of aluminium-lithium tank walls and the wall thickness range that make a
/// plausible monocoque EI for a given radius: `EI = E pi R^3 t`.
const E_WALL_PA: f64 = 70e9;
const WALL_MIN_M: f64 = 0.5e-3;
const WALL_MAX_M: f64 = 50e-3;

struct Check<'a> {
    file: &'a str,
    text: &'a str,
}

impl Check<'_> {
    fn err(&self, path: &str, reason: impl Into<String>) -> InputError {
        InputError::new(self.file, field_at(self.text, path), reason)
    }

    fn positive(&self, path: &str, v: f64) -> Result<(), InputError> {
        if v > 0.0 { Ok(()) } else { Err(self.err(path, format!("{v} must be positive"))) }
    }

    fn non_negative(&self, path: &str, v: f64) -> Result<(), InputError> {
        if v >= 0.0 { Ok(()) } else { Err(self.err(path, format!("{v} must not be negative"))) }
    }

    fn fraction(&self, path: &str, v: f64) -> Result<(), InputError> {
        if (0.0..1.0).contains(&v) { Ok(()) } else { Err(self.err(path, format!("{v} must be in [0, 1)"))) }
    }

    fn inside(&self, path: &str, x: f64, (fore, aft): (f64, f64)) -> Result<(), InputError> {
        if x >= fore && x <= aft {
            Ok(())
        } else {
            Err(self.err(path, format!("station {x} m is outside the body ({fore} m to {aft} m)")))
        }
    }

    fn unique<'n>(&self, what: &str, names: impl Iterator<Item = &'n String>) -> Result<(), InputError> {
        let mut seen: Vec<&String> = Vec::new();
        for (i, n) in names.enumerate() {
            if seen.contains(&n) {
                return Err(self.err(&format!("{what}[{i}].name"), format!("name `{n}` is used twice")));
            }
            seen.push(n);
        }
        Ok(())
    }
}

/// Checks the whole vehicle; returns the warnings.
pub(super) fn check(v: &Vehicle, thrust_tables: &[Option<Table>], text: &str) -> Result<Vec<String>, InputError> {
    let c = Check { file: &v.file, text };
    let s = &v.spec;
    let mut warnings = Vec::new();

    for (i, sec) in s.sections.iter().enumerate() {
        let p = |f: &str| format!("sections[{i}].{f}");
        match *sec {
            Section::Cone { length_m, diameter_m } | Section::Cylinder { length_m, diameter_m } => {
                c.positive(&p("length_m"), length_m)?;
                c.positive(&p("diameter_m"), diameter_m)?;
            }
            Section::Frustum { length_m, fore_diameter_m, aft_diameter_m } => {
                c.positive(&p("length_m"), length_m)?;
                c.positive(&p("fore_diameter_m"), fore_diameter_m)?;
                c.positive(&p("aft_diameter_m"), aft_diameter_m)?;
            }
        }
    }

    // Structure table.
    let st = &v.structure;
    st.require_increasing("x_m")?;
    if st.len() < 2 {
        return Err(InputError::new(&st.file, "", "the structure needs at least two stations"));
    }
    st.require_positive("mass_per_length_kg_m", false)?;
    st.require_positive("ei_n_m2", false)?;
    if st.has("ga_n") {
        st.require_positive("ga_n", false)?;
    } else if s.structure.shear {
        return Err(c.err("structure.shear", format!("shear flexibility needs a `ga_n` column in {}", st.file)));
    }
    if let Some(n) = s.structure.elements
        && !(2..=5000).contains(&n)
    {
        return Err(c.err("structure.elements", format!("{n} must be between 2 and 5000")));
    }
    if let Some(z) = s.structure.modal_damping {
        c.fraction("structure.modal_damping", z)?;
    }
    let extent = match &v.body {
        Some(body) => {
            let (x0, x1) = (v.fore_station_m(), v.aft_station_m());
            let len = body.length_m();
            if x0 < -1e-9 || x1 > len + 1e-9 {
                return Err(InputError::new(
                    &st.file,
                    "column `x_m`",
                    format!("structure spans {x0} m to {x1} m but the body sections end at {len} m"),
                ));
            }
            // EI plausibility for a monocoque shell of the local radius.
            let xs = st.column("x_m");
            for (i, (&x, &ei)) in xs.iter().zip(st.column("ei_n_m2")).enumerate() {
                let r = body.radius_m(x);
                if r > 0.05 {
                    let lo = E_WALL_PA * std::f64::consts::PI * r.powi(3) * WALL_MIN_M;
                    let hi = E_WALL_PA * std::f64::consts::PI * r.powi(3) * WALL_MAX_M;
                    if ei < lo / 10.0 || ei > hi * 10.0 {
                        warnings.push(format!(
                            "{}: line {}, column `ei_n_m2`: EI {ei:.3e} N m^2 is orders of magnitude off for a {:.2} m diameter shell \
                             (expected {lo:.1e} to {hi:.1e}); check the unit",
                            st.file,
                            st.line(i),
                            2.0 * r
                        ));
                        break;
                    }
                }
            }
            (0.0, len)
        }
        None => (v.fore_station_m(), v.aft_station_m()),
    };
    if let Some(d) = s.vehicle.reference_diameter_m {
        c.positive("vehicle.reference_diameter_m", d)?;
    }

    // Stages: separation stations move forward, times increase, last stage has none.
    let mut last_sep: Option<(f64, f64)> = None;
    for (i, stage) in s.stages.iter().enumerate() {
        let p = |f: &str| format!("stages[{i}].{f}");
        let is_last = i + 1 == s.stages.len();
        match (stage.separation_station_m, stage.separation_time_s) {
            (Some(x), Some(t)) => {
                if is_last {
                    return Err(c.err(&p("separation_station_m"), "the last stage does not separate; remove the field"));
                }
                c.inside(&p("separation_station_m"), x, extent)?;
                c.non_negative(&p("separation_time_s"), t)?;
                if let Some((x_prev, t_prev)) = last_sep {
                    if x >= x_prev {
                        return Err(c.err(
                            &p("separation_station_m"),
                            format!("{x} m must be forward of the previous stage's {x_prev} m"),
                        ));
                    }
                    if t <= t_prev {
                        return Err(c.err(
                            &p("separation_time_s"),
                            format!("{t} s must be after the previous separation at {t_prev} s"),
                        ));
                    }
                }
                last_sep = Some((x, t));
            }
            (None, None) if is_last => {}
            (None, _) => {
                return Err(c.err(&p("separation_station_m"), "missing: every stage but the last needs it"));
            }
            (_, None) => {
                return Err(c.err(&p("separation_time_s"), "missing: every stage but the last needs it"));
            }
        }
    }
    c.unique("stages", s.stages.iter().map(|x| &x.name))?;

    for (i, m) in s.point_masses.iter().enumerate() {
        c.positive(&format!("point_masses[{i}].mass_kg"), m.mass_kg)?;
        c.non_negative(&format!("point_masses[{i}].inertia_kg_m2"), m.inertia_kg_m2)?;
        c.inside(&format!("point_masses[{i}].station_m"), m.station_m, extent)?;
    }
    c.unique("point_masses", s.point_masses.iter().map(|x| &x.name))?;

    // Engines.
    if s.engines.len() > 64 {
        return Err(c.err("engines", format!("{} engines: at most 64", s.engines.len())));
    }
    for (i, e) in s.engines.iter().enumerate() {
        let p = |f: &str| format!("engines[{i}].{f}");
        c.inside(&p("gimbal_station_m"), e.gimbal_station_m, extent)?;
        c.positive(&p("mass_kg"), e.mass_kg)?;
        c.non_negative(&p("exit_area_m2"), e.exit_area_m2)?;
        c.non_negative(&p("ignition_time_s"), e.ignition_time_s)?;
        c.non_negative(&p("inertia_about_gimbal_kg_m2"), e.inertia_about_gimbal_kg_m2)?;
        c.positive(&p("gimbal_limit_deg"), e.gimbal_limit_deg)?;
        c.positive(&p("gimbal_rate_limit_deg_s"), e.gimbal_rate_limit_deg_s)?;
        c.positive(&p("actuator_bandwidth_hz"), e.actuator_bandwidth_hz)?;
        c.positive(&p("actuator_damping"), e.actuator_damping)?;
        match e.actuator_stiffness_n_m_per_rad {
            Some(k) => {
                c.positive(&p("actuator_stiffness_n_m_per_rad"), k)?;
                if e.inertia_about_gimbal_kg_m2 <= 0.0 {
                    return Err(c.err(
                        &p("actuator_stiffness_n_m_per_rad"),
                        "a compliant actuator needs the nozzle's inertia_about_gimbal_kg_m2",
                    ));
                }
            }
            None => {
                for (field, given) in [
                    ("actuator_load_damping", e.actuator_load_damping.is_some()),
                    ("backlash_deg", e.backlash_deg != 0.0),
                    ("friction_n_m", e.friction_n_m != 0.0),
                ] {
                    if given {
                        return Err(
                            c.err(&p(field), "needs actuator_stiffness_n_m_per_rad (a rigid actuator has neither)")
                        );
                    }
                }
            }
        }
        if let Some(z) = e.actuator_load_damping {
            c.positive(&p("actuator_load_damping"), z)?;
        }
        c.non_negative(&p("backlash_deg"), e.backlash_deg)?;
        c.non_negative(&p("friction_n_m"), e.friction_n_m)?;
        let i_own = e.inertia_about_gimbal_kg_m2 - e.mass_kg * e.cg_aft_of_gimbal_m.powi(2);
        if e.inertia_about_gimbal_kg_m2 > 0.0 && i_own < 0.0 {
            return Err(c.err(
                &p("inertia_about_gimbal_kg_m2"),
                format!(
                    "{} is less than mass * offset^2 = {:.1}: not possible",
                    e.inertia_about_gimbal_kg_m2,
                    e.mass_kg * e.cg_aft_of_gimbal_m.powi(2)
                ),
            ));
        }
        let constants = [e.thrust_vac_n, e.mass_flow_kg_s, e.burn_time_s];
        match (&thrust_tables[i], constants.iter().all(Option::is_some), constants.iter().any(Option::is_some)) {
            (Some(t), _, false) => {
                t.require_increasing("time_s")?;
                t.require_positive("thrust_vac_n", true)?;
                t.require_positive("mass_flow_kg_s", true)?;
            }
            (None, true, _) => {
                c.positive(&p("thrust_vac_n"), e.thrust_vac_n.unwrap_or(0.0))?;
                c.positive(&p("mass_flow_kg_s"), e.mass_flow_kg_s.unwrap_or(0.0))?;
                c.positive(&p("burn_time_s"), e.burn_time_s.unwrap_or(0.0))?;
            }
            (Some(_), _, true) => {
                return Err(c.err(
                    &p("thrust_table"),
                    "give a thrust table or the constants thrust_vac_n/mass_flow_kg_s/burn_time_s, not both",
                ));
            }
            (None, _, _) => {
                return Err(c.err(
                    &p("thrust_table"),
                    "missing: give a thrust table or all of thrust_vac_n, mass_flow_kg_s, burn_time_s",
                ));
            }
        }
    }
    c.unique("engines", s.engines.iter().map(|x| &x.name))?;

    // Tanks.
    let mut fraction_per_engine = vec![0.0; s.engines.len()];
    for (i, t) in s.tanks.iter().enumerate() {
        let p = |f: &str| format!("tanks[{i}].{f}");
        c.positive(&p("radius_m"), t.radius_m)?;
        c.positive(&p("cylinder_length_m"), t.cylinder_length_m)?;
        c.non_negative(&p("initial_mass_kg"), t.initial_mass_kg)?;
        if t.propellant == Propellant::Custom && (t.density_kg_m3.is_none() || t.kinematic_viscosity_m2_s.is_none()) {
            return Err(c.err(&p("propellant"), "a custom propellant needs density_kg_m3 and kinematic_viscosity_m2_s"));
        }
        if let Some(d) = t.density_kg_m3 {
            c.positive(&p("density_kg_m3"), d)?;
        }
        if let Some(nu) = t.kinematic_viscosity_m2_s {
            c.positive(&p("kinematic_viscosity_m2_s"), nu)?;
        }
        match t.bottom {
            Bottom::Dome => c.positive(&p("dome_height_m"), t.dome_height_m)?,
            Bottom::Flat if t.dome_height_m != 0.0 => {
                return Err(
                    c.err(&p("dome_height_m"), "a flat-bottom tank has no dome; set bottom = \"dome\" or remove it")
                );
            }
            Bottom::Flat => {}
        }
        let top = t.bottom_station_m - tank::length_m(t);
        c.inside(&p("bottom_station_m"), t.bottom_station_m, extent)?;
        if top < extent.0 {
            return Err(c.err(&p("cylinder_length_m"), format!("the tank's top at {top:.3} m is outside the body")));
        }
        if let Some(body) = &v.body {
            let r_body = body.min_radius_m(top, t.bottom_station_m);
            if t.radius_m > r_body + 1e-9 {
                return Err(c.err(
                    &p("radius_m"),
                    format!("{} m is larger than the body radius {r_body:.3} m around the tank", t.radius_m),
                ));
            }
        }
        let capacity_kg = tank::capacity_m3(t) * super::density_kg_m3(t);
        if t.initial_mass_kg > capacity_kg * (1.0 + 1e-9) {
            return Err(c.err(
                &p("initial_mass_kg"),
                format!("{} kg overfills the tank (capacity {capacity_kg:.1} kg)", t.initial_mass_kg),
            ));
        }
        if !(t.flow_fraction > 0.0 && t.flow_fraction <= 1.0) {
            return Err(c.err(&p("flow_fraction"), format!("{} must be in (0, 1]", t.flow_fraction)));
        }
        if let Some(z) = t.slosh_damping {
            c.fraction(&p("slosh_damping"), z)?;
        }
        if t.slosh_harmonics.is_some_and(|n| n > 4) {
            return Err(c.err(&p("slosh_harmonics"), "at most 4 harmonics are modelled"));
        }
        for (j, name) in t.engines.iter().enumerate() {
            let k = s
                .engines
                .iter()
                .position(|e| &e.name == name)
                .ok_or_else(|| c.err(&p(&format!("engines[{j}]")), format!("no engine named `{name}`")))?;
            fraction_per_engine[k] += t.flow_fraction;
        }
    }
    c.unique("tanks", s.tanks.iter().map(|x| &x.name))?;
    for (k, f) in fraction_per_engine.iter().enumerate() {
        if *f > 1.0 + 1e-9 {
            return Err(c.err(
                &format!("engines[{k}].name"),
                format!("tanks draw {f:.4} of this engine's flow; the fractions must add to at most 1"),
            ));
        }
        if *f < 1.0 - 1e-9 {
            warnings
                .push(format!("{}: engine `{}`: tanks supply only {f:.4} of its mass flow", v.file, s.engines[k].name));
        }
    }

    if let Some((field, why)) = s.dispersions.problem() {
        return Err(c.err(&field, why));
    }

    for (i, sensor) in s.sensors.iter().enumerate() {
        let p = |f: &str| format!("sensors[{i}].{f}");
        c.inside(&p("station_m"), sensor.station_m, extent)?;
        c.positive(&p("bandwidth_hz"), sensor.bandwidth_hz)?;
        c.positive(&p("sample_rate_hz"), sensor.sample_rate_hz)?;
        if let Some(f) = sensor.anti_alias_hz {
            c.positive(&p("anti_alias_hz"), f)?;
            if sensor.kind == SensorKind::Ins {
                return Err(
                    c.err(&p("anti_alias_hz"), "an INS reports a navigation solution: it has no anti-alias filter")
                );
            }
        }
        c.non_negative(&p("noise_std"), sensor.noise_std)?;
        c.non_negative(&p("quantization"), sensor.quantization)?;
        c.non_negative(&p("delay_s"), sensor.delay_s)?;
        c.positive(&p("scale_factor"), sensor.scale_factor)?;
    }
    c.unique("sensors", s.sensors.iter().map(|x| &x.name))?;

    if let Some(fp) = &s.flight_program {
        let kick = [fp.vertical_rise_s, fp.pitch_kick_deg, fp.kick_duration_s];
        match (&v.pitch_table, kick.iter().all(Option::is_some), kick.iter().any(Option::is_some)) {
            (Some(t), _, false) => {
                t.require_increasing("time_s")?;
            }
            (None, true, _) => {
                c.non_negative("flight_program.vertical_rise_s", fp.vertical_rise_s.unwrap_or(0.0))?;
                c.positive("flight_program.kick_duration_s", fp.kick_duration_s.unwrap_or(0.0))?;
            }
            (Some(_), _, true) => {
                return Err(c.err("flight_program.pitch_table", "give a pitch table or the kick parameters, not both"));
            }
            (None, _, _) => {
                return Err(c.err(
                    "flight_program",
                    "give vertical_rise_s, pitch_kick_deg and kick_duration_s, or a pitch_table",
                ));
            }
        }
    }

    let l = &s.limits;
    for (name, value) in [
        ("attitude_error_deg", l.attitude_error_deg),
        ("alpha_deg", l.alpha_deg),
        ("q_alpha_pa_rad", l.q_alpha_pa_rad),
        ("modal_amplitude", l.modal_amplitude),
    ] {
        if let Some(v) = value {
            c.positive(&format!("limits.{name}"), v)?;
        }
    }
    if let Some(v) = l.ringing_moment_fraction {
        c.fraction("limits.ringing_moment_fraction", v)?;
    }
    for (i, b) in l.bending_moment.iter().enumerate() {
        let p = |f: &str| format!("limits.bending_moment[{i}].{f}");
        c.inside(&p("station_m"), b.station_m, extent)?;
        if let Some(limit) = b.limit_n_m {
            c.positive(&p("limit_n_m"), limit)?;
        }
        if l.bending_moment[..i].iter().any(|o| o.station_m == b.station_m) {
            return Err(c.err(&p("station_m"), format!("station {} m is listed twice", b.station_m)));
        }
    }
    let d = &s.design;
    c.positive("design.controller_rate_hz", d.controller_rate_hz)?;
    // The controller runs every whole number of 1 ms plant steps.
    let steps = 1000.0 / d.controller_rate_hz;
    if (steps - steps.round()).abs() > 1e-9 || steps.round() < 1.0 {
        return Err(c.err(
            "design.controller_rate_hz",
            format!(
                "{} Hz is not 1000 Hz divided by a whole number of 1 ms plant steps (100, 125, 200, 250, 500 ...)",
                d.controller_rate_hz
            ),
        ));
    }
    if !(1..=crate::dynamics::MAX_MODES).contains(&d.bending_modes) {
        return Err(c.err(
            "design.bending_modes",
            format!("{} must be between 1 and {}", d.bending_modes, crate::dynamics::MAX_MODES),
        ));
    }
    // One biquad per notch and the low-pass must fit fc-core's cascade.
    let notches = fc_core::table::MAX_SECTIONS - 1;
    if !(1..=notches.min(d.bending_modes)).contains(&d.notched_bending_modes) {
        return Err(c.err(
            "design.notched_bending_modes",
            format!(
                "{} must be between 1 and {} (the modelled bending modes, and fc-core's {} filter sections per channel less the low-pass)",
                d.notched_bending_modes,
                notches.min(d.bending_modes),
                fc_core::table::MAX_SECTIONS
            ),
        ));
    }
    c.fraction("design.slosh_estimate_damping", d.slosh_estimate_damping)?;
    let pendulums: usize = s.tanks.iter().map(|t| t.slosh_harmonics.unwrap_or(1)).sum();
    if pendulums > crate::dynamics::MAX_PENDULUMS {
        return Err(c.err(
            "tanks",
            format!("{pendulums} slosh pendulums per plane; at most {} are modelled", crate::dynamics::MAX_PENDULUMS),
        ));
    }
    if let Some(times) = &d.schedule_times_s {
        for (i, w) in times.windows(2).enumerate() {
            if w[1] <= w[0] {
                return Err(c.err("design.schedule_times_s", format!("entry {} ({} s) does not increase", i + 1, w[1])));
            }
        }
        if let Some(&t0) = times.first() {
            c.non_negative("design.schedule_times_s", t0)?;
        }
    }

    let body_extent = (v.fore_station_m(), v.aft_station_m());
    for (i, l) in s.aero.vortex_loads.iter().enumerate() {
        let p = |f: &str| format!("aero.vortex_loads[{i}].{f}");
        let Some(body) = &v.body else {
            return Err(c.err(&p("station_m"), "a vortex load needs the body's [[sections]]"));
        };
        c.inside(&p("station_m"), l.station_m, (0.0, body.length_m()))?;
        c.non_negative(&p("coefficient"), l.coefficient)?;
        if let Some(st) = l.strouhal {
            c.positive(&p("strouhal"), st)?;
        }
        c.non_negative(&p("mach_from"), l.mach_from)?;
        if let Some(to) = l.mach_to
            && to <= l.mach_from
        {
            return Err(c.err(&p("mach_to"), format!("{to} must exceed mach_from ({})", l.mach_from)));
        }
        if body.radius_m(l.station_m) <= 0.0 {
            return Err(c.err(&p("station_m"), format!("the body has no diameter at {} m", l.station_m)));
        }
    }
    c.unique("aero.vortex_loads", s.aero.vortex_loads.iter().map(|l| &l.name))?;
    for (i, z) in s.structure.zones.iter().enumerate() {
        let p = |f: &str| format!("structure.zones[{i}].{f}");
        c.inside(&p("x_from_m"), z.x_from_m, body_extent)?;
        c.inside(&p("x_to_m"), z.x_to_m, body_extent)?;
        if z.x_to_m <= z.x_from_m {
            return Err(c.err(&p("x_to_m"), format!("{} m must lie aft of x_from_m ({} m)", z.x_to_m, z.x_from_m)));
        }
        c.positive(&p("ei_factor"), z.ei_factor)?;
        if let Some(other) = s.structure.zones[..i].iter().find(|o| o.x_from_m < z.x_to_m && z.x_from_m < o.x_to_m) {
            return Err(c.err(&p("x_from_m"), format!("zone `{}` overlaps zone `{}`", z.name, other.name)));
        }
    }
    c.unique("structure.zones", s.structure.zones.iter().map(|z| &z.name))?;
    for (i, j) in s.structure.joints.iter().enumerate() {
        let p = |f: &str| format!("structure.joints[{i}].{f}");
        c.inside(&p("station_m"), j.station_m, body_extent)?;
        c.positive(&p("stiffness_n_m_per_rad"), j.stiffness_n_m_per_rad)?;
    }
    c.unique("structure.joints", s.structure.joints.iter().map(|j| &j.name))?;
    for (i, t) in s.vibration_tests.iter().enumerate() {
        let p = |f: &str| format!("vibration_tests[{i}].{f}");
        c.non_negative(&p("time_s"), t.time_s)?;
        for (k, &x) in t.shape_stations_m.iter().enumerate() {
            c.inside(&p(&format!("shape_stations_m[{k}]")), x, body_extent)?;
        }
        if t.modes.is_empty() {
            return Err(c.err(&p("modes"), "a vibration test needs at least one measured mode"));
        }
        for (k, m) in t.modes.iter().enumerate() {
            let q = |f: &str| p(&format!("modes[{k}].{f}"));
            c.positive(&q("freq_hz"), m.freq_hz)?;
            if let Some(z) = m.damping {
                c.fraction(&q("damping"), z)?;
            }
            if !m.shape.is_empty() && m.shape.len() != t.shape_stations_m.len() {
                return Err(c.err(
                    &q("shape"),
                    format!("{} values for {} shape stations", m.shape.len(), t.shape_stations_m.len()),
                ));
            }
            if !m.shape.is_empty() && m.shape.iter().all(|&w| w == 0.0) {
                return Err(c.err(&q("shape"), "a measured shape cannot be all zero"));
            }
        }
    }

    for (i, b) in s.corrections.bending.iter().enumerate() {
        let p = |f: &str| format!("corrections.bending[{i}].{f}");
        if b.mode == 0 || b.mode > d.bending_modes.max(10) {
            return Err(c.err(
                &p("mode"),
                format!("mode {} is not a modelled flexible mode (1 to {})", b.mode, d.bending_modes.max(10)),
            ));
        }
        c.non_negative(&p("time_s"), b.time_s)?;
        if let Some(f) = b.measured_freq_hz {
            c.positive(&p("measured_freq_hz"), f)?;
        }
        if let Some(z) = b.damping {
            c.fraction(&p("damping"), z)?;
        }
    }
    for (i, sc) in s.corrections.slosh.iter().enumerate() {
        let p = |f: &str| format!("corrections.slosh[{i}].{f}");
        let tank = s
            .tanks
            .iter()
            .find(|t| t.name == sc.tank)
            .ok_or_else(|| c.err(&p("tank"), format!("no tank named `{}`", sc.tank)))?;
        let harmonics = tank.slosh_harmonics.unwrap_or(1);
        if sc.harmonic == 0 || sc.harmonic > harmonics {
            return Err(
                c.err(&p("harmonic"), format!("harmonic {} is not modelled (tank keeps {harmonics})", sc.harmonic))
            );
        }
        if let Some(f) = sc.measured_freq_hz {
            c.positive(&p("measured_freq_hz"), f)?;
            if sc.time_s.is_none() {
                return Err(c.err(&p("time_s"), "a measured slosh frequency needs the flight time it was measured at"));
            }
        }
        if let Some(z) = sc.damping {
            c.fraction(&p("damping"), z)?;
        }
    }
    Ok(warnings)
}
