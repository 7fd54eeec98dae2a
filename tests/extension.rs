//! How a user extends acld from their own crate: a voltage backend and a
//! viscoelastic model, each plugged in through a trait without touching acld.

use acld::core::control::{
    Capabilities, ControlProblem, ControlSolution, Diagnostics, SolveError, SolveOptions,
    SolveStatus, SolverWorkspace,
};
use acld::core::viscoelastic::{ConstantModulus, ModulusModel, ShearModulus};
use acld::core::{c64, scenarios, Layout, Model, VoltageSolver};
use std::f64::consts::PI;
use std::sync::Arc;

/// A toy backend: coordinate search over |V| and phase for one patch. Slow and
/// approximate, but it shows the whole contract: name, capabilities, a status
/// and diagnostics. A backend writes `solve_supported` only: the trait's `solve`
/// validates the pencil and checks the capabilities first (a typed error for what
/// it cannot do). `ws` is the caller's scratch, kept from point to point: a backend
/// that needs buffers keeps them there (`ws.state::<MyBuffers>()`) instead of
/// allocating per frequency.
struct PolarSearch;

/// PolarSearch's scratch in the caller's workspace: the grid's loss factors.
#[derive(Default)]
struct PolarBuffers {
    grid: Vec<f64>,
}

impl VoltageSolver for PolarSearch {
    fn name(&self) -> &'static str {
        "polar-search"
    }
    fn capabilities(&self) -> Capabilities {
        Capabilities {
            max_patches: Some(1),
            voltage_limits: false,
        }
    }
    fn solve_supported(
        &self,
        problem: &ControlProblem,
        _options: &SolveOptions,
        ws: &mut SolverWorkspace,
    ) -> Result<ControlSolution, SolveError> {
        let mut best = (
            problem.loss_factor(&[c64::new(0.0, 0.0)]),
            c64::new(0.0, 0.0),
        );
        let mut iterations = 0;
        // Coarse polar grid over 8 decades, then shrinking local refinement.
        let grid = &mut ws.state::<PolarBuffers>().grid;
        grid.clear();
        let at = |i: usize, j: usize| {
            c64::from_polar(
                10f64.powf(-4.0 + 8.0 * i as f64 / 399.0),
                2.0 * PI * j as f64 / 90.0,
            )
        };
        for i in 0..400 {
            for j in 0..90 {
                grid.push(problem.loss_factor(&[at(i, j)]));
            }
        }
        for (k, &e) in grid.iter().enumerate() {
            if e > best.0 {
                best = (e, at(k / 90, k % 90));
            }
        }
        let mut step = 0.05 * best.1.norm().max(1e-6);
        while step > 1e-10 * best.1.norm().max(1e-6) {
            iterations += 1;
            let mut moved = false;
            for d in [
                c64::new(step, 0.0),
                c64::new(-step, 0.0),
                c64::new(0.0, step),
                c64::new(0.0, -step),
            ] {
                let e = problem.loss_factor(&[best.1 + d]);
                if e > best.0 {
                    best = (e, best.1 + d);
                    moved = true;
                }
            }
            if !moved {
                step *= 0.5;
            }
        }
        Ok(ControlSolution {
            voltages: vec![best.1],
            loss_factor: best.0,
            status: SolveStatus::AlmostSolved,
            diagnostics: Diagnostics {
                iterations,
                residual: step,
                ..Default::default()
            },
        })
    }
}

#[test]
fn a_user_backend_plugs_in_and_agrees_with_eigen() {
    let model = Model::new(&Layout::new(scenarios::builtin("paper-ss").unwrap()).unwrap()).unwrap();
    // One workspace per thread, reused at every frequency, as the sweep does; the
    // backend is used as the CLI uses it, through `&dyn VoltageSolver`.
    let ours_dyn: &dyn VoltageSolver = &PolarSearch;
    let mut ws = model.workspace();
    for f in [40.0, 63.0, 600.0] {
        model.respond(2.0 * PI * f, &mut ws).unwrap();
        let ours = ws.solve(ours_dyn).unwrap();
        let exact = ws.solve(&acld::direct::EigenMaximizer::new()).unwrap();
        assert!(
            (ours.loss_factor / exact.loss_factor - 1.0).abs() < 1e-9,
            "{f} Hz"
        );
        assert!((ours.voltages[0] - exact.voltages[0]).norm() < 1e-4 * exact.voltages[0].norm());
    }
    // What it cannot do is an error, never a silent fallback.
    let mut s = scenarios::builtin("paper-ss").unwrap();
    s.patches = vec![
        acld::core::Patch::paper(0.1, 0.3),
        acld::core::Patch::paper(0.6, 0.8),
    ];
    let two = Model::new(&Layout::new(s).unwrap())
        .unwrap()
        .control_problem(2.0 * PI * 80.0)
        .unwrap();
    assert!(matches!(
        PolarSearch.solve_once(&two, &SolveOptions::unlimited()),
        Err(SolveError::Unsupported { .. })
    ));
    // So is a limit it does not honour.
    let p = model.control_problem(2.0 * PI * 80.0).unwrap();
    assert!(matches!(
        PolarSearch.solve_once(&p, &SolveOptions::with_limits(Some(vec![10.0]))),
        Err(SolveError::Unsupported { .. })
    ));
}

/// A fractional-derivative (Bagley-Torvik) modulus, G = (G0 + G1 (j w tau)^beta) / (1 + (j w tau)^beta).
#[derive(Debug)]
struct FractionalDerivative {
    g0: f64,
    g1: f64,
    tau: f64,
    beta: f64,
}

impl ShearModulus for FractionalDerivative {
    fn modulus(&self, w: f64) -> c64 {
        let s = c64::new(0.0, w * self.tau).powf(self.beta);
        (self.g0 + s * self.g1) / (1.0 + s)
    }
}

#[test]
fn a_user_modulus_plugs_in_and_a_constant_one_matches_the_builtin() {
    let with = |modulus: ModulusModel, f: f64| {
        let mut s = scenarios::builtin("paper-clamped").unwrap();
        s.patches[0].viscoelastic.modulus = modulus;
        Model::new(&Layout::new(s).unwrap())
            .unwrap()
            .control_problem(2.0 * PI * f)
            .unwrap()
    };
    let fd = |beta: f64| {
        ModulusModel::Custom(Arc::new(FractionalDerivative {
            g0: 5e5,
            g1: 3.5e6,
            tau: 1e-4,
            beta,
        }))
    };
    let zero = [c64::new(0.0, 0.0)];
    assert!(with(fd(0.6), 140.0).loss_factor(&zero) > 0.0);
    // beta = 0 makes it the constant real modulus (G0 + G1) / 2: the same pencil as the
    // built-in constant model, and no dissipation.
    let builtin = ModulusModel::Constant(ConstantModulus {
        storage: 2e6,
        loss_factor: 0.0,
    });
    let (a, b) = (with(fd(0.0), 300.0), with(builtin, 300.0));
    let v = [c64::new(0.3, -1.2)];
    let ((da, ua), (db, ub)) = (a.energies(&v), b.energies(&v));
    assert!((ua / ub - 1.0).abs() < 1e-12, "{ua} vs {ub}");
    assert!(
        da.abs() <= 1e-12 * ua && db.abs() <= 1e-12 * ub,
        "no loss, no dissipation"
    );
}
