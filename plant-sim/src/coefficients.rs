//! The time-varying coefficients of the flying vehicle, precomputed on a flight-time grid.
//!
//! The 6-DOF simulation needs, at every step, the body's mass properties, the bending modes
//! (frequency, damping, and shape and slope at the stations where forces act or sensors sit),
//! the slosh pendulums and the distributed aerodynamics projected on the modes. All come from
//! `Model` at grid times (1 s steps within each stage, plus both sides of each separation), with
//! the modes tracked so that interpolating linearly between neighbouring grid times is
//! meaningful. The body is the beam: mass, centre and pitch inertia are taken from its mass matrix
//! (structure, point masses, engines and the non-sloshing liquid), so the modes are exactly
//! orthogonal to its rigid motions (mean axes); the pendulum bobs are separate bodies.
//!
//! Aerodynamics: the strip load `q S (c_n dx)_i alpha_i` with alpha_i linear in the states
//! (seed eq. 14) makes every force, moment and generalized force a bilinear form in the strip
//! values; the strip sums of `c_n`, `c_n x`, `c_n x^2`, `c_n phi_k`, `c_n x phi_k`, `c_n phi'_k`,
//! `c_n x phi'_k`, `c_n phi_k phi_l` and `c_n phi_k phi'_l` are therefore precomputed, which is
//! exactly the strip sum for a wind that varies linearly along the body. For a tabulated c_n the
//! sums are kept per Mach column and interpolated in Mach (c_n is linear in Mach between them).

use crate::aero::Strip;
use crate::error::ModelError;
use crate::interp;
use crate::model::{ModeHistory, Model};
use crate::modes::ModeSet;
use crate::vehicle::Vehicle;
use rayon::prelude::*;

/// Strip sums of one c_n distribution (see module doc), N modes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AeroSums {
    pub s0: f64,
    pub s1: f64,
    pub s2: f64,
    pub p: Vec<f64>,
    pub px: Vec<f64>,
    pub d: Vec<f64>,
    pub dx: Vec<f64>,
    /// `w[k * n + l] = sum c_n phi_k phi_l`.
    pub w: Vec<f64>,
    /// `wd[k * n + l] = sum c_n phi_k phi'_l`.
    pub wd: Vec<f64>,
    /// The same sums over the strips forward of each bending-moment cut, weighted by their arm
    /// (`loads::aero_cut_stride` per cut).
    pub cuts: Vec<f64>,
}

/// One slosh pendulum (both planes have the same one).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PendulumData {
    pub mass_kg: f64,
    pub hinge_station_m: f64,
    pub bob_station_m: f64,
    /// omega^2 / g*: 1/L, times the square of a measured-frequency correction.
    pub omega2_per_g: f64,
    pub damping: f64,
}

/// Everything the dynamics needs at one grid time. Arrays with modes are indexed
/// `[point * modes + k]`; points are every engine's gimbal, then each pendulum's hinge and bob,
/// then every sensor (see `Coefficients::point`). Parts that have left the vehicle keep their
/// slot with zero mass or thrust.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sample {
    pub time_s: f64,
    pub body_mass_kg: f64,
    pub total_mass_kg: f64,
    pub cg_station_m: f64,
    pub pitch_inertia_kg_m2: f64,
    pub roll_inertia_kg_m2: f64,
    pub omega_rad_s: Vec<f64>,
    pub damping: Vec<f64>,
    pub phi: Vec<f64>,
    pub slope: Vec<f64>,
    pub pendulums: Vec<PendulumData>,
    /// The bending-moment cuts' inertia sums (`loads::cut_stride` per cut).
    pub cuts: Vec<f64>,
    /// One per Mach breakpoint (a single one for slender-body theory); in a sample interpolated
    /// by [`Coefficients::at`], empty (the sums at the flight's Mach number go to its caller).
    pub aero: Vec<AeroSums>,
}

