//! Eigenvalues of the real closed-loop state matrix, sequentially: faer's real
//! Hessenberg reduction and multishift QR (no complex arithmetic), on the calling
//! thread. The library's default dispatches to rayon, whose wake-ups cost more than
//! the work at a few hundred states and stall the caller on a loaded machine.

use crate::error::{ControlError, Result};
use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{evd_real, evd_scratch, ComputeEigenvectors};
use faer::{Mat, Par};
use num_complex::Complex64 as c64;

fn failed() -> ControlError {
    ControlError::Numerical {
        what: "eigenvalues of the closed-loop state matrix (faer, real nonsymmetric)".into(),
    }
}

/// The eigenvalues of `a`, and with `vectors` its right eigenvectors as complex columns
/// (the conjugate of a pair's vector beside it, as faer's `Eigen` gives them).
pub(crate) fn real_eigen(a: &Mat<f64>, vectors: bool) -> Result<(Vec<c64>, Option<Mat<c64>>)> {
    let n = a.nrows();
    let (mut s_re, mut s_im) = (Diag::<f64>::zeros(n), Diag::<f64>::zeros(n));
    let mut u = vectors.then(|| Mat::<f64>::zeros(n, n));
    let want = if vectors {
        ComputeEigenvectors::Yes
    } else {
        ComputeEigenvectors::No
    };
    let mut buf = MemBuffer::new(evd_scratch::<f64>(
        n,
        ComputeEigenvectors::No,
        want,
        Par::Seq,
        Default::default(),
    ));
    evd_real(
        a.as_ref(),
        s_re.as_mut(),
        s_im.as_mut(),
        None,
        u.as_mut().map(|u| u.as_mut()),
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|_| failed())?;
    let (re, im) = (s_re.column_vector(), s_im.column_vector());
    let values: Vec<c64> = (0..n).map(|j| c64::new(re[j], im[j])).collect();
    let vecs = u.map(|u| {
        let mut c = Mat::<c64>::zeros(n, n);
        let mut j = 0;
        while j < n {
            if im[j] == 0.0 || j + 1 == n {
                for i in 0..n {
                    c[(i, j)] = c64::new(u[(i, j)], 0.0);
                }
                j += 1;
            } else {
                for i in 0..n {
                    c[(i, j)] = c64::new(u[(i, j)], u[(i, j + 1)]);
                    c[(i, j + 1)] = c64::new(u[(i, j)], -u[(i, j + 1)]);
                }
                j += 2;
            }
        }
        c
    });
    if values
        .iter()
        .any(|l| !(l.re.is_finite() && l.im.is_finite()))
    {
        return Err(failed());
    }
    Ok((values, vecs))
}
