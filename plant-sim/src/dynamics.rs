//! Equations of motion of the flexible vehicle: rigid body, bending, slosh, actuators.
//!
//! Rigid body (seed eqs. 1-2), body axes X forward along the axis, Y right, Z down (the pitch
//! plane is X-Z), at the body's centre of mass; position and velocity in an Earth-centred inertial
//! frame, attitude as the unit quaternion body -> inertial:
//! `r' = v`, `v' = C_IB f + g(r)`, `I w' + w x I w = M`, `q' = q (0, w) / 2`.
//! The body is the beam (structure, point masses, engines, non-sloshing liquid); its bending modes
//! are free-free and so orthogonal to its rigid motions (mean axes). Axial specific force uses the
//! total mass (the pendulum bobs ride axially with the tank); lateral forces act on the body mass,
//! the bobs being separate bodies on their hinges. Variable-mass effects other than thrust (jet
//! damping, the rate of change of inertia) are neglected.
//!
//! Bending, per plane and mode, unit generalized mass: `eta'' + 2 zeta omega eta' + omega^2 eta = Q`,
//! `Q = sum F phi(x) + sum M phi'(x)` over the forces and moments acting at stations x: thrust at
//! the gimbal along the locally bent axis, the engine's inertial reaction, the distributed
//! aerodynamic load, the slosh hinge forces, the local vortex loads. A deflection w_z(x) rotates the section nose-up by
//! `dw_z/dx`; w_y(x) rotates it nose-left by `dw_y/dx`.
//!
//! Aerodynamics per strip i (seed eqs. 11, 14): local angle of attack
//! `alpha_i = (u_z - w_y xi_i + sum phi_k eta'_k - dW_z/dxi xi_i) / |u| + sum phi'_k eta_k`,
//! with `xi_i = x_cg - x_i` and u the air-relative velocity of the centre of mass; normal force
//! `-q S (c_n dx)_i alpha_i` along Z (Y for the yaw plane); axial force `-q S C_D`. The strip
//! sums are precomputed (`coefficients`), so the load costs O(modes^2) per evaluation.
//!
//! Slosh pendulum j, per plane, as a bob of mass m_j displaced y_j laterally from rest:
//! `y'' = -(k y + c y')/m - f_lat(x_bob)` with `k = m omega^2`, `omega^2 = g*/L_j` (g* the axial
//! specific force), `c = 2 zeta omega m`, and f_lat the lateral specific force of the body point at
//! the bob; the hinge carries `k y + c y'` to the body.
//!
//! Gimbal actuator, per engine and axis: `delta'' = wa^2 (delta_cmd - delta) - 2 za wa delta'`,
//! rate limited (`|delta'| <= r`) and position limited (no motion beyond the stop). A positive
//! pitch gimbal angle pitches the nose up, a positive yaw angle yaws it right. The engine's
//! reaction ("tail wags dog"): force `m_e l_e delta''` along the thrust's lateral direction and
//! moment `I_g delta''` at the gimbal, which opposes the thrust moment above
//! `omega^2 = T l_g / (m_e l_e l_g + I_g)`.
//!
//! A compliant actuator (an engine with `actuator_stiffness_n_m_per_rad`): the servo above moves
//! the rod, delta_a; the nozzle, delta_n, hangs on the actuator's spring k through the gimbal,
//! `I_g delta_n'' = k dz(delta_a - delta_n) + c (delta_a' - delta_n') - F_c tanh(delta_n'/eps)`,
//! with `c = 2 zeta_L sqrt(k I_g)`, dz the free play (a dead zone of the backlash's half width
//! each side, in which rod and nozzle do not touch and the damper does not act either) and F_c
//! the bearing's Coulomb friction, smoothed over `eps = FRICTION_RATE_RAD_S`.
//! The thrust points along the nozzle and the reaction follows the nozzle's acceleration; the
//! load resonance `sqrt(k / I_g)` with the tail-wags-dog zero is the pole-zero pair the
//! compliance adds. The vehicle's own acceleration does not load the nozzle (the back-coupling
//! through the engine's mass, second order here).

