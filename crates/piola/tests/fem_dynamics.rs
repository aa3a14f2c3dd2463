//! Dynamics: conservation in free flight (explicit), inversion recovery
//! (explicit and implicit), and the implicit integrator on a stiff beam.

use crate::common;

use common::Rng;
use piola::deformable::{Damping, DeformableDesc, DeformableModel, SimplexMesh};
use piola::integrator::{
    solve_static, stable_time_step, ExplicitIntegrator, ImplicitIntegrator, NewtonSettings,
};
use piola::material::{Corotated, Lame, MaterialModel, NeoHookean, StableNeoHookean};
use piola::scenarios::{beam_tip_nodes, mean_y_displacement, standard_beam};
use piola::world::{Model, State};
use piola::{Dim, Matrix, Spatial, Vector};

fn neo_hookean(e: f64, nu: f64) -> MaterialModel {
    MaterialModel::NeoHookean(NeoHookean::new(Lame::from_young_poisson(e, nu).unwrap()))
}

/// A free body spinning, translating and vibrating.
fn free_flight<const D: usize>(mesh: SimplexMesh<D>, seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut model = Model::new(Vector::<D>::zeros());
    model
        .add_deformable(DeformableDesc::new(
            "free",
            mesh,
            neo_hookean(1e5, 0.3),
            1000.0,
        ))
        .unwrap();
    let mut state = model.initial_state();
    let mut rng = Rng::new(seed);
    let mut spin = Matrix::<D>::zeros();
    spin[(0, 1)] = -3.0;
    spin[(1, 0)] = 3.0;
    if D == 3 {
        spin[(1, 2)] = -1.0;
        spin[(2, 1)] = 1.0;
    }
    let drift = Vector::<D>::from_fn(|k, _| 0.1 * (k as f64 + 1.0));
    let body = &mut state.deformables[0];
    for (x, v) in body.positions.iter().zip(body.velocities.iter_mut()) {
        *v = drift + spin * x + rng.vector::<D>() * 0.05;
    }
    let p0 = model.linear_momentum(&state);
    let l0 = model.angular_momentum(&state);
    let e0 = model.kinetic_energy(&state) + model.elastic_energy(&state);
    let dt = stable_time_step(&model, 0.5);
    let mut integrator = ExplicitIntegrator::new(&model);
    let mut max_energy_error: f64 = 0.0;
    for step in 0..10_000 {
        integrator.step(&model, &mut state, dt).unwrap();
        if step % 100 == 0 {
            let e = model.kinetic_energy(&state) + model.elastic_energy(&state);
            max_energy_error = max_energy_error.max((e - e0).abs() / e0);
        }
    }
    let p = model.linear_momentum(&state);
    let l = model.angular_momentum(&state);
    let l_norm: f64 = l0.iter().map(|c| c * c).sum::<f64>().sqrt();
    let l_err: f64 = l
        .iter()
        .zip(&l0)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt()
        / l_norm;
    let p_err = (p - p0).norm() / p0.norm();
    println!("D={D}: momentum {p_err:e}, angular momentum {l_err:e}, energy {max_energy_error:e}");
    // Internal forces sum to zero and exert no torque, and symplectic Euler
    // carries both exactly: only rounding accumulates (1e-12 over 10^4 steps).
    assert!(p_err < 1e-12, "linear momentum drift {p_err:e}");
    assert!(l_err < 1e-12, "angular momentum drift {l_err:e}");
    // Symplectic: bounded energy error, the bound is 1%.
    assert!(max_energy_error < 0.01, "energy drift {max_energy_error:e}");
}

#[test]
fn free_flight_conserves_momentum_angular_momentum_and_energy_3d() {
    free_flight(common::grid3([0.1, 0.08, 0.06], [4, 3, 3]), 31);
}

#[test]
fn free_flight_conserves_momentum_angular_momentum_and_energy_2d() {
    free_flight(common::grid2([0.1, 0.08], [6, 5]), 32);
}

