//! Interconnections of state-space models: series and parallel (block-diagonal) connection, so
//! that controllers and loops are built as models the rest of the toolbox (poles, frequency
//! response, margins) analyses unchanged.

use super::{Lti, LtiError};
use nalgebra::DMatrix;

/// `second` after `first` (the outputs of `first` drive the inputs of `second`); states
/// `[x_first; x_second]`.
pub fn series(first: &Lti, second: &Lti) -> Result<Lti, LtiError> {
    if first.c.nrows() != second.b.ncols() {
        return Err(LtiError::Unsupported(format!(
            "series connection: {} outputs feed {} inputs",
            first.c.nrows(),
            second.b.ncols()
        )));
    }
    if first.dt != second.dt {
        return Err(LtiError::Unsupported("series connection of models with different sample times".into()));
    }
    let (n1, n2, m) = (first.order(), second.order(), first.b.ncols());
    let p = second.c.nrows();
    let mut a = DMatrix::zeros(n1 + n2, n1 + n2);
    a.view_mut((0, 0), (n1, n1)).copy_from(&first.a);
    a.view_mut((n1, 0), (n2, n1)).copy_from(&(&second.b * &first.c));
    a.view_mut((n1, n1), (n2, n2)).copy_from(&second.a);
    let mut b = DMatrix::zeros(n1 + n2, m);
    b.view_mut((0, 0), (n1, m)).copy_from(&first.b);
    b.view_mut((n1, 0), (n2, m)).copy_from(&(&second.b * &first.d));
    let mut c = DMatrix::zeros(p, n1 + n2);
    c.view_mut((0, 0), (p, n1)).copy_from(&(&second.d * &first.c));
    c.view_mut((0, n1), (p, n2)).copy_from(&second.c);
    Ok(Lti {
        a,
        b,
        c,
        d: &second.d * &first.d,
        dt: first.dt,
        states: first.states.iter().chain(&second.states).cloned().collect(),
        inputs: first.inputs.clone(),
        outputs: second.outputs.clone(),
    })
}

/// Independent channels side by side: inputs, outputs and states concatenated.
pub fn diag(blocks: &[Lti]) -> Lti {
    let n: usize = blocks.iter().map(Lti::order).sum();
    let m: usize = blocks.iter().map(|s| s.b.ncols()).sum();
    let p: usize = blocks.iter().map(|s| s.c.nrows()).sum();
    let (mut a, mut b, mut c, mut d) =
        (DMatrix::zeros(n, n), DMatrix::zeros(n, m), DMatrix::zeros(p, n), DMatrix::zeros(p, m));
    let (mut i, mut j, mut k) = (0, 0, 0);
    for s in blocks {
        let (ni, mi, pi) = (s.order(), s.b.ncols(), s.c.nrows());
        a.view_mut((i, i), (ni, ni)).copy_from(&s.a);
        b.view_mut((i, j), (ni, mi)).copy_from(&s.b);
        c.view_mut((k, i), (pi, ni)).copy_from(&s.c);
        d.view_mut((k, j), (pi, mi)).copy_from(&s.d);
        (i, j, k) = (i + ni, j + mi, k + pi);
    }
    Lti {
        a,
        b,
        c,
        d,
        dt: blocks.first().and_then(|s| s.dt),
        states: blocks.iter().flat_map(|s| s.states.iter().cloned()).collect(),
        inputs: blocks.iter().flat_map(|s| s.inputs.iter().cloned()).collect(),
        outputs: blocks.iter().flat_map(|s| s.outputs.iter().cloned()).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::freqresp::Evaluator;

    #[test]
    fn series_multiplies_responses() {
        let g = Lti::from_tf(&[1.0], &[1.0, 1.0], None).unwrap();
        let h = Lti::from_tf(&[2.0, 0.0], &[1.0, 3.0], None).unwrap();
        let gh = series(&g, &h).unwrap();
        let (mut eg, mut eh, mut e) = (Evaluator::new(&g), Evaluator::new(&h), Evaluator::new(&gh));
        for w in [0.1, 1.0, 7.0] {
            let s = e.point(w);
            let want = eg.at(s).unwrap()[(0, 0)] * eh.at(s).unwrap()[(0, 0)];
            assert!((e.at(s).unwrap()[(0, 0)] - want).norm() < 1e-13);
        }
        let two = diag(&[g.clone(), h.clone()]);
        assert_eq!((two.order(), two.b.ncols(), two.c.nrows()), (2, 2, 2));
    }
}
