//! Muscle: raising the activation shortens a fiber-aligned bar
//! monotonically; with activation 0 the response is passive only.

use crate::common;

use piola::deformable::{DeformableDesc, Load, Region};
use piola::integrator::{solve_static, ImplicitIntegrator, NewtonSettings};
use piola::material::{Lame, MaterialModel, Muscle};
use piola::world::Model;
use piola::Vector;

const LENGTH: f64 = 0.1;
const SIDE: f64 = 0.02;

/// A bar along x with fibers along x, clamped at x = 0, with an optional
/// tensile end load (N) and scripted activation keys.
fn bar(load: f64, activation: Vec<(f64, f64)>) -> (Model<3>, Vec<u32>) {
    let lame = Lame::from_young_poisson(1e4, 0.45).unwrap();
    let material = MaterialModel::Muscle(Muscle::new(lame, 0.3, 3e4).unwrap());
    let mesh = common::grid3([LENGTH, SIDE, SIDE], [10, 2, 2]);
    let mut desc = DeformableDesc::new("muscle", mesh, material, 1060.0);
    desc.fibers = Some(vec![Vector::<3>::x(); desc.mesh.element_count()]);
    desc.activation = activation;
    common::clamp_x0(&mut desc);
    let end = Region::HalfSpace {
        point: Vector::<3>::new(LENGTH, 0.0, 0.0),
        normal: Vector::<3>::x(),
    };
    let tip = end.select_nodes(&desc.mesh);
    if load != 0.0 {
        let facets = end.select_facets(&desc.mesh);
        desc.loads.push(Load::Traction {
            facets,
            traction: Vector::<3>::new(load / (SIDE * SIDE), 0.0, 0.0),
        });
    }
    let mut model = Model::new(Vector::<3>::zeros());
    model.add_deformable(desc).unwrap();
    (model, tip)
}

fn static_tip_displacement(load: f64, activation: f64) -> f64 {
    let (model, tip) = bar(load, Vec::new());
    let mut state = model.initial_state();
    state.deformables[0].activations.fill(activation);
    solve_static(
        &model,
        &mut state,
        &NewtonSettings {
            tolerance: 1e-9,
            max_iterations: 40,
            linear_solver: piola::integrator::LinearSolver::Auto,
        },
        4,
    )
    .unwrap();
    let rest = &model.deformables[0].mesh.positions;
    tip.iter()
        .map(|&n| state.deformables[0].positions[n as usize].x - rest[n as usize].x)
        .sum::<f64>()
        / tip.len() as f64
}

#[test]
fn activation_shortens_the_bar_monotonically_and_zero_activation_is_passive() {
    // Unloaded and inactive: no active stress, and the passive fiber curve is
    // zero at the rest length, so nothing moves (to the solver's rounding).
    assert!(static_tip_displacement(0.0, 0.0).abs() < 1e-12);
    // Under a tensile load of 10% of the maximal active force sigma_max A.
    let load = 0.1 * 3e4 * SIDE * SIDE;
    let levels = [0.0, 0.25, 0.5, 0.75, 1.0];
    let tips: Vec<f64> = levels
        .iter()
        .map(|&a| static_tip_displacement(load, a))
        .collect();
    println!("tip displacement by activation {levels:?}: {tips:?}");
    // Activation 0: the passive response alone, a stretch under the load.
    assert!(tips[0] > 0.0);
    for w in tips.windows(2) {
        assert!(w[1] < w[0], "not monotone: {tips:?}");
    }
    // Full activation pulls harder than the load: the bar shortens.
    assert!(tips[4] < 0.0, "{tips:?}");
}

#[test]
fn scripted_activation_ramp_contracts_the_bar_over_time() {
    let (model, tip) = bar(0.0, vec![(0.0, 0.0), (0.5, 1.0)]);
    let mut state = model.initial_state();
    let mut integrator = ImplicitIntegrator::new(&model, NewtonSettings::default()).unwrap();
    let rest = model.deformables[0].mesh.positions.clone();
    let mean_tip = |s: &piola::world::State<3>| {
        tip.iter()
            .map(|&n| s.deformables[0].positions[n as usize].x - rest[n as usize].x)
            .sum::<f64>()
            / tip.len() as f64
    };
    let mut previous = 0.0;
    for step in 0..25 {
        integrator.step(&model, &mut state, 0.02).unwrap();
        let now = mean_tip(&state);
        // While activation rises the bar keeps shortening (backward Euler at
        // dt = 0.02 s damps the fast vibration, so the motion is monotone).
        assert!(now < previous, "step {step}: {now} after {previous}");
        previous = now;
    }
    assert!((state.deformables[0].activations[0] - 1.0).abs() < 1e-12);
}

#[test]
fn the_active_energy_is_the_fibers_active_work_and_the_elastic_energy_is_passive() {
    // A homogeneous isochoric stretch lambda along the fibers: the active
    // term is V a sigma_max * int_1^lambda f_active (Blemker's curve,
    // exact antiderivative), the elastic one does not depend on a, and
    // their sum is the energy the forces derive from.
    let (model, _) = bar(0.0, Vec::new());
    let body = &model.deformables[0];
    let volume = LENGTH * SIDE * SIDE;
    for (stretch, activation) in [(0.8, 1.0), (0.95, 0.5), (1.1, 0.3), (1.0, 1.0)] {
        let lateral = 1.0 / f64::sqrt(stretch);
        let x: Vec<Vector<3>> = body
            .mesh
            .positions
            .iter()
            .map(|p| Vector::<3>::new(stretch * p.x, lateral * p.y, lateral * p.z))
            .collect();
        let activations = vec![activation; body.element_count()];
        let (_, _, integral) = Muscle::active_force_length(stretch);
        let expected = volume * activation * 3e4 * integral;
        let active = body.active_energy(&x, &activations);
        // Summing ~240 element terms of relative rounding 1e-16 each.
        assert!(
            (active - expected).abs() <= 1e-12 * volume * 3e4,
            "stretch {stretch}: active {active} expected {expected}"
        );
        let elastic = body.elastic_energy(&x);
        let potential = body.potential_energy(&x, &activations);
        assert!((elastic + active - potential).abs() <= 1e-12 * volume * 3e4);
        assert_eq!(
            elastic,
            body.potential_energy(&x, &vec![0.0; body.element_count()])
        );
    }
    // Shortening active fibers does work: the active energy falls below 0.
    let x: Vec<Vector<3>> = body
        .mesh
        .positions
        .iter()
        .map(|p| Vector::<3>::new(0.9 * p.x, p.y, p.z))
        .collect();
    assert!(body.active_energy(&x, &vec![1.0; body.element_count()]) < 0.0);
}
