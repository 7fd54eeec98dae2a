//! Cross-check against the sibling crate's exact maximizer `acld_direct::EigenMaximizer`.

mod common;

use acld_direct::EigenMaximizer;
use acld_iterative::Newton;
use common::*;

#[test]
fn agrees_with_acld_direct_eigen_maximizer() {
    let mut rng = Rng::new(4242);
    let (newton, eigen) = (Newton::default(), EigenMaximizer::general());
    let (mut worst_e, mut worst_v) = (0.0f64, 0.0f64);
    for trial in 0..60 {
        let n = 1 + trial % 4;
        let v_scale = [1e-2, 1.0, 1e3][trial % 3];
        let (a, b) = random_pencil(&mut rng, n, 12, v_scale, 1e-12, 1e-12);
        let p = problem(a, b);
        let s = newton
            .solve_case(&p)
            .unwrap_or_else(|e| panic!("newton {trial}: {e}"));
        let d = eigen
            .solve_case(&p)
            .unwrap_or_else(|e| panic!("eigen {trial}: {e}"));
        let de = (s.loss_factor - d.loss_factor).abs() / d.loss_factor;
        let dv = rel_diff(&s.voltages, &d.voltages);
        assert!(de < 1e-8, "trial {trial}: eta rel diff {de:e}");
        assert!(dv < 1e-6, "trial {trial}: V rel diff {dv:e}");
        worst_e = worst_e.max(de);
        worst_v = worst_v.max(dv);
    }
    println!("vs acld-direct EigenMaximizer: worst rel diff eta {worst_e:.2e}, V {worst_v:.2e}");
}