/// `x + f (y - x)`.
fn mix(x: f64, y: f64, f: f64) -> f64 {
    x + f * (y - x)
}

/// `x + f (y - x)` elementwise into `out`, reusing its buffer (sized once: a flight calls this
/// every step, and a plain loop over equal lengths is what the compiler vectorizes).
fn mix_vec(x: &[f64], y: &[f64], f: f64, out: &mut Vec<f64>) {
    out.resize(x.len(), 0.0);
    for ((o, p), q) in out.iter_mut().zip(x).zip(y) {
        *o = p + f * (q - p);
    }
}

impl AeroSums {
    /// `sum w_i c_i` into `out`, reusing its buffers: the bilinear blend in time and Mach.
    fn weighted_into(c: [&Self; 4], w: [f64; 4], out: &mut Self) {
        let sum = |a: f64, b: f64, c: f64, d: f64| w[0] * a + w[1] * b + w[2] * c + w[3] * d;
        out.s0 = sum(c[0].s0, c[1].s0, c[2].s0, c[3].s0);
        out.s1 = sum(c[0].s1, c[1].s1, c[2].s1, c[3].s1);
        out.s2 = sum(c[0].s2, c[1].s2, c[2].s2, c[3].s2);
        let vec = |x: [&[f64]; 4], o: &mut Vec<f64>| {
            o.resize(x[0].len(), 0.0);
            for ((((o, a), b), c), d) in o.iter_mut().zip(x[0]).zip(x[1]).zip(x[2]).zip(x[3]) {
                *o = sum(*a, *b, *c, *d);
            }
        };
        vec([&c[0].p, &c[1].p, &c[2].p, &c[3].p], &mut out.p);
        vec([&c[0].px, &c[1].px, &c[2].px, &c[3].px], &mut out.px);
        vec([&c[0].d, &c[1].d, &c[2].d, &c[3].d], &mut out.d);
        vec([&c[0].dx, &c[1].dx, &c[2].dx, &c[3].dx], &mut out.dx);
        vec([&c[0].w, &c[1].w, &c[2].w, &c[3].w], &mut out.w);
        vec([&c[0].wd, &c[1].wd, &c[2].wd, &c[3].wd], &mut out.wd);
        vec([&c[0].cuts, &c[1].cuts, &c[2].cuts, &c[3].cuts], &mut out.cuts);
    }
}

impl Sample {
    /// `self + f (other - self)`, elementwise (both from the same stage).
    fn blend_into(&self, other: &Self, f: f64, out: &mut Self) {
        let mix = |a: f64, b: f64| mix(a, b, f);
        let mix_vec = |a: &[f64], b: &[f64], o: &mut Vec<f64>| mix_vec(a, b, f, o);
        out.time_s = mix(self.time_s, other.time_s);
        out.body_mass_kg = mix(self.body_mass_kg, other.body_mass_kg);
        out.total_mass_kg = mix(self.total_mass_kg, other.total_mass_kg);
        out.cg_station_m = mix(self.cg_station_m, other.cg_station_m);
        out.pitch_inertia_kg_m2 = mix(self.pitch_inertia_kg_m2, other.pitch_inertia_kg_m2);
        out.roll_inertia_kg_m2 = mix(self.roll_inertia_kg_m2, other.roll_inertia_kg_m2);
        mix_vec(&self.omega_rad_s, &other.omega_rad_s, &mut out.omega_rad_s);
        mix_vec(&self.damping, &other.damping, &mut out.damping);
        mix_vec(&self.phi, &other.phi, &mut out.phi);
        mix_vec(&self.slope, &other.slope, &mut out.slope);
        mix_vec(&self.cuts, &other.cuts, &mut out.cuts);
        out.pendulums.resize(self.pendulums.len(), PendulumData::default());
        for ((o, a), b) in out.pendulums.iter_mut().zip(&self.pendulums).zip(&other.pendulums) {
            *o = PendulumData {
                mass_kg: mix(a.mass_kg, b.mass_kg),
                hinge_station_m: mix(a.hinge_station_m, b.hinge_station_m),
                bob_station_m: mix(a.bob_station_m, b.bob_station_m),
                omega2_per_g: mix(a.omega2_per_g, b.omega2_per_g),
                damping: mix(a.damping, b.damping),
            };
        }
    }
}

