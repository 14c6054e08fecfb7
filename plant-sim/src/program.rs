//! The attitude program: the elevation of the body axis above the launch horizontal at each
//! second of the flight, from the vehicle's pitch program along the point-mass ascent.
//!
//! The baseline controller and the gain-scheduled tables fly it; the simulation measures the
//! attitude error of a flight against it.

use crate::ascent::pitch_rad;
use crate::interp;
use crate::model::Model;
use nalgebra::{UnitQuaternion, Vector3};

#[derive(Debug, Clone)]
pub struct AttitudeProgram {
    /// Flight times, s (every second from lift-off to the vehicle's end time).
    pub times_s: Vec<f64>,
    pub elevation_rad: Vec<f64>,
}

impl AttitudeProgram {
    pub fn new(model: &Model) -> Self {
        let v = model.vehicle;
        let end = v.end_time_s().max(1.0);
        let times_s: Vec<f64> = (0..=end.ceil() as usize).map(|i| (i as f64).min(end)).collect();
        let elevation_rad = times_s
            .iter()
            .map(|&t| {
                let flight = model.flight(t);
                pitch_rad(v, t, flight.flight_path_deg.to_radians()) - flight.downrange_angle_rad
            })
            .collect();
        Self { times_s, elevation_rad }
    }

    /// The commanded attitude in the launch frame at t (a rotation about the pitch axis).
    pub fn reference(&self, t_s: f64) -> UnitQuaternion<f64> {
        let elevation = interp::linear(&self.times_s, &self.elevation_rad, t_s);
        UnitQuaternion::from_scaled_axis(Vector3::new(0.0, elevation - std::f64::consts::FRAC_PI_2, 0.0))
    }
}