use crate::coefficients::{AeroSums, Coefficients, PendulumData, Point, Sample};
use crate::gravity::{MU_EARTH_M3_S2, R_EARTH_M};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// Earth's rotation rate (WGS-84).
pub const OMEGA_EARTH_RAD_S: f64 = 7.292_115e-5;
/// Earth's J2 (WGS-84).
pub const J2: f64 = 1.082_63e-3;

/// Most bending modes per plane and slosh pendulums the dynamics carries (fixed work arrays,
/// so a derivative never allocates).
pub const MAX_MODES: usize = 16;
pub const MAX_PENDULUMS: usize = 32;

/// Gravity model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gravity {
    Off,
    InverseSquare,
    J2,
}

/// Environment switches (tests turn effects off one by one).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Environment {
    pub gravity: Gravity,
    pub rotating_earth: bool,
    pub aerodynamics: bool,
}

impl Default for Environment {
    fn default() -> Self {
        Self { gravity: Gravity::InverseSquare, rotating_earth: false, aerodynamics: true }
    }
}

impl Environment {
    /// Inertial velocity of the still air at `r` (inertial position): the Earth's surface
    /// velocity when the atmosphere turns with the Earth, else zero.
    pub fn air_velocity_m_s(&self, r: &Vector3<f64>) -> Vector3<f64> {
        if self.rotating_earth { Vector3::new(0.0, 0.0, OMEGA_EARTH_RAD_S).cross(r) } else { Vector3::zeros() }
    }
}

/// Where each part of the state lives in the flat state vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    pub modes: usize,
    pub pendulums: usize,
    pub engines: usize,
    /// Bit e set: engine e's actuator is compliant and its nozzle has states of its own.
    pub compliant: u64,
}

impl Layout {
    pub const R: usize = 0;
    pub const V: usize = 3;
    pub const Q: usize = 6;
    pub const W: usize = 10;
    const RIGID: usize = 13;

    /// Start of plane p's (0 pitch, 1 yaw) modal displacements; velocities follow them.
    pub fn eta(&self, plane: usize) -> usize {
        Self::RIGID + 2 * plane * self.modes
    }
    pub fn eta_dot(&self, plane: usize) -> usize {
        self.eta(plane) + self.modes
    }
    /// Pendulum j: [y_z, y_z', y_y, y_y'].
    pub fn slosh(&self, j: usize) -> usize {
        Self::RIGID + 4 * self.modes + 4 * j
    }
    /// Engine e: [delta_pitch, delta_pitch', delta_yaw, delta_yaw'].
    pub fn actuator(&self, e: usize) -> usize {
        Self::RIGID + 4 * self.modes + 4 * self.pendulums + 4 * e
    }
    /// A compliant engine's nozzle: [delta_pitch, delta_pitch', delta_yaw, delta_yaw'].
    pub fn nozzle(&self, e: usize) -> Option<usize> {
        let before = (self.compliant & ((1 << e) - 1)).count_ones() as usize;
        (self.compliant >> e & 1 == 1).then(|| self.actuator(self.engines) + 4 * before)
    }
    /// Where engine e's thrust direction is: its nozzle if compliant, else its actuator.
    pub fn thrust_angle(&self, e: usize) -> usize {
        self.nozzle(e).unwrap_or(self.actuator(e))
    }
    /// Length of the state vector.
    pub fn size(&self) -> usize {
        self.actuator(self.engines) + 4 * self.compliant.count_ones() as usize
    }
}

/// Constant properties of one engine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineData {
    pub gimbal_station_m: f64,
    pub mass_kg: f64,
    pub cg_aft_of_gimbal_m: f64,
    pub inertia_about_gimbal_kg_m2: f64,
    pub limit_rad: f64,
    pub rate_limit_rad_s: f64,
    pub bandwidth_rad_s: f64,
    pub damping: f64,
    /// Thrust misalignment in pitch and yaw (the vehicle file's is in pitch; a dispersed
    /// flight adds both).
    pub misalignment_rad: [f64; 2],
    /// The actuator's compliance, when it has one.
    pub compliance: Option<Compliance>,
}

/// A compliant actuator's spring, damping, free play and bearing friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compliance {
    pub stiffness_n_m_per_rad: f64,
    pub damping_n_m_s_per_rad: f64,
    pub backlash_rad: f64,
    pub friction_n_m: f64,
}

