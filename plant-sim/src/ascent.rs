//! Point-mass ascent: the flight condition (altitude, speed, Mach, dynamic pressure, axial
//! acceleration) along the flight program, for the model at a given flight time.
//!
//! Planar flight over a spherical, non-rotating Earth, state (r, downrange angle, speed V,
//! flight-path angle gamma), with thrust T along the body axis at pitch attitude theta and
//! angle of attack `alpha = theta - gamma`:
//! `r' = V sin(gamma)`, `downrange' = V cos(gamma) / r`, `V' = (T cos(alpha) - D)/m - g sin(gamma)`,
//! `gamma' = T sin(alpha)/(m V) - (g/V - V/r) cos(gamma)`, with `g = mu/r^2` and `D = q S C_D`.
//! The flight program sets theta: vertical rise, a linear pitch-over by the kick angle, then a
//! gravity turn (alpha = 0), or a tabulated pitch program. The vehicle stays on the pad until
//! thrust exceeds weight; there the felt axial acceleration is the pad's reaction, g.
//! Integrated by RK4 at 10 ms. The 6-DOF flexible flight of `plant-sim` is the truth model; this
//! estimate only places the frozen-time models of `gen model` on a plausible flight condition.

use crate::atmosphere;
use crate::burn::Burn;
use crate::engine;
use crate::gravity;
use crate::interp;
use crate::mass;
use crate::vehicle::Vehicle;
use serde::Serialize;

/// Flight condition at one time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FlightCondition {
    pub time_s: f64,
    pub altitude_m: f64,
    pub speed_m_s: f64,
    pub flight_path_deg: f64,
    /// Angle travelled around the Earth's centre since lift-off.
    pub downrange_angle_rad: f64,
    pub mach: f64,
    pub dynamic_pressure_pa: f64,
    pub mass_kg: f64,
    pub thrust_n: f64,
    pub drag_n: f64,
    /// Specific force along the body axis (what an axial accelerometer reads; drives slosh).
    pub axial_accel_m_s2: f64,
}

/// The ascent sampled every step.
#[derive(Debug, Clone)]
pub struct Ascent {
    pub samples: Vec<FlightCondition>,
}

const STEP_S: f64 = 0.01;

#[derive(Clone, Copy)]
struct State {
    r: f64,
    downrange: f64,
    v: f64,
    gamma: f64,
    on_pad: bool,
}

impl Ascent {
    /// Flies the program from lift-off to `end_s`.
    pub fn fly(v: &Vehicle, burn: &Burn, end_s: f64) -> Self {
        let r0 = gravity::R_EARTH_M + v.spec.flight_program.as_ref().map_or(0.0, |p| p.launch_altitude_m);
        let mut s = State { r: r0, downrange: 0.0, v: 0.0, gamma: std::f64::consts::FRAC_PI_2, on_pad: true };
        let steps = (end_s / STEP_S).ceil() as usize;
        let mut samples = Vec::with_capacity(steps + 1);
        for i in 0..=steps {
            let t = i as f64 * STEP_S;
            let (_, cond) = derivatives(v, burn, t, &s);
            samples.push(cond);
            if i == steps {
                break;
            }
            if s.on_pad && cond.thrust_n > cond.mass_kg * gravity::acceleration_m_s2(s.r - gravity::R_EARTH_M) {
                s.on_pad = false;
            }
            s = rk4(v, burn, t, &s);
        }
        Self { samples }
    }

    /// Flight condition at t (linear between samples, clamped to the flown span).
    pub fn at(&self, t_s: f64) -> FlightCondition {
        let last = self.samples.len() - 1;
        let pos = (t_s / STEP_S).clamp(0.0, last as f64);
        let i = (pos.floor() as usize).min(last.saturating_sub(1));
        let f = pos - i as f64;
        let (a, b) = (&self.samples[i], &self.samples[(i + 1).min(last)]);
        let mix = |p: f64, q: f64| p + f * (q - p);
        FlightCondition {
            time_s: t_s,
            altitude_m: mix(a.altitude_m, b.altitude_m),
            speed_m_s: mix(a.speed_m_s, b.speed_m_s),
            flight_path_deg: mix(a.flight_path_deg, b.flight_path_deg),
            downrange_angle_rad: mix(a.downrange_angle_rad, b.downrange_angle_rad),
            mach: mix(a.mach, b.mach),
            dynamic_pressure_pa: mix(a.dynamic_pressure_pa, b.dynamic_pressure_pa),
            mass_kg: mix(a.mass_kg, b.mass_kg),
            thrust_n: mix(a.thrust_n, b.thrust_n),
            drag_n: mix(a.drag_n, b.drag_n),
            axial_accel_m_s2: mix(a.axial_accel_m_s2, b.axial_accel_m_s2),
        }
    }
}