/// Largest |F^T F - I| over the elements: zero exactly when every element
/// is at its rest shape up to a rotation.
fn shape_error<const D: usize>(body: &DeformableModel<D>, x: &[Vector<D>]) -> (f64, f64)
where
    Dim<D>: Spatial<D>,
{
    let mut worst: f64 = 0.0;
    let mut min_j = f64::INFINITY;
    for e in 0..body.element_count() {
        let f = body.deformation_gradient(e, x);
        worst = worst.max((f.transpose() * f - Matrix::<D>::identity()).norm());
        min_j = min_j.min(Dim::<D>::determinant(&f));
    }
    (worst, min_j)
}

/// The rest-state CFL estimate is for mild strains; the degenerate starts
/// are up to ~35x stiffer (Neo-Hookean's extension below J0 = 0.2), so the
/// explicit runs take a step 6x below the usual 0.5.
const CFL_FROM_DEGENERATE: f64 = 0.08;

enum Start {
    /// Every node projected onto the plane through the centre normal to the last axis.
    Collapsed,
    /// Every node at a random point of the bounding box.
    Scrambled,
}

fn recovery<const D: usize>(
    mesh: SimplexMesh<D>,
    material: MaterialModel,
    start: Start,
    implicit: bool,
) -> (f64, f64)
where
    Dim<D>: Spatial<D>,
{
    let lame = Lame::from_young_poisson(1e4, 0.3).unwrap();
    let mut desc = DeformableDesc::new("recover", mesh, material, 1000.0);
    // Damping brings the body to rest. Mass-proportional damping is in both
    // runs: backward Euler does not conserve angular momentum, so the violent
    // recovery can leave the body spinning, and a spinning body is stretched
    // (centrifugal strain ~1e-3 here) until the spin is damped too. The
    // implicit run adds viscous (stiffness-proportional) damping; the
    // explicit one does not, since a viscous stress's stability limit
    // shrinks with the square of a scrambled element's stretch.
    desc.damping = if implicit {
        Damping {
            mass: 8.0,
            ..Damping::stiffness_proportional(0.01, lame)
        }
    } else {
        Damping {
            mass: 20.0,
            ..Damping::default()
        }
    };
    let mut model = Model::new(Vector::<D>::zeros());
    model.add_deformable(desc).unwrap();
    let mut state = model.initial_state();
    let mut rng = Rng::new(41);
    let rest = model.deformables[0].mesh.positions.clone();
    let (lo, hi) = rest
        .iter()
        .fold((rest[0], rest[0]), |(lo, hi), p| (lo.inf(p), hi.sup(p)));
    for x in state.deformables[0].positions.iter_mut() {
        match start {
            Start::Collapsed => x[D - 1] = 0.5 * (lo[D - 1] + hi[D - 1]),
            Start::Scrambled => {
                *x = Vector::<D>::from_fn(|k, _| {
                    lo[k] + (hi[k] - lo[k]) * 0.5 * (1.0 + rng.uniform())
                })
            }
        }
    }
    let (_, j_start) = shape_error(&model.deformables[0], &state.deformables[0].positions);
    assert!(j_start <= 0.0, "the start must be degenerate or inverted");
    // Long enough for the damping to bring the body to rest (~16 time constants).
    let duration = 2.0;
    if implicit {
        let mut integrator = ImplicitIntegrator::new(
            &model,
            NewtonSettings {
                tolerance: 1e-6,
                max_iterations: 100,
                linear_solver: piola::integrator::LinearSolver::Auto,
            },
        )
        .unwrap();
        let dt = 1.0 / 200.0;
        for _ in 0..(duration / dt) as usize {
            integrator.step(&model, &mut state, dt).unwrap();
        }
    } else {
        let mut integrator = ExplicitIntegrator::new(&model);
        integrator.cfl = CFL_FROM_DEGENERATE;
        integrator.advance(&model, &mut state, duration).unwrap();
    }
    model.check_finite(&state).unwrap();
    shape_error(&model.deformables[0], &state.deformables[0].positions)
}

fn assert_recovered(label: &str, (error, min_j): (f64, f64)) {
    println!("{label}: max |F^T F - I| = {error:.2e}, min J = {min_j:.4}");
    // At rest up to rotation. Measured: ~1e-15 implicit, ~3e-8 explicit
    // (its mass damping leaves e^(-20 t / 2) of the vibration after 2 s).
    assert!(
        error < 1e-6 && min_j > 0.999,
        "{label} did not recover: {error:e}, min J {min_j}"
    );
}

