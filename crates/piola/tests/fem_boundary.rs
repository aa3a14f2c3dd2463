//! Boundary conditions, loads and damping: pressure, scripted motions,
//! viscous damping, bad input, and the state after a failed step.

use crate::common;

use common::Rng;
use piola::deformable::{Constraint, Damping, DeformableDesc, Load, Motion, Region};
use piola::integrator::{
    solve_static, stable_time_step, ExplicitIntegrator, ImplicitIntegrator, NewtonSettings,
};
use piola::material::{Lame, LinearIsotropic, MaterialModel, NeoHookean};
use piola::world::Model;
use piola::{PiolaError, Vector};

#[test]
fn hydrostatic_pressure_gives_the_bulk_strain() {
    // A unit cube on rollers on its three faces through the origin
    // (symmetry planes) with pressure p on the other three: the exact
    // linear solution is uniform strain -p (1 - 2 nu) / E on every axis,
    // which linear tetrahedra reproduce exactly.
    let (e, nu, p) = (1.0e6, 0.3, 1.0e3);
    let mesh = common::grid3([1.0, 1.0, 1.0], [3, 3, 3]);
    let material = MaterialModel::LinearIsotropic(LinearIsotropic::new(
        Lame::from_young_poisson(e, nu).unwrap(),
    ));
    let mut desc = DeformableDesc::new("cube", mesh, material, 1.0);
    for k in 0..3 {
        let mut normal = Vector::<3>::zeros();
        normal[k] = -1.0;
        let nodes = Region::HalfSpace {
            point: Vector::<3>::zeros(),
            normal,
        }
        .select_nodes(&desc.mesh);
        let mut axes = [false; 3];
        axes[k] = true;
        desc.constraints.push(Constraint {
            nodes,
            axes,
            motion: Motion::Fixed,
        });
        let mut point = Vector::<3>::zeros();
        point[k] = 1.0;
        let facets = Region::HalfSpace {
            point,
            normal: -normal,
        }
        .select_facets(&desc.mesh);
        desc.loads.push(Load::Pressure {
            facets,
            pressure: p,
        });
    }
    let mut model = Model::new(Vector::<3>::zeros());
    model.add_deformable(desc).unwrap();
    let mut state = model.initial_state();
    solve_static(
        &model,
        &mut state,
        &NewtonSettings {
            tolerance: 1e-10,
            max_iterations: 5,
            linear_solver: piola::integrator::LinearSolver::Auto,
        },
        1,
    )
    .unwrap();
    let strain = -p * (1.0 - 2.0 * nu) / e;
    for (x, rest) in state.deformables[0]
        .positions
        .iter()
        .zip(&model.deformables[0].mesh.positions)
    {
        for k in 0..3 {
            // Exact discrete solution up to the solve's rounding: 1e-8 relative.
            assert!(
                (x[k] - rest[k] * (1.0 + strain)).abs() <= 1e-8 * strain.abs(),
                "{rest:?} -> {x:?}"
            );
        }
    }
}

#[test]
fn scripted_nodes_follow_their_motion_exactly() {
    let mesh = common::grid2([1.0, 0.5], [4, 2]);
    let material =
        MaterialModel::NeoHookean(NeoHookean::new(Lame::from_young_poisson(1e4, 0.3).unwrap()));
    let mut desc = DeformableDesc::new("strip", mesh, material, 100.0);
    let left = Region::HalfSpace {
        point: Vector::<2>::zeros(),
        normal: -Vector::<2>::x(),
    }
    .select_nodes(&desc.mesh);
    let right = Region::HalfSpace {
        point: Vector::<2>::new(1.0, 0.0),
        normal: Vector::<2>::x(),
    }
    .select_nodes(&desc.mesh);
    let keys = vec![
        (0.0, Vector::<2>::zeros()),
        (0.01, Vector::<2>::new(0.05, 0.0)),
        (0.02, Vector::<2>::new(0.05, 0.02)),
    ];
    desc.constraints.push(Constraint {
        nodes: left.clone(),
        axes: [true, true],
        motion: Motion::Keyframes { keys: keys.clone() },
    });
    let sinusoid = Motion::Sinusoid {
        amplitude: Vector::<2>::new(0.0, 0.01),
        frequency: 25.0,
    };
    desc.constraints.push(Constraint {
        nodes: right.clone(),
        axes: [false, true],
        motion: sinusoid.clone(),
    });
    let mut model = Model::new(Vector::<2>::zeros());
    model.add_deformable(desc).unwrap();
    let mut state = model.initial_state();
    let dt = stable_time_step(&model, 0.5).min(1e-4);
    let mut integrator = ExplicitIntegrator::new(&model);
    let keyframes = Motion::Keyframes { keys };
    let rest = model.deformables[0].mesh.positions.clone();
    for _ in 0..300 {
        let t0 = state.time;
        integrator.step(&model, &mut state, dt).unwrap();
        let s = &state.deformables[0];
        for &n in &left {
            let expected = rest[n as usize] + keyframes.offset(state.time);
            // Prescribed: exactly the scripted offset (one rounding of the sum).
            assert!((s.positions[n as usize] - expected).norm() < 1e-15);
            let v = (keyframes.offset(state.time) - keyframes.offset(t0)) / dt;
            assert!((s.velocities[n as usize] - v).norm() < 1e-12);
        }
        for &n in &right {
            let y = rest[n as usize].y + sinusoid.offset(state.time).y;
            assert!((s.positions[n as usize].y - y).abs() < 1e-15);
        }
    }
    // Halfway between the last two keys the offset is their mean.
    let mid = keyframes.offset(0.015);
    assert!((mid - Vector::<2>::new(0.05, 0.01)).norm() < 1e-15);
}