/// Pitch attitude above the local horizontal commanded by the flight program at t, for the
/// current flight-path angle gamma.
pub fn pitch_rad(v: &Vehicle, t_s: f64, gamma: f64) -> f64 {
    let vertical = std::f64::consts::FRAC_PI_2;
    let Some(fp) = &v.spec.flight_program else {
        return vertical;
    };
    if let Some(table) = &v.pitch_table {
        return interp::linear(table.column("time_s"), table.column("pitch_deg"), t_s).to_radians();
    }
    let rise = fp.vertical_rise_s.unwrap_or(f64::INFINITY);
    let kick = fp.pitch_kick_deg.unwrap_or(0.0).to_radians();
    let duration = fp.kick_duration_s.unwrap_or(1.0);
    if t_s < rise {
        vertical
    } else if t_s < rise + duration {
        vertical - kick * (t_s - rise) / duration
    } else {
        gamma
    }
}

fn derivatives(v: &Vehicle, burn: &Burn, t_s: f64, s: &State) -> ([f64; 4], FlightCondition) {
    let h = s.r - gravity::R_EARTH_M;
    let air = atmosphere::at_altitude(h);
    let thrust: f64 = v
        .spec
        .engines
        .iter()
        .enumerate()
        .map(|(e, eng)| engine::thrust_at_pressure_n(burn.thrust_vac_n(v, e, t_s), eng.exit_area_m2, air.pressure_pa))
        .sum();
    let m = mass::total_kg(v, burn, t_s);
    let g = gravity::MU_EARTH_M3_S2 / (s.r * s.r);
    let q = 0.5 * air.density_kg_m3 * s.v * s.v;
    let mach = s.v / air.speed_of_sound_m_s;
    let drag = q * v.reference_area_m2() * crate::aero::drag_coefficient(v.cd_table.as_ref(), mach);
    let alpha = if s.on_pad { 0.0 } else { pitch_rad(v, t_s, s.gamma) - s.gamma };
    let (dr, dv, dgamma, axial) = if s.on_pad {
        (0.0, 0.0, 0.0, g.max(thrust / m))
    } else {
        let dv = (thrust * alpha.cos() - drag) / m - g * s.gamma.sin();
        // Below 1 m/s the flight-path angle is undefined: hold it (vertical rise).
        let dgamma =
            if s.v > 1.0 { thrust * alpha.sin() / (m * s.v) - (g / s.v - s.v / s.r) * s.gamma.cos() } else { 0.0 };
        (s.v * s.gamma.sin(), dv, dgamma, (thrust - drag) / m)
    };
    let cond = FlightCondition {
        time_s: t_s,
        altitude_m: h,
        speed_m_s: s.v,
        flight_path_deg: s.gamma.to_degrees(),
        downrange_angle_rad: s.downrange,
        mach,
        dynamic_pressure_pa: q,
        mass_kg: m,
        thrust_n: thrust,
        drag_n: drag,
        axial_accel_m_s2: axial,
    };
    ([dr, s.v * s.gamma.cos() / s.r, dv, dgamma], cond)
}

fn rk4(v: &Vehicle, burn: &Burn, t: f64, s: &State) -> State {
    let step = |s: &State, k: &[f64; 4], h: f64| State {
        r: s.r + h * k[0],
        downrange: s.downrange + h * k[1],
        v: (s.v + h * k[2]).max(0.0),
        gamma: s.gamma + h * k[3],
        on_pad: s.on_pad,
    };
    let (k1, _) = derivatives(v, burn, t, s);
    let (k2, _) = derivatives(v, burn, t + 0.5 * STEP_S, &step(s, &k1, 0.5 * STEP_S));
    let (k3, _) = derivatives(v, burn, t + 0.5 * STEP_S, &step(s, &k2, 0.5 * STEP_S));
    let (k4, _) = derivatives(v, burn, t + STEP_S, &step(s, &k3, STEP_S));
    let k: [f64; 4] = std::array::from_fn(|i| (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) / 6.0);
    step(s, &k, STEP_S)
}