/// The grid of samples of one vehicle.
#[derive(Debug, Clone)]
pub struct Coefficients {
    pub modes: usize,
    /// Mach breakpoints of `Sample::aero` (`[0]` for slender-body theory).
    pub machs: Vec<f64>,
    /// Per stage: its samples in time order.
    pub stages: Vec<Vec<Sample>>,
    /// Flight times at which each later stage starts.
    pub stage_starts_s: Vec<f64>,
    /// (tank, harmonic) of every pendulum slot: those of lift-off, when every tank is attached.
    pub pendulum_labels: Vec<(String, usize)>,
    pub engine_count: usize,
    pub sensor_count: usize,
    /// Stations of the vehicle's vortex loads, in their order.
    pub vortex_stations_m: Vec<f64>,
}

/// Which station a point index of `Sample::phi` stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Point {
    Gimbal(usize),
    Hinge(usize),
    Bob(usize),
    Sensor(usize),
    /// A vortex load's station.
    Vortex(usize),
}

/// Grid step within a stage.
pub const GRID_STEP_S: f64 = 1.0;

/// The tracked bending modes of every stage at the grid times: the costly part of
/// [`Coefficients::new`] (an eigen-solution per grid time). A campaign of dispersed flights
/// solves it once and builds each dispersed vehicle's coefficients from it
/// ([`Coefficients::from_modes`]): the dispersions scale frequencies and move the aerodynamics,
/// they do not change the shapes.
#[derive(Debug, Clone)]
pub struct ModeGrid {
    pub modes: usize,
    /// Flight times at which each later stage starts.
    pub stage_starts_s: Vec<f64>,
    /// Per stage: its grid times and their tracked modes.
    pub stages: Vec<ModeHistory>,
}

impl ModeGrid {
    /// The grid of a vehicle: 1 s steps within each stage and both sides of each separation.
    pub fn new(model: &Model, modes: usize) -> Result<Self, ModelError> {
        Self::until(model, modes, model.vehicle.end_time_s())
    }

    /// The grid of the stages that fly before `end_s`, each whole (a flight that ends there
    /// needs no more: a campaign of first-stage flights solves and disperses a third of it).
    pub fn until(model: &Model, modes: usize, end_s: f64) -> Result<Self, ModelError> {
        let v = model.vehicle;
        let end = v.end_time_s();
        let separations: Vec<f64> =
            v.spec.stages.iter().filter_map(|s| s.separation_time_s).filter(|&t| t < end).collect();
        let mut bounds = vec![0.0];
        bounds.extend(&separations);
        bounds.push(end);
        let mut stages = Vec::new();
        // The first stage always, also when it flies no time (a static vehicle's grid).
        for w in bounds.windows(2).enumerate().filter(|(k, w)| *k == 0 || w[0] < end_s).map(|(_, w)| w) {
            let (t0, t1) = (w[0], w[1]);
            // Just before the next separation, still this stage.
            let last = if t1 < end { t1 - 1e-6 } else { t1 };
            let steps = ((last - t0) / GRID_STEP_S).ceil().max(1.0) as usize;
            let times: Vec<f64> =
                (0..=steps).map(|i| if i == steps { last } else { t0 + GRID_STEP_S * i as f64 }).collect();
            stages.push(model.modes(&times, modes)?);
        }
        let stage_starts_s = separations.into_iter().filter(|&t| t < end_s).collect();
        Ok(Self { modes, stage_starts_s, stages })
    }
}