#[test]
fn viscous_damping_dissipates_energy_and_conserves_momenta() {
    let lame = Lame::from_young_poisson(1e4, 0.3).unwrap();
    let mut desc = DeformableDesc::new(
        "jelly",
        common::grid3([0.1, 0.1, 0.1], [3, 3, 3]),
        MaterialModel::NeoHookean(NeoHookean::new(lame)),
        1000.0,
    );
    desc.damping = Damping::stiffness_proportional(0.002, lame);
    let mut model = Model::new(Vector::<3>::zeros());
    model.add_deformable(desc).unwrap();
    let mut state = model.initial_state();
    // A pure strain rate about the centre (symmetric A), with the small
    // rigid rotation it carries (the lumped masses of the Kuhn split are not
    // cubically symmetric) removed: all of the motion is deformation, which
    // the damping must remove while momenta stay zero.
    let a = piola::Matrix::<3>::new(1.0, 0.3, 0.0, 0.3, -0.5, 0.2, 0.0, 0.2, 0.4) * 0.5;
    let centre = Vector::<3>::new(0.05, 0.05, 0.05);
    let masses = model.deformables[0].mass.clone();
    let body = &mut state.deformables[0];
    let (mut l, mut inertia) = (Vector::<3>::zeros(), piola::Matrix::<3>::zeros());
    for ((v, x), m) in body.velocities.iter_mut().zip(&body.positions).zip(&masses) {
        let r = x - centre;
        *v = a * r;
        l += r.cross(&*v) * *m;
        inertia += (piola::Matrix::<3>::identity() * r.norm_squared() - r * r.transpose()) * *m;
    }
    let omega = inertia.try_inverse().unwrap() * l;
    for (v, x) in body.velocities.iter_mut().zip(&body.positions) {
        *v -= omega.cross(&(x - centre));
    }
    let (p0, l0) = (
        model.linear_momentum(&state),
        model.angular_momentum(&state),
    );
    let energy = |s: &piola::world::State<3>| model.kinetic_energy(s) + model.elastic_energy(s);
    let e0 = energy(&state);
    let dt = stable_time_step(&model, 0.5);
    let mut integrator = ExplicitIntegrator::new(&model);
    let mut previous = e0;
    for _ in 0..100 {
        for _ in 0..10 {
            integrator.step(&model, &mut state, dt).unwrap();
        }
        let e = energy(&state);
        // The viscous stress only removes energy (up to the O(dt) energy
        // error of symplectic Euler, far smaller than the damping here, and
        // rounding once the body is at rest).
        assert!(
            e <= previous + 1e-12 * e0,
            "energy rose from {previous} to {e}"
        );
        previous = e;
    }
    assert!(previous < 1e-6 * e0, "damped to {previous} of {e0}");
    // The damping force is internal and rotation invariant: momenta are kept.
    let (p, l) = (
        model.linear_momentum(&state),
        model.angular_momentum(&state),
    );
    // Scale: momentum of the initial motion, sum m |v| ~ 1e-2 here.
    let scale: f64 = model.deformables[0].mass.iter().sum::<f64>() * 0.05;
    assert!((p - p0).norm() < 1e-12 * scale, "{:e}", (p - p0).norm());
    let l_err: f64 = l
        .iter()
        .zip(&l0)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(l_err < 1e-12 * scale * 0.1, "{l_err:e}");
}

