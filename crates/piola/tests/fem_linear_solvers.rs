//! The iterative linear solver (CG preconditioned by smoothed-aggregation
//! multigrid) against the direct one on implicit beams, 2D and 3D.

use crate::common;
use piola::deformable::DeformableDesc;
use piola::integrator::{ImplicitIntegrator, LinearSolver, NewtonReport, NewtonSettings};
use piola::material::{Lame, MaterialModel, NeoHookean};
use piola::scenarios::{beam, beam_tip_nodes, mean_y_displacement};
use piola::world::{Model, State};
use piola::{Dim, Spatial, Vector};

fn neo_hookean(e: f64) -> MaterialModel {
    MaterialModel::NeoHookean(NeoHookean::new(Lame::from_young_poisson(e, 0.3).unwrap()))
}

/// `steps` implicit steps of 1/60 s with `linear_solver`: the final state
/// and the reports of every step.
fn run<const D: usize>(
    model: &Model<D>,
    linear_solver: LinearSolver,
    steps: usize,
) -> (State<D>, Vec<NewtonReport>)
where
    Dim<D>: Spatial<D>,
{
    let settings = NewtonSettings {
        linear_solver,
        ..NewtonSettings::default()
    };
    let mut integrator = ImplicitIntegrator::new(model, settings).unwrap();
    let mut state = model.initial_state();
    let mut reports = Vec::new();
    for _ in 0..steps {
        reports.extend(integrator.step(model, &mut state, 1.0 / 60.0).unwrap());
    }
    (state, reports)
}

/// The largest distance between the nodes of two states.
fn largest_difference<const D: usize>(a: &State<D>, b: &State<D>) -> f64
where
    Dim<D>: Spatial<D>,
{
    a.deformables[0]
        .positions
        .iter()
        .zip(&b.deformables[0].positions)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

/// Both solvers solve every Newton system to a relative residual of 1e-10
/// (the direct one exactly, or by CG on a held factor to that residual),
/// far below the Newton tolerance (1e-6 of the reference force): the
/// Newton iterations are the same, and the states differ by a residual
/// of 1e-10 of a step's displacement at most.
fn assert_solvers_agree<const D: usize>(model: &Model<D>, steps: usize, deflection: f64)
where
    Dim<D>: Spatial<D>,
{
    let (direct, direct_reports) = run(model, LinearSolver::Direct, steps);
    let (iterative, iterative_reports) = run(model, LinearSolver::Iterative, steps);
    let newton = |r: &[NewtonReport]| r.iter().map(|r| r.iterations).collect::<Vec<_>>();
    assert_eq!(newton(&direct_reports), newton(&iterative_reports));
    let difference = largest_difference(&direct, &iterative);
    println!("{D}D: largest node difference {difference:.2e} m, deflection {deflection:.3e} m");
    assert!(
        difference <= 1e-9 * deflection.abs(),
        "{difference:e} against the deflection {deflection:e}"
    );
    assert!(iterative_reports.iter().all(|r| r.cg_iterations > 0));
}

#[test]
fn iterative_and_direct_solvers_agree_on_a_stiff_3d_beam() {
    // The standard beam at 20 x 5 x 5 cells (3,000 tets), E = 1e7.
    let model = beam(neo_hookean(1e7), [20, 5, 5]).unwrap();
    // 21 x 6 x 6 nodes, the 6 x 6 of the face x = 0 pinned.
    assert_eq!(model.free_dofs(), 3 * (21 * 6 * 6 - 6 * 6));
    let (state, _) = run(&model, LinearSolver::Iterative, 3);
    let tip = beam_tip_nodes(&model);
    let deflection = mean_y_displacement(&model, &state.deformables[0].positions, &tip);
    assert!(deflection < -1e-4, "the beam sags: {deflection:e}");
    assert_solvers_agree(&model, 3, deflection);
}

#[test]
fn iterative_and_direct_solvers_agree_on_a_soft_2d_cantilever() {
    // A 1 x 0.1 m plane-strain cantilever of 80 x 8 cells (1,280
    // triangles), clamped at x = 0, E = 1e5: it sags by centimetres, so
    // the Newton Hessians are far from the rest one.
    let mesh = common::grid2([1.0, 0.1], [80, 8]);
    let mut desc = DeformableDesc::new("cantilever", mesh, neo_hookean(1e5), 1000.0);
    common::clamp_x0(&mut desc);
    let mut model = Model::new(Vector::<2>::new(0.0, -9.81));
    model.add_deformable(desc).unwrap();
    let (state, _) = run(&model, LinearSolver::Iterative, 4);
    let deflection = state.deformables[0]
        .positions
        .iter()
        .zip(&model.deformables[0].mesh.positions)
        .map(|(x, rest)| x.y - rest.y)
        .fold(0.0, f64::min);
    assert!(deflection < -1e-2, "the cantilever sags: {deflection:e}");
    assert_solvers_agree(&model, 4, deflection);
}

#[test]
fn multigrid_cg_iterations_are_nearly_independent_of_the_mesh() {
    // The stiff beam at 3,000 and 24,000 tets: the condition number of
    // the Hessian's elastic part grows as h^-2 (x4), so Jacobi-CG's
    // iterations would double; measured 20.8 and 21.0 per Newton
    // iteration, and 23 to 26 at 192k and 1.5M tets (docs/benchmarks.md).
    let per_newton = |cells: [usize; 3]| {
        let model = beam(neo_hookean(1e7), cells).unwrap();
        let (_, reports) = run(&model, LinearSolver::Iterative, 2);
        let newton: usize = reports.iter().map(|r| r.iterations).sum();
        let cg: usize = reports.iter().map(|r| r.cg_iterations).sum();
        cg as f64 / newton as f64
    };
    let (coarse, fine) = (per_newton([20, 5, 5]), per_newton([40, 10, 10]));
    println!("CG iterations per Newton iteration: {coarse:.1} at 3k tets, {fine:.1} at 24k");
    assert!(fine <= 35.0, "{fine}");
    assert!(fine <= 1.5 * coarse, "{coarse} -> {fine}");
}

#[test]
fn the_reference_hierarchy_serves_a_stiff_run_and_a_resumed_run_is_bitwise_equal() {
    // E = 1e9: the beam deflects ~1e-4 of its length, every Newton Hessian
    // is within ~1e-4 of the rest one, so the hierarchy set up for the rest
    // Hessian preconditions every solve: one setup for the run. It depends
    // on the model and dt alone, so an integrator built afresh from a
    // saved state (a resumed run) continues bit for bit.
    let model = beam(neo_hookean(1e9), [20, 5, 5]).unwrap();
    let settings = NewtonSettings {
        linear_solver: LinearSolver::Iterative,
        ..NewtonSettings::default()
    };
    let dt = 1.0 / 60.0;
    let mut integrator = ImplicitIntegrator::new(&model, settings).unwrap();
    let mut state = model.initial_state();
    let mut setups = 0;
    let mut halfway = None;
    for step in 0..4 {
        if step == 2 {
            halfway = Some(state.clone());
        }
        setups += integrator.step(&model, &mut state, dt).unwrap()[0].factorisations;
    }
    assert_eq!(setups, 1);
    let mut resumed = halfway.unwrap();
    let mut fresh = ImplicitIntegrator::new(&model, settings).unwrap();
    for _ in 0..2 {
        fresh.step(&model, &mut resumed, dt).unwrap();
    }
    assert!(resumed == state, "the resumed run differs");
}