/// Damping ratio of a nozzle on its actuator's spring unless the vehicle file gives one.
pub const DEFAULT_LOAD_DAMPING: f64 = 0.05;

/// Rate over which the bearing's friction torque reaches its full value (smoothed Coulomb).
pub const FRICTION_RATE_RAD_S: f64 = 1e-3;

impl Compliance {
    /// The linkage without its free play and bearing friction: what a linear model keeps of it
    /// (a dead zone has no slope at rest, a Coulomb torque no small-signal value).
    pub fn smooth(self) -> Self {
        Self { backlash_rad: 0.0, friction_n_m: 0.0, ..self }
    }

    /// The nozzle's angular acceleration on its spring.
    #[inline]
    fn nozzle_accel(&self, inertia_kg_m2: f64, rod: (f64, f64), nozzle: (f64, f64)) -> f64 {
        let half = 0.5 * self.backlash_rad;
        let stretch = rod.0 - nozzle.0;
        // In the free play rod and nozzle do not touch: neither spring nor damper acts.
        let linkage = if stretch.abs() > half {
            let spring = stretch - half.copysign(stretch);
            self.stiffness_n_m_per_rad * spring + self.damping_n_m_s_per_rad * (rod.1 - nozzle.1)
        } else {
            0.0
        };
        let torque = linkage - self.friction_n_m * (nozzle.1 / FRICTION_RATE_RAD_S).tanh();
        torque / inertia_kg_m2
    }
}

/// What is held constant over one integration step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepInputs {
    /// Thrust of each engine at the current ambient pressure.
    pub thrust_n: Vec<f64>,
    /// Gimbal commands per engine [pitch, yaw], from the controller (zero-order hold).
    pub gimbal_cmd_rad: Vec<[f64; 2]>,
    pub density_kg_m3: f64,
    pub drag_coefficient: f64,
    /// Wind (steady, gust and turbulence) at the centre of mass and its change per metre of
    /// altitude, inertial frame.
    pub wind_m_s: Vector3<f64>,
    pub wind_gradient_per_m: Vector3<f64>,
    pub reference_area_m2: f64,
    /// The aerodynamic strip sums at the current Mach number.
    pub aero: AeroSums,
    /// Still held on the pad.
    pub on_pad: bool,
    /// Each vortex load's lateral force now, [pitch plane (body Z), yaw plane (body Y)].
    pub vortex_force_n: Vec<[f64; 2]>,
}

/// Quantities computed along with the derivative (for sensors, logs and tests).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Outputs {
    /// Specific force at the centre of mass, body axes.
    pub specific_force: Vector3<f64>,
    pub angular_accel: Vector3<f64>,
    pub dynamic_pressure_pa: f64,
    pub airspeed_m_s: f64,
    /// Air-relative velocity of the centre of mass, body axes.
    pub air_velocity_body: Vector3<f64>,
    pub altitude_m: f64,
    /// The strips' angle of attack, when the air loads the body.
    pub aero: Option<AeroField>,
}

/// What the strips' local angle of attack is made of (module doc), besides the elastic terms:
/// the same at every strip but for the arm xi.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AeroField {
    /// Dynamic pressure times reference area, N.
    pub qs_n: f64,
    pub inv_airspeed_s_m: f64,
    /// [pitch, yaw]: the rigid incidence (a lateral velocity over the airspeed).
    pub incidence: [f64; 2],
    /// [pitch, yaw]: its change per metre of xi (body rate and wind gradient), 1/m.
    pub incidence_per_xi_m: [f64; 2],
}

impl Outputs {
    /// Rigid-body angle of attack (pitch plane), rad.
    pub fn alpha_rad(&self) -> f64 {
        self.air_velocity_body.z.atan2(self.air_velocity_body.x)
    }

    /// Rigid-body sideslip (yaw plane), rad.
    pub fn beta_rad(&self) -> f64 {
        self.air_velocity_body.y.atan2(self.air_velocity_body.x)
    }

    /// Total angle of attack (the pitch and yaw planes' combined), rad: what q-alpha multiplies.
    pub fn total_alpha_rad(&self) -> f64 {
        self.alpha_rad().hypot(self.beta_rad())
    }
}