#[test]
fn bad_loads_keys_and_steps_are_errors_not_panics() {
    let material =
        || MaterialModel::NeoHookean(NeoHookean::new(Lame::from_young_poisson(1e4, 0.3).unwrap()));
    let mut desc = DeformableDesc::new(
        "b",
        common::grid3([1.0, 1.0, 1.0], [1, 1, 1]),
        material(),
        1.0,
    );
    let mut facets = Region::<3>::All.select_facets(&desc.mesh);
    facets[0].nodes[1] = 99;
    desc.loads.push(Load::Traction {
        facets,
        traction: Vector::<3>::x(),
    });
    let err = Model::new(Vector::<3>::zeros())
        .add_deformable(desc)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("body 'b': load 0: facet 0: node 99 out of range"),
        "{err}"
    );

    let mut desc = DeformableDesc::new(
        "b",
        common::grid3([1.0, 1.0, 1.0], [1, 1, 1]),
        material(),
        1.0,
    );
    desc.activation = vec![(f64::NAN, 0.5)];
    let err = Model::new(Vector::<3>::zeros())
        .add_deformable(desc)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("body 'b': activation key 0 is not finite"),
        "{err}"
    );

    let mut desc = DeformableDesc::new(
        "b",
        common::grid3([1.0, 1.0, 1.0], [1, 1, 1]),
        material(),
        1.0,
    );
    let keys = vec![(0.0, Vector::<3>::zeros()), (0.0, Vector::<3>::x())];
    desc.constraints.push(Constraint {
        nodes: vec![0],
        axes: [true; 3],
        motion: Motion::Keyframes { keys },
    });
    let err = Model::new(Vector::<3>::zeros())
        .add_deformable(desc)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("body 'b': constraint 0: keyframe key times must increase strictly"),
        "{err}"
    );

    let mut model = Model::new(Vector::<3>::zeros());
    model
        .add_deformable(DeformableDesc::new(
            "b",
            common::grid3([1.0, 1.0, 1.0], [1, 1, 1]),
            material(),
            1.0,
        ))
        .unwrap();
    let mut state = model.initial_state();
    assert!(matches!(
        ExplicitIntegrator::new(&model).step(&model, &mut state, 0.0),
        Err(PiolaError::InvalidInput(_))
    ));
    assert!(ExplicitIntegrator::new(&model)
        .advance(&model, &mut state, -1.0)
        .is_err());
}

#[test]
fn a_failed_implicit_step_leaves_the_state_unchanged() {
    // One Newton iteration cannot solve a large nonlinear step: the error
    // must leave the state exactly as it was.
    let material =
        MaterialModel::NeoHookean(NeoHookean::new(Lame::from_young_poisson(1e4, 0.3).unwrap()));
    let mut desc = DeformableDesc::new(
        "b",
        common::grid3([0.1, 0.1, 0.1], [2, 2, 2]),
        material,
        1000.0,
    );
    common::clamp_x0(&mut desc);
    let mut model = Model::new(Vector::<3>::new(0.0, -9.81, 0.0));
    model.add_deformable(desc).unwrap();
    let mut state = model.initial_state();
    let mut rng = Rng::new(9);
    for v in state.deformables[0].velocities.iter_mut() {
        *v = rng.vector::<3>() * 5.0;
    }
    let before = state.clone();
    let buffers = |s: &piola::world::State<3>| {
        let d = &s.deformables[0];
        [d.positions.as_ptr(), d.velocities.as_ptr()]
    };
    let addresses = buffers(&state);
    let mut integrator = ImplicitIntegrator::new(
        &model,
        NewtonSettings {
            tolerance: 1e-12,
            max_iterations: 1,
            linear_solver: piola::integrator::LinearSolver::Auto,
        },
    )
    .unwrap();
    let err = integrator.step(&model, &mut state, 0.05).unwrap_err();
    assert!(matches!(err, PiolaError::NotConverged { .. }), "{err}");
    assert_eq!(state, before);
    // Rolled back into the same buffers (`State::clone_from`), which the
    // Python bindings' NumPy views alias.
    assert_eq!(buffers(&state), addresses);
}