impl Coefficients {
    /// Precomputes the samples with `modes` bending modes per plane.
    pub fn new(model: &Model, modes: usize) -> Result<Self, ModelError> {
        Ok(Self::from_modes(model, &ModeGrid::new(model, modes)?))
    }

    /// The samples of `model` on the modes of `grid` (solved for the same vehicle's structure).
    pub fn from_modes(model: &Model, grid: &ModeGrid) -> Self {
        let v = model.vehicle;
        let machs = match &v.cn_table {
            Some(t) => {
                let mut m: Vec<f64> = t.names().iter().filter_map(|n| n.strip_prefix("mach_")?.parse().ok()).collect();
                m.sort_by(f64::total_cmp);
                m
            }
            None => vec![0.0],
        };
        let pendulum_labels: Vec<(String, usize)> = model
            .slosh(0.0)
            .iter()
            .flat_map(|s| s.pendulums.iter().map(|p| (s.tank.clone(), p.harmonic)).collect::<Vec<_>>())
            .collect();
        let mut out = Self {
            modes: grid.modes,
            machs,
            stages: Vec::new(),
            stage_starts_s: grid.stage_starts_s.clone(),
            pendulum_labels,
            engine_count: v.spec.engines.len(),
            sensor_count: v.spec.sensors.len(),
            vortex_stations_m: v.spec.aero.vortex_loads.iter().map(|l| l.station_m).collect(),
        };
        for history in &grid.stages {
            let strips = out.stage_strips(model, history);
            // Each grid time on its own, in parallel (collected in order).
            let samples = (0..history.times_s.len())
                .into_par_iter()
                .map(|i| {
                    let t = history.times_s[i];
                    sample(model, &strips, t, &history.sets[i], &history.damping[i], &out.pendulum_labels)
                })
                .collect();
            out.stages.push(samples);
        }
        out
    }

    /// These coefficients with the aerodynamics of `model`, the same vehicle on the same `grid`
    /// with another `aero_error`: the strip sums again, everything else kept. This is what a
    /// dispersed vehicle costs a campaign's run (the body, the pendulums and the mode values at
    /// the stations are the nominal vehicle's), and the result is bit for bit `from_modes`'.
    pub fn with_aerodynamics_of(&self, model: &Model, grid: &ModeGrid) -> Self {
        let mut out = self.clone();
        for (samples, history) in out.stages.iter_mut().zip(&grid.stages) {
            let strips = self.stage_strips(model, history);
            samples.par_iter_mut().zip(&history.sets).for_each(|(sample, set)| {
                sample.aero = aero_columns(set, &strips, &sample.cuts);
            });
        }
        out
    }

    /// The strips of a stage per Mach breakpoint: they change with the stage's length only.
    fn stage_strips(&self, model: &Model, history: &ModeHistory) -> Vec<Vec<Strip>> {
        let t0 = history.times_s[0];
        self.machs.iter().map(|&mach| model.strips(t0, mach)).collect()
    }

    /// Index of a point in `Sample::phi` / `Sample::slope` (times `modes`).
    pub fn point(&self, p: Point) -> usize {
        let pendulums = self.pendulum_labels.len();
        match p {
            Point::Gimbal(e) => e,
            Point::Hinge(j) => self.engine_count + 2 * j,
            Point::Bob(j) => self.engine_count + 2 * j + 1,
            Point::Sensor(s) => self.engine_count + 2 * pendulums + s,
            Point::Vortex(i) => self.engine_count + 2 * pendulums + self.sensor_count + i,
        }
    }

    /// Stage index flying at time t.
    pub fn stage_at(&self, t_s: f64) -> usize {
        self.stage_starts_s.iter().filter(|&&s| t_s >= s).count()
    }

    /// Interpolates the coefficients at t into `out` (reusing its buffers).
    pub fn at(&self, t_s: f64, mach: f64, out: &mut Sample, aero: &mut AeroSums) {
        self.in_stage(self.stage_at(t_s), t_s, mach, out, aero);
    }