/// An engine's load on the body at its gimbal.
pub(crate) struct EngineLoad {
    pub force: Vector3<f64>,
    pub moment: Vector3<f64>,
    /// The gimbal's bending deflection, [pitch plane (z), yaw plane (y)], m.
    pub deflection_m: [f64; 2],
}

/// Pendulum p's hinge force on the body, [pitch (z), yaw (y)]: its spring and damper at the
/// axial specific force `g_star` acting on the bob's displacement `y` = [y_z, y_z', y_y, y_y'].
#[inline]
pub(crate) fn hinge_force(p: &PendulumData, g_star: f64, y: &[f64]) -> [f64; 2] {
    let omega = (g_star * p.omega2_per_g).sqrt();
    let k_s = p.mass_kg * omega * omega;
    let c_s = 2.0 * p.damping * omega * p.mass_kg;
    [k_s * y[0] + c_s * y[1], k_s * y[2] + c_s * y[3]]
}

/// Everything the derivative needs besides the state.
pub struct Dynamics<'a> {
    pub coefficients: &'a Coefficients,
    pub layout: Layout,
    pub engines: Vec<EngineData>,
    pub environment: Environment,
}

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Gravitational acceleration at r.
pub fn gravity(model: Gravity, r: &Vector3<f64>) -> Vector3<f64> {
    match model {
        Gravity::Off => Vector3::zeros(),
        Gravity::InverseSquare => -MU_EARTH_M3_S2 / r.norm().powi(3) * r,
        Gravity::J2 => {
            let rn = r.norm();
            let k = 1.5 * J2 * (R_EARTH_M / rn).powi(2);
            let z2 = (r.z / rn).powi(2);
            let c = -MU_EARTH_M3_S2 / rn.powi(3);
            Vector3::new(
                c * r.x * (1.0 + k * (1.0 - 5.0 * z2)),
                c * r.y * (1.0 + k * (1.0 - 5.0 * z2)),
                c * r.z * (1.0 + k * (3.0 - 5.0 * z2)),
            )
        }
    }
}

/// Actuator response: (delta', delta'') with rate and position limits.
#[inline]
fn actuator(e: &EngineData, cmd: f64, delta: f64, rate: f64) -> (f64, f64) {
    let cmd = cmd.clamp(-e.limit_rad, e.limit_rad);
    let wa = e.bandwidth_rad_s;
    let mut accel = wa * wa * (cmd - delta) - 2.0 * e.damping * wa * rate;
    // Against a stop the gimbal cannot move further out, nor be pushed out.
    let outward = |s: f64| (delta >= e.limit_rad && s > 0.0) || (delta <= -e.limit_rad && s < 0.0);
    let mut d_delta = rate.clamp(-e.rate_limit_rad_s, e.rate_limit_rad_s);
    if outward(d_delta) {
        d_delta = 0.0;
    }
    // At the rate limit the rate cannot grow; at a stop it cannot be pushed outward.
    if (rate.abs() >= e.rate_limit_rad_s && accel * rate > 0.0) || (outward(accel) && !outward(-rate)) {
        accel = 0.0;
    }
    (d_delta, accel)
}

/// `self.$method::<N>(args)` with `N` the layout's modes per plane where the derivative is compiled
/// for that count (its loops unrolled and bounds-checked once: a flight evaluates it four times a
/// step), else the general code (`N = 0`). Both give the same bits (tested).
macro_rules! for_modes {
    ($self:ident . $method:ident ( $($arg:expr),* )) => {
        match $self.layout.modes {
            2 => $self.$method::<2>($($arg),*),
            3 => $self.$method::<3>($($arg),*),
            4 => $self.$method::<4>($($arg),*),
            5 => $self.$method::<5>($($arg),*),
            6 => $self.$method::<6>($($arg),*),
            _ => $self.$method::<0>($($arg),*),
        }
    };
}