fn corotated() -> MaterialModel {
    MaterialModel::Corotated(Corotated::new(Lame::from_young_poisson(1e4, 0.3).unwrap()))
}

fn stable_neo_hookean() -> MaterialModel {
    MaterialModel::StableNeoHookean(
        StableNeoHookean::new(Lame::from_young_poisson(1e4, 0.3).unwrap()).unwrap(),
    )
}

// Collapse onto a plane: Neo-Hookean (its volumetric term, extended below
// J0, pushes every flat element back to J > 0). A full random scramble:
// the models with no barrier at J = 0 (corotated, stable Neo-Hookean).
// Neo-Hookean's ln J barrier can trap a scrambled mesh in a wrapped state
// with every J > 0 (measured: max |F^T F - I| = 12 after 1 s, implicit),
// which is why it is not asked to untangle one here.

#[test]
fn collapsed_and_scrambled_meshes_recover_explicit_3d() {
    let mesh = common::grid3([0.1, 0.1, 0.1], [3, 3, 3]);
    assert_recovered(
        "3D NH collapsed explicit",
        recovery(mesh.clone(), neo_hookean(1e4, 0.3), Start::Collapsed, false),
    );
    assert_recovered(
        "3D corotated scrambled explicit",
        recovery(mesh, corotated(), Start::Scrambled, false),
    );
}

#[test]
fn collapsed_and_scrambled_meshes_recover_implicit_3d() {
    let mesh = common::grid3([0.1, 0.1, 0.1], [3, 3, 3]);
    assert_recovered(
        "3D NH collapsed implicit",
        recovery(mesh.clone(), neo_hookean(1e4, 0.3), Start::Collapsed, true),
    );
    assert_recovered(
        "3D SNH scrambled implicit",
        recovery(mesh.clone(), stable_neo_hookean(), Start::Scrambled, true),
    );
    assert_recovered(
        "3D corotated scrambled implicit",
        recovery(mesh, corotated(), Start::Scrambled, true),
    );
}

#[test]
fn collapsed_and_scrambled_meshes_recover_2d() {
    let mesh = common::grid2([0.1, 0.1], [5, 5]);
    assert_recovered(
        "2D NH collapsed explicit",
        recovery(mesh.clone(), neo_hookean(1e4, 0.3), Start::Collapsed, false),
    );
    assert_recovered(
        "2D NH collapsed implicit",
        recovery(mesh.clone(), neo_hookean(1e4, 0.3), Start::Collapsed, true),
    );
    assert_recovered(
        "2D corotated scrambled explicit",
        recovery(mesh.clone(), corotated(), Start::Scrambled, false),
    );
    assert_recovered(
        "2D SNH scrambled implicit",
        recovery(mesh, stable_neo_hookean(), Start::Scrambled, true),
    );
}

#[test]
fn implicit_standard_beam_is_stable_at_a_frame_step_and_settles_near_static() {
    let model = standard_beam(neo_hookean(1e7, 0.3)).unwrap();
    let tip = beam_tip_nodes(&model);
    let mut state: State<3> = model.initial_state();
    let settings = NewtonSettings {
        tolerance: 1e-6,
        max_iterations: 20,
        linear_solver: piola::integrator::LinearSolver::Auto,
    };
    let mut integrator = ImplicitIntegrator::new(&model, settings).unwrap();
    let mut worst_iterations = 0;
    let mut worst_residual: f64 = 0.0;
    for _ in 0..30 {
        // A step that misses 1e-6 within 20 iterations is an error.
        let reports = integrator.step(&model, &mut state, 1.0 / 60.0).unwrap();
        worst_iterations = worst_iterations.max(reports[0].iterations);
        worst_residual = worst_residual.max(reports[0].relative_residual);
    }
    let dynamic = mean_y_displacement(&model, &state.deformables[0].positions, &tip);
    let mut static_state = model.initial_state();
    solve_static(
        &model,
        &mut static_state,
        &NewtonSettings {
            tolerance: 1e-8,
            max_iterations: 30,
            linear_solver: piola::integrator::LinearSolver::Auto,
        },
        1,
    )
    .unwrap();
    let static_tip = mean_y_displacement(&model, &static_state.deformables[0].positions, &tip);
    println!("newton iterations <= {worst_iterations}, residual <= {worst_residual:.1e}; tip {dynamic:.6e} vs static {static_tip:.6e}");
    // The step already fails above 20 iterations; the measured bound is 4, a
    // regression of Newton (Hessian, line search) shows as more.
    assert!(
        worst_residual <= 1e-6 && worst_iterations <= 6,
        "{worst_iterations} iterations"
    );
    // After 0.5 s (5 periods of the first bending mode, strongly damped by
    // backward Euler at 6 steps per period) the tip is within 2% of static.
    assert!(
        (dynamic - static_tip).abs() < 0.02 * static_tip.abs(),
        "tip {dynamic} static {static_tip}"
    );
}