    /// The same within one stage's samples, its last held after its end: a plant step that
    /// ends past a separation flies the attached vehicle to its end.
    pub fn in_stage(&self, stage: usize, t_s: f64, mach: f64, out: &mut Sample, aero: &mut AeroSums) {
        let samples = &self.stages[stage];
        let i = samples.partition_point(|s| s.time_s <= t_s).saturating_sub(1).min(samples.len().saturating_sub(2));
        let (a, b) = (&samples[i], &samples[(i + 1).min(samples.len() - 1)]);
        let span = b.time_s - a.time_s;
        let f = if span > 0.0 { ((t_s - a.time_s) / span).clamp(0.0, 1.0) } else { 0.0 };
        a.blend_into(b, f, out);
        // Only the two Mach breakpoints around the flight's Mach number are blended.
        let (slot, g) = interp::locate(&self.machs, mach);
        let next = (slot + 1).min(self.machs.len() - 1);
        let corners = [&a.aero[slot], &b.aero[slot], &a.aero[next], &b.aero[next]];
        let weights = [(1.0 - f) * (1.0 - g), f * (1.0 - g), (1.0 - f) * g, f * g];
        AeroSums::weighted_into(corners, weights, aero);
    }
}

/// Stations where the dynamics needs mode values, in the order of `Sample::phi`.
fn points(v: &Vehicle, pendulums: &[PendulumData]) -> Vec<f64> {
    let mut x: Vec<f64> = v.spec.engines.iter().map(|e| e.gimbal_station_m).collect();
    for p in pendulums {
        x.push(p.hinge_station_m);
        x.push(p.bob_station_m);
    }
    x.extend(v.spec.sensors.iter().map(|s| s.station_m));
    x.extend(v.spec.aero.vortex_loads.iter().map(|l| l.station_m));
    x
}

fn sample(
    model: &Model,
    strips: &[Vec<Strip>],
    t_s: f64,
    set: &ModeSet,
    damping: &[f64],
    labels: &[(String, usize)],
) -> Sample {
    let v = model.vehicle;
    let beam = &set.beam;
    let n = set.modes.len();
    // Body mass properties from the beam's own mass matrix.
    let (mass, cg, pitch_inertia) = beam.rigid_properties();
    let full = model.mass(t_s);
    let roll = roll_inertia(model, t_s).max(1e-6 * pitch_inertia);
    // Slosh pendulums, with measured-frequency ratios.
    let g = model.flight(t_s).axial_accel_m_s2;
    let tanks = model.slosh(t_s);
    let pendulums: Vec<PendulumData> = labels
        .iter()
        .map(|(tank, h)| {
            let p = tanks.iter().find(|s| &s.tank == tank).and_then(|s| s.pendulums.iter().find(|p| p.harmonic == *h));
            p.map_or_else(PendulumData::default, |p| PendulumData {
                mass_kg: p.mass_kg,
                hinge_station_m: p.hinge_station_m,
                bob_station_m: p.bob_station_m,
                omega2_per_g: if g > 0.0 && p.omega_rad_s > 0.0 { p.omega_rad_s.powi(2) / g } else { 1.0 / p.length_m },
                damping: p.damping,
            })
        })
        .collect();
    let stations = points(v, &pendulums);
    let mut phi = Vec::with_capacity(stations.len() * n);
    let mut slope = Vec::with_capacity(stations.len() * n);
    for &x in &stations {
        let at = beam.shape_at(x);
        for m in &set.modes {
            let (w, s) = at.of(&m.dofs);
            phi.push(w);
            slope.push(s);
        }
    }
    let cut_stations: Vec<f64> = v.spec.limits.bending_moment.iter().map(|b| b.station_m).collect();
    let cuts = crate::loads::inertia_sums(beam, &set.modes, &cut_stations);
    let aero = aero_columns(set, strips, &cuts);
    Sample {
        time_s: t_s,
        body_mass_kg: mass,
        total_mass_kg: full.mass_kg,
        cg_station_m: cg,
        pitch_inertia_kg_m2: pitch_inertia,
        roll_inertia_kg_m2: roll,
        omega_rad_s: set.modes.iter().map(|m| m.omega_rad_s).collect(),
        damping: damping.to_vec(),
        phi,
        slope,
        pendulums,
        cuts,
        aero,
    }
}

