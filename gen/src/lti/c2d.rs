//! Exact zero-order-hold discretization, with an optional input delay of whole samples.
//!
//! `[Ad Bd; 0 I] = exp([A B; 0 0] dt)` (Van Loan 1978), C and D unchanged. A delay of K samples
//! on every input appends K states per input (a shift register between the held input and the
//! plant, whose feedthrough D then reads the oldest slot), which is how the computational delay of
//! a controller enters the loop it closes.

use super::{Lti, LtiError};
use nalgebra::DMatrix;

/// ZOH discretization of a continuous model at `dt`, with `delay_samples` of input delay.
pub fn c2d(sys: &Lti, dt: f64, delay_samples: usize) -> Result<Lti, LtiError> {
    if sys.dt.is_some() {
        return Err(LtiError::Unsupported("the model is already discrete".into()));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(LtiError::Field { field: "--dt".into(), reason: format!("{dt} must be a positive sample time") });
    }
    let (n, m) = (sys.order(), sys.b.ncols());
    let mut big = DMatrix::zeros(n + m, n + m);
    big.view_mut((0, 0), (n, n)).copy_from(&(&sys.a * dt));
    big.view_mut((0, n), (n, m)).copy_from(&(&sys.b * dt));
    let e = big.exp();
    let ad = e.view((0, 0), (n, n)).into_owned();
    let bd = e.view((0, n), (n, m)).into_owned();
    let mut out = Lti {
        a: ad,
        b: bd,
        c: sys.c.clone(),
        d: sys.d.clone(),
        dt: Some(dt),
        states: sys.states.clone(),
        inputs: sys.inputs.clone(),
        outputs: sys.outputs.clone(),
    };
    if delay_samples > 0 {
        let k = delay_samples * m;
        let total = n + k;
        let mut a = DMatrix::zeros(total, total);
        let mut b = DMatrix::zeros(total, m);
        a.view_mut((0, 0), (n, n)).copy_from(&out.a);
        // The plant is driven by the oldest delayed input.
        a.view_mut((0, n + k - m), (n, m)).copy_from(&out.b);
        // Shift register: new input enters the first slot, each slot moves one on.
        b.view_mut((n, 0), (m, m)).copy_from(&DMatrix::identity(m, m));
        for s in 1..delay_samples {
            a.view_mut((n + s * m, n + (s - 1) * m), (m, m)).copy_from(&DMatrix::identity(m, m));
        }
        // The feedthrough sees the delayed input too: it reads the oldest register slot.
        let mut c = DMatrix::zeros(out.c.nrows(), total);
        c.view_mut((0, 0), (out.c.nrows(), n)).copy_from(&out.c);
        c.view_mut((0, n + k - m), (out.c.nrows(), m)).copy_from(&out.d);
        let mut states = out.states.clone();
        for s in 1..=delay_samples {
            for u in &sys.inputs {
                states.push(format!("{u}_delay{s}").into());
            }
        }
        let d = DMatrix::zeros(out.d.nrows(), out.d.ncols());
        out = Lti { a, b, c, d, states, ..out };
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn double_integrator_zoh_is_exact() {
        // x'' = u: Ad = [[1, dt], [0, 1]], Bd = [dt^2/2, dt].
        let sys = Lti::from_json(r#"{"A":[[0,1],[0,0]],"B":[[0],[1]],"C":[[1,0]]}"#).unwrap();
        let d = c2d(&sys, 0.1, 0).unwrap();
        let want_a = [1.0, 0.1, 0.0, 1.0];
        for (g, w) in d.a.transpose().iter().zip(want_a) {
            assert!((g - w).abs() < 1e-14);
        }
        assert!((d.b[(0, 0)] - 0.005).abs() < 1e-15 && (d.b[(1, 0)] - 0.1).abs() < 1e-15);
    }

    #[test]
    fn delayed_feedthrough_arrives_with_the_delay() {
        // y = u (pure feedthrough) delayed by 2 samples: y_k = u_{k-2}.
        let sys = Lti::from_json(r#"{"A":[[-1]],"B":[[0]],"C":[[0]],"D":[[1]]}"#).unwrap();
        let d = c2d(&sys, 0.1, 2).unwrap();
        let mut x = nalgebra::DVector::zeros(3);
        let mut y = Vec::new();
        for k in 0..4 {
            let u = if k == 0 { 1.0 } else { 0.0 };
            y.push((&d.c * &x)[0] + d.d[(0, 0)] * u);
            x = &d.a * &x + &d.b * u;
        }
        assert_eq!(y, vec![0.0, 0.0, 1.0, 0.0]);
    }

    #[test]
    fn delay_adds_a_shift_register() {
        let sys = Lti::from_json(r#"{"A":[[-1]],"B":[[1]],"C":[[1]]}"#).unwrap();
        let d = c2d(&sys, 0.1, 2).unwrap();
        assert_eq!(d.order(), 3);
        // Impulse: the output stays zero for the two delay samples, then responds.
        let mut x = nalgebra::DVector::zeros(3);
        let mut y = Vec::new();
        for k in 0..5 {
            let u = if k == 0 { 1.0 } else { 0.0 };
            y.push((&d.c * &x)[0]);
            x = &d.a * &x + &d.b * u;
        }
        assert_eq!(&y[..3], &[0.0, 0.0, 0.0]);
        assert!(y[3] > 0.0);
    }
}