#[test]
fn implicit_stiff_beam_factors_its_hessian_once_per_run() {
    // The benchmark beam of issue 2 at E = 1e9: its deflection is ~1e-4 of
    // its length, so every Newton Hessian of the run lies within ~1e-4 of
    // the Hessian at rest, and CG preconditioned by the factor of that
    // reference converges in a few iterations: one factorisation serves
    // the whole run (a per-step factor would make it 6, one per Newton
    // iteration 10).
    let model = standard_beam(neo_hookean(1e9, 0.3)).unwrap();
    let mut state: State<3> = model.initial_state();
    let mut integrator = ImplicitIntegrator::new(&model, NewtonSettings::default()).unwrap();
    let (mut iterations, mut factorisations) = (0, 0);
    for _ in 0..6 {
        let reports = integrator.step(&model, &mut state, 1.0 / 60.0).unwrap();
        iterations += reports[0].iterations;
        factorisations += reports[0].factorisations;
    }
    println!("{iterations} Newton iterations, {factorisations} factorisations");
    assert!(iterations >= 6, "every step iterates");
    assert_eq!(factorisations, 1);
}

/// Forces applied to the nodes for one world step change the linear
/// momentum by their sum times dt (the internal forces sum to zero), and
/// are gone from the step after.
fn node_forces_change_momentum_by_their_impulse(
    stepper: impl Fn(&Model<3>) -> piola::Simulation<3>,
    tolerance: f64,
) {
    let mut model = Model::new(Vector::<3>::zeros());
    model
        .add_deformable(DeformableDesc::new(
            "free",
            common::grid3([0.1, 0.1, 0.1], [2, 2, 2]),
            neo_hookean(1e5, 0.3),
            1000.0,
        ))
        .unwrap();
    let mut world = stepper(&model);
    let mut state = model.initial_state();
    let nodes = model.deformables[0].node_count();
    let mut rng = Rng::new(7);
    let forces: Vec<Vector<3>> = (0..nodes).map(|_| rng.vector::<3>()).collect();
    let total: Vector<3> = forces.iter().sum();
    let dt = 0.01;
    world.apply_node_forces(&model, 0, &forces).unwrap();
    world.step(&model, &mut state, dt).unwrap();
    let p1 = model.linear_momentum(&state);
    let error = (p1 - total * dt).norm() / (total * dt).norm();
    assert!(
        error < tolerance,
        "momentum after the push: error {error:e}"
    );
    world.step(&model, &mut state, dt).unwrap();
    let drift = (model.linear_momentum(&state) - p1).norm() / p1.norm();
    assert!(
        drift < tolerance,
        "momentum after the forces were cleared: drift {drift:e}"
    );
    let wrong = world
        .apply_node_forces(&model, 0, &forces[1..])
        .unwrap_err();
    assert!(
        wrong
            .to_string()
            .contains("26 forces for body 'free' of 27 nodes"),
        "{wrong}"
    );
}

#[test]
fn node_forces_change_momentum_by_their_impulse_explicit() {
    // Symplectic Euler carries momentum exactly: rounding only.
    node_forces_change_momentum_by_their_impulse(piola::Simulation::explicit, 1e-12);
}

#[test]
fn node_forces_change_momentum_by_their_impulse_implicit() {
    let settings = NewtonSettings {
        tolerance: 1e-12,
        ..NewtonSettings::default()
    };
    // Backward Euler's momentum error is dt times the summed residual,
    // below the Newton tolerance (1e-12) of the reference force.
    node_forces_change_momentum_by_their_impulse(
        |model| piola::Simulation::implicit(model, settings).unwrap(),
        1e-9,
    );
}