/// The strip sums of every Mach column of `strips` on the modes of `set`, with the bending-moment
/// cuts' sums for the cuts' inertia sums `cuts`.
fn aero_columns(set: &ModeSet, strips: &[Vec<Strip>], cuts: &[f64]) -> Vec<AeroSums> {
    let n = set.modes.len();
    // Mode values at the strip centres, shared by every Mach column on the same strips.
    let values_at = |column: &[Strip]| -> Vec<(f64, Vec<(f64, f64)>)> {
        column
            .iter()
            .map(|s| {
                let at = set.beam.shape_at(s.x_center_m);
                (s.x_center_m, set.modes.iter().map(|m| at.of(&m.dofs)).collect())
            })
            .collect()
    };
    let mut at_strips = Vec::new();
    strips
        .iter()
        .map(|column| {
            let same = at_strips.len() == column.len()
                && column.iter().zip(&at_strips).all(|(s, (x, _)): (&Strip, &(f64, _))| s.x_center_m == *x);
            if !same {
                at_strips = values_at(column);
            }
            AeroSums { cuts: crate::loads::aero_sums(cuts, n, column, &at_strips), ..aero_sums(n, column, &at_strips) }
        })
        .collect()
}

/// The strip sums of one column; `at_strips[i].1` holds the modes' (value, slope) at strip i.
fn aero_sums(n: usize, strips: &[Strip], at_strips: &[(f64, Vec<(f64, f64)>)]) -> AeroSums {
    let mut s = AeroSums {
        p: vec![0.0; n],
        px: vec![0.0; n],
        d: vec![0.0; n],
        dx: vec![0.0; n],
        w: vec![0.0; n * n],
        wd: vec![0.0; n * n],
        ..AeroSums::default()
    };
    for (strip, (_, values)) in strips.iter().zip(at_strips) {
        let (c, x) = (strip.cn_alpha_dx, strip.x_center_m);
        s.s0 += c;
        s.s1 += c * x;
        s.s2 += c * x * x;
        for (k, &(pk, dk)) in values.iter().enumerate() {
            s.p[k] += c * pk;
            s.px[k] += c * x * pk;
            s.d[k] += c * dk;
            s.dx[k] += c * x * dk;
            for (l, &(pl, dl)) in values.iter().enumerate() {
                s.w[k * n + l] += c * pk * pl;
                s.wd[k * n + l] += c * pk * dl;
            }
        }
    }
    s
}

/// Roll inertia estimate: structure as thin shells at the body radius, liquids as solid
/// cylinders `m R^2 / 2`, point masses and engines on the axis.
fn roll_inertia(model: &Model, t_s: f64) -> f64 {
    let v = model.vehicle;
    let Some(body) = &v.body else { return 0.0 };
    let xs = v.structure.column("x_m");
    let mp = v.structure.column("mass_per_length_kg_m");
    let x_aft = v.aft_station_at_m(t_s);
    let count = 400;
    let dx = (x_aft - xs[0]) / f64::from(count);
    let shell: f64 = (0..count)
        .map(|i| {
            let x = xs[0] + (f64::from(i) + 0.5) * dx;
            crate::interp::linear(xs, mp, x) * body.radius_m(x).powi(2) * dx
        })
        .sum();
    let liquids: f64 = model
        .slosh(t_s)
        .iter()
        .filter_map(|s| {
            v.spec.tanks.iter().find(|t| t.name == s.tank).map(|t| 0.5 * s.liquid_mass_kg * t.radius_m * t.radius_m)
        })
        .sum();
    shell + liquids
}