impl Dynamics<'_> {
    /// Whether engine e is not firing, with its gimbal (and nozzle) at rest and not commanded (an
    /// upper stage's while the one below burns): then it loads nothing and moves not, every term
    /// of its load and motion being zero.
    #[inline]
    pub(crate) fn engine_at_rest(&self, e: usize, u: &StepInputs, x: &[f64]) -> bool {
        let (l, a) = (self.layout, self.layout.actuator(e));
        let still = |states: &[f64]| states.iter().all(|v| *v == 0.0);
        u.thrust_n[e] == 0.0
            && u.gimbal_cmd_rad[e] == [0.0; 2]
            && still(&x[a..a + 4])
            && l.nozzle(e).is_none_or(|nz| still(&x[nz..nz + 4]))
    }

    /// Engine e's force (body axes, at its gimbal) and its reaction moment, from the state and
    /// the derivative's thrust-angle accelerations: thrust along the nozzle and the bent axis,
    /// and the engine's inertial reaction to its gimbal acceleration.
    pub(crate) fn engine_load(&self, c: &Sample, e: usize, thrust_n: f64, x: &[f64], dx: &[f64]) -> EngineLoad {
        for_modes!(self.engine_load_with(c, e, thrust_n, x, dx))
    }

    /// [`Self::engine_load`] for `N` modes per plane (0: any number).
    #[inline(always)]
    fn engine_load_with<const N: usize>(
        &self,
        c: &Sample,
        e: usize,
        thrust_n: f64,
        x: &[f64],
        dx: &[f64],
    ) -> EngineLoad {
        let (l, eng) = (self.layout, &self.engines[e]);
        let n = if N == 0 { l.modes } else { N };
        let k = self.coefficients.point(Point::Gimbal(e)) * n;
        let (ph, sl) = (&c.phi[k..k + n], &c.slope[k..k + n]);
        let eta = [&x[l.eta(0)..l.eta(0) + n], &x[l.eta(1)..l.eta(1) + n]];
        let t = l.thrust_angle(e);
        let (dd_p, dd_y) = (dx[t + 1], dx[t + 3]);
        let f_t = if thrust_n > 0.0 {
            let (dp, dy) = (x[t] + eng.misalignment_rad[0], x[t + 2] + eng.misalignment_rad[1]);
            let ((sp, cp), (sy, cy)) = (dp.sin_cos(), dy.sin_cos());
            Vector3::new(thrust_n * cp * cy, -thrust_n * (sy + dot(sl, eta[1])), thrust_n * (sp - dot(sl, eta[0])))
        } else {
            Vector3::zeros()
        };
        let s_e = eng.mass_kg * eng.cg_aft_of_gimbal_m;
        let force = f_t + Vector3::new(0.0, -s_e * dd_y, s_e * dd_p);
        let i_g = eng.inertia_about_gimbal_kg_m2;
        // The gimbal's deflection [pitch (z), yaw (y)].
        let deflection_m = [dot(ph, eta[0]), dot(ph, eta[1])];
        EngineLoad { force, moment: Vector3::new(0.0, i_g * dd_p, i_g * dd_y), deflection_m }
    }

    /// Writes the time derivative of `x` into `dx` and returns the side outputs.
    pub fn derivative(&self, c: &Sample, u: &StepInputs, x: &[f64], dx: &mut [f64]) -> Outputs {
        for_modes!(self.derivative_with(c, u, x, dx))
    }

    /// The derivative for `N` modes per plane (0: any number, `layout.modes`).
    #[inline(always)]
    fn derivative_with<const N: usize>(&self, c: &Sample, u: &StepInputs, x: &[f64], dx: &mut [f64]) -> Outputs {
        let l = self.layout;
        let n = if N == 0 { l.modes } else { N };
        let co = self.coefficients;
        let r = Vector3::new(x[0], x[1], x[2]);
        let v = Vector3::new(x[3], x[4], x[5]);
        let q = UnitQuaternion::from_quaternion(Quaternion::new(x[6], x[7], x[8], x[9]));
        let w = Vector3::new(x[10], x[11], x[12]);
        let c_bi = q.inverse().to_rotation_matrix().into_inner();
        let eta = [&x[l.eta(0)..l.eta(0) + n], &x[l.eta(1)..l.eta(1) + n]];
        let eta_dot = [&x[l.eta_dot(0)..l.eta_dot(0) + n], &x[l.eta_dot(1)..l.eta_dot(1) + n]];
        let phi = |p: Point| &c.phi[co.point(p) * n..co.point(p) * n + n];
        let slope = |p: Point| &c.slope[co.point(p) * n..co.point(p) * n + n];
        let x_cg = c.cg_station_m;

        let mut force = Vector3::zeros();
        let mut moment = Vector3::zeros();
        // Generalized forces, pitch plane (z) and yaw plane (y).
        let mut qz = [0.0; MAX_MODES];
        let mut qy = [0.0; MAX_MODES];
        let qz = &mut qz[..n];
        let qy = &mut qy[..n];

        // Engines: thrust along the bent axis, gimballed, and the inertial reaction.
        for (e, eng) in self.engines.iter().enumerate() {
            let a = l.actuator(e);
            let cmd = u.gimbal_cmd_rad[e];
            if self.engine_at_rest(e, u, x) {
                dx[a..a + 4].fill(0.0);
                dx[l.nozzle(e).map_or(a..a, |nz| nz..nz + 4)].fill(0.0);
                continue;
            }
            let (d_p, mut dd_p) = actuator(eng, cmd[0], x[a], x[a + 1]);
            let (d_y, mut dd_y) = actuator(eng, cmd[1], x[a + 2], x[a + 3]);
            dx[a] = d_p;
            dx[a + 1] = dd_p;
            dx[a + 2] = d_y;
            dx[a + 3] = dd_y;
            // The thrust follows the nozzle; on a compliant actuator it has its own motion.
            if let (Some(c), Some(nz)) = (eng.compliance, l.nozzle(e)) {
                let inertia = eng.inertia_about_gimbal_kg_m2;
                dd_p = c.nozzle_accel(inertia, (x[a], d_p), (x[nz], x[nz + 1]));
                dd_y = c.nozzle_accel(inertia, (x[a + 2], d_y), (x[nz + 2], x[nz + 3]));
                dx[nz] = x[nz + 1];
                dx[nz + 1] = dd_p;
                dx[nz + 2] = x[nz + 3];
                dx[nz + 3] = dd_y;
            }
            let g = Point::Gimbal(e);
            let (ph, sl) = (phi(g), slope(g));
            let xi = x_cg - eng.gimbal_station_m;
            let EngineLoad { force: f, moment: m_r, deflection_m } =
                self.engine_load_with::<N>(c, e, u.thrust_n[e], x, dx);
            let arm = Vector3::new(xi, deflection_m[1], deflection_m[0]);
            force += f;
            moment += arm.cross(&f) + m_r;
            for k in 0..n {
                qz[k] += f.z * ph[k] + m_r.y * sl[k];
                qy[k] += f.y * ph[k] - m_r.z * sl[k];
            }
        }

        // Local vortex loads: lateral forces at their stations, on the body and its modes.
        for (i, f) in u.vortex_force_n.iter().enumerate() {
            let ph = phi(Point::Vortex(i));
            let f = Vector3::new(0.0, f[1], f[0]);
            let xi = x_cg - self.coefficients.vortex_stations_m[i];
            force += f;
            moment += Vector3::new(xi, dot(ph, eta[1]), dot(ph, eta[0])).cross(&f);
            for k in 0..n {
                qz[k] += f.z * ph[k];
                qy[k] += f.y * ph[k];
            }
        }

        // Aerodynamics.
        let v_air_i = v - u.wind_m_s - self.environment.air_velocity_m_s(&r);
        let ub = c_bi * v_air_i;
        let airspeed = ub.norm();
        let qbar = 0.5 * u.density_kg_m3 * airspeed * airspeed;
        let mut out = Outputs {
            dynamic_pressure_pa: qbar,
            airspeed_m_s: airspeed,
            air_velocity_body: ub,
            altitude_m: r.norm() - R_EARTH_M,
            ..Outputs::default()
        };
        if self.environment.aerodynamics && airspeed > 1.0 {
            let qs = qbar * u.reference_area_m2;
            let a = &u.aero;
            // Sums over xi = x_cg - x.
            let c_xi = a.s0 * x_cg - a.s1;
            let c_xi2 = a.s0 * x_cg * x_cg - 2.0 * x_cg * a.s1 + a.s2;
            // Wind change along the body: dW/dxi = (dW/dh) (X_b . up).
            let up = r / r.norm();
            let x_b_up = (q * Vector3::x()).dot(&up);
            let grad_b = c_bi * u.wind_gradient_per_m * x_b_up;
            // Angles as velocity ratios to the airspeed (sin alpha): bounded in a crosswind at
            // lift-off, where the axial airspeed is near zero.
            let inv_u = 1.0 / airspeed;
            let field = AeroField {
                qs_n: qs,
                inv_airspeed_s_m: inv_u,
                incidence: [ub.z * inv_u, ub.y * inv_u],
                incidence_per_xi_m: [(-w.y - grad_b.z) * inv_u, (w.z - grad_b.y) * inv_u],
            };
            out.aero = Some(field);
            // Per plane: rigid alpha, rate term per xi, elastic terms.
            for (plane, (lat, rate_per_xi)) in field.incidence.into_iter().zip(field.incidence_per_xi_m).enumerate() {
                let (e, ed) = (eta[plane], eta_dot[plane]);
                let mut total = a.s0 * lat + c_xi * rate_per_xi;
                let mut arm = c_xi * lat + c_xi2 * rate_per_xi;
                for k in 0..n {
                    let pxi = x_cg * a.p[k] - a.px[k];
                    let dxi = x_cg * a.d[k] - a.dx[k];
                    total += a.p[k] * ed[k] * inv_u + a.d[k] * e[k];
                    arm += pxi * ed[k] * inv_u + dxi * e[k];
                }
                // Normal force -qS sum(c alpha) at the strips; moment sum(xi F) with sign per axis.
                let f_lat = -qs * total;
                let generalized = if plane == 0 { &mut *qz } else { &mut *qy };
                for (k, gk) in generalized.iter_mut().enumerate() {
                    let pxi = x_cg * a.p[k] - a.px[k];
                    let mut g = lat * a.p[k] + rate_per_xi * pxi;
                    let (w_row, wd_row) = (&a.w[k * n..k * n + n], &a.wd[k * n..k * n + n]);
                    for m in 0..n {
                        g += w_row[m] * ed[m] * inv_u + wd_row[m] * e[m];
                    }
                    *gk -= qs * g;
                }
                if plane == 0 {
                    force.z += f_lat;
                    moment.y += qs * arm;
                } else {
                    force.y += f_lat;
                    moment.z -= qs * arm;
                }
            }
            force.x -= qs * u.drag_coefficient;
        }

        // Axial specific force (bobs ride axially with the tanks); drives the pendulums.
        let f_axial = force.x / c.total_mass_kg;
        let g_star = f_axial.max(0.0);

        // Slosh hinge forces.
        // Pendulum j's state is `slosh[4 j..]`, its hinge's and bob's mode values `bobs[2 n j..]`.
        // Its hinge force waits in its derivative's velocity slots until the bob's equation below.
        let slosh = l.slosh(0)..l.slosh(l.pendulums);
        let bobs = &c.phi[co.point(Point::Hinge(0)) * n..][..2 * n * l.pendulums];
        let pendulums =
            c.pendulums.iter().zip(x[slosh.clone()].chunks_exact(4)).zip(dx[slosh.clone()].chunks_exact_mut(4));
        for (((p, y), d), ph) in pendulums.zip(bobs.chunks_exact(2 * n)) {
            if p.mass_kg <= 0.0 {
                continue;
            }
            let [fz, fy] = hinge_force(p, g_star, y);
            (d[1], d[3]) = (fz, fy);
            let xi = x_cg - p.hinge_station_m;
            force.z += fz;
            force.y += fy;
            moment.y -= xi * fz;
            moment.z += xi * fy;
            for ((gz, gy), ph) in qz.iter_mut().zip(qy.iter_mut()).zip(&ph[..n]) {
                *gz += fz * ph;
                *gy += fy * ph;
            }
        }

        // Rigid body.
        let f_cg = Vector3::new(f_axial, force.y / c.body_mass_kg, force.z / c.body_mass_kg);
        let inertia =
            Matrix3::from_diagonal(&Vector3::new(c.roll_inertia_kg_m2, c.pitch_inertia_kg_m2, c.pitch_inertia_kg_m2));
        let w_dot = if u.on_pad {
            Vector3::zeros()
        } else {
            Vector3::new(
                (moment.x - (w.cross(&(inertia * w))).x) / c.roll_inertia_kg_m2,
                (moment.y - (w.cross(&(inertia * w))).y) / c.pitch_inertia_kg_m2,
                (moment.z - (w.cross(&(inertia * w))).z) / c.pitch_inertia_kg_m2,
            )
        };
        let accel_i = if u.on_pad {
            if self.environment.rotating_earth {
                Vector3::new(0.0, 0.0, OMEGA_EARTH_RAD_S).cross(&v)
            } else {
                Vector3::zeros()
            }
        } else {
            q * f_cg + gravity(self.environment.gravity, &r)
        };
        dx[0..3].copy_from_slice(v.as_slice());
        dx[3..6].copy_from_slice(accel_i.as_slice());
        let qd = q.quaternion() * Quaternion::new(0.0, w.x, w.y, w.z) * 0.5;
        dx[6] = qd.w;
        dx[7] = qd.i;
        dx[8] = qd.j;
        dx[9] = qd.k;
        dx[10..13].copy_from_slice(w_dot.as_slice());
        out.specific_force = f_cg;
        out.angular_accel = w_dot;

        // Bending.
        let mut eta_ddot = [[0.0; MAX_MODES]; 2];
        for (plane, generalized) in [&*qz, &*qy].into_iter().enumerate() {
            for k in 0..n {
                let (om, z) = (c.omega_rad_s[k], c.damping[k]);
                let acc = generalized[k] - 2.0 * z * om * eta_dot[plane][k] - om * om * eta[plane][k];
                eta_ddot[plane][k] = acc;
                dx[l.eta(plane) + k] = eta_dot[plane][k];
                dx[l.eta_dot(plane) + k] = acc;
            }
        }

        // Pendulum bobs: driven by the lateral specific force of the body point at the bob.
        let pendulums = c.pendulums.iter().zip(x[slosh.clone()].chunks_exact(4)).zip(dx[slosh].chunks_exact_mut(4));
        for (((p, y), d), ph) in pendulums.zip(bobs.chunks_exact(2 * n)) {
            if p.mass_kg <= 0.0 {
                d.fill(0.0);
                continue;
            }
            let xi = x_cg - p.bob_station_m;
            let ph = &ph[n..];
            let f_z = f_cg.z - w_dot.y * xi + w.x * w.z * xi + dot(ph, &eta_ddot[0][..n]);
            let f_y = f_cg.y + w_dot.z * xi + w.x * w.y * xi + dot(ph, &eta_ddot[1][..n]);
            let spring = [d[1], d[3]];
            d[0] = y[1];
            d[1] = -spring[0] / p.mass_kg - f_z;
            d[2] = y[3];
            d[3] = -spring[1] / p.mass_kg - f_y;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use crate::Model;
    use crate::baseline::Baseline;
    use crate::coefficients::Coefficients;
    use crate::scenario::Scenario;
    use crate::sim::Simulation;

    /// The derivative compiled for a mode count and the general code are the same arithmetic:
    /// on the example flown to 60 s with every state disturbed, their derivatives and outputs
    /// agree bit for bit, for a specialized count and one that is not.
    #[test]
    fn the_derivative_for_a_mode_count_is_the_general_one_bit_for_bit() {
        let v = crate::example_vehicle();
        let model = Model::new(&v);
        for modes in [3, 4, 7] {
            let co = Coefficients::new(&model, modes).unwrap();
            let mut scenario = Scenario::nominal(&model, 61.0);
            scenario.sensor_noise = false;
            let mut controller = Baseline::new(&model, &co, scenario.controller_period_us as f64 * 1e-6);
            let mut sim = Simulation::new(&model, &co, scenario);
            sim.advance_to(60_000_000, &mut controller, None);
            sim.prepare();
            // Every state moved off the flight a little (the quaternion's norm does not matter).
            let x: Vec<f64> = sim.state.iter().enumerate().map(|(i, v)| v + 1e-3 * ((i as f64) * 0.7).sin()).collect();
            let (d, c, u) = (&sim.dynamics, &sim.sample, &sim.inputs);
            let (mut general, mut specialized) = (vec![0.0; x.len()], vec![0.0; x.len()]);
            let out_general = d.derivative_with::<0>(c, u, &x, &mut general);
            let out_specialized = d.derivative(c, u, &x, &mut specialized);
            assert!(general.iter().any(|v| *v != 0.0));
            let bits = |v: &[f64]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&general), bits(&specialized), "{modes} modes");
            assert_eq!(out_general, out_specialized, "{modes} modes");
        }
    }
}
