//! Static verification against analytic elasticity: the patch test,
//! uniaxial tension and the cantilever under a tip load.

use crate::common;

use common::Rng;
use piola::deformable::{
    forces::{internal_forces, ForceScratch},
    Constraint, DeformableDesc, Load, Motion, Region,
};
use piola::integrator::{solve_static, NewtonSettings};
use piola::material::{Lame, LinearIsotropic, MaterialModel, PlaneMode};
use piola::world::Model;
use piola::{Matrix, Vector};

fn linear(e: f64, nu: f64) -> MaterialModel {
    MaterialModel::LinearIsotropic(LinearIsotropic::new(
        Lame::from_young_poisson(e, nu).unwrap(),
    ))
}

fn patch_test<const D: usize>(mesh: piola::deformable::SimplexMesh<D>, seed: u64)
where
    piola::Dim<D>: piola::Spatial<D>,
{
    // Perturb interior nodes so the mesh is irregular.
    let mut rng = Rng::new(seed);
    let mut mesh = mesh;
    let boundary: std::collections::BTreeSet<u32> = mesh
        .boundary_facets()
        .iter()
        .flat_map(|f| f.nodes.clone())
        .collect();
    let h = 1.0 / 4.0;
    for (n, p) in mesh.positions.iter_mut().enumerate() {
        if !boundary.contains(&(n as u32)) {
            *p += rng.vector::<D>() * (0.2 * h);
        }
    }
    let body = piola::deformable::DeformableModel::new(DeformableDesc::new(
        "patch",
        mesh,
        linear(1e5, 0.3),
        1.0,
    ))
    .unwrap();
    let a = Matrix::<D>::identity() + rng.matrix::<D>() * 0.05;
    let c = rng.vector::<D>();
    let x: Vec<Vector<D>> = body.mesh.positions.iter().map(|p| a * p + c).collect();
    let v = vec![Vector::<D>::zeros(); x.len()];
    let mut scratch = ForceScratch::new(&body);
    let mut f = vec![Vector::<D>::zeros(); x.len()];
    internal_forces(
        &body,
        &x,
        &v,
        &vec![0.0; body.element_count()],
        &mut scratch,
        &mut f,
    );
    // Force scale: |P| times a facet measure, ~ E * 0.05 * h^(D-1).
    let scale = 1e5 * 0.05 * h.powi(D as i32 - 1);
    let mut interior = 0;
    for (n, fn_) in f.iter().enumerate() {
        if !boundary.contains(&(n as u32)) {
            interior += 1;
            // Constant stress: the interior sums cancel to rounding (1e-12 of the scale).
            assert!(fn_.norm() < 1e-12 * scale, "node {n}: {}", fn_.norm());
        }
    }
    assert!(interior > 0);
}

#[test]
fn patch_test_affine_deformation_gives_zero_interior_forces() {
    patch_test(common::grid3([1.0, 1.0, 1.0], [4, 4, 4]), 11);
    patch_test(common::grid2([1.0, 1.0], [4, 4]), 12);
}

/// A block under uniform end traction, rollers on x = 0 and just enough
/// extra constraints to remove the rigid modes.
fn uniaxial<const D: usize>(
    mesh: piola::deformable::SimplexMesh<D>,
    material: MaterialModel,
    sigma: f64,
) -> Vec<(Vector<D>, Vector<D>)>
where
    piola::Dim<D>: piola::Spatial<D>,
{
    let length = mesh.positions.iter().map(|p| p[0]).fold(0.0, f64::max);
    let mut desc = DeformableDesc::new("bar", mesh, material, 1.0);
    let mut minus_x = Vector::<D>::zeros();
    minus_x[0] = -1.0;
    let x0 = Region::HalfSpace {
        point: Vector::<D>::zeros(),
        normal: minus_x,
    }
    .select_nodes(&desc.mesh);
    let mut axes = [false; D];
    axes[0] = true;
    desc.constraints.push(Constraint {
        nodes: x0.clone(),
        axes,
        motion: Motion::Fixed,
    });
    // The node at the origin is fixed in every axis.
    let origin = x0
        .iter()
        .copied()
        .find(|&n| desc.mesh.positions[n as usize].norm() < 1e-12)
        .unwrap();
    desc.constraints.push(Constraint::pin(vec![origin]));
    if D == 3 {
        // A node on the y axis fixed in z stops the rotation about x.
        let on_y = x0
            .iter()
            .copied()
            .find(|&n| {
                let p = desc.mesh.positions[n as usize];
                p[0].abs() < 1e-12 && p[D - 1].abs() < 1e-12 && p[1] > 0.0
            })
            .unwrap();
        let mut axes = [false; D];
        axes[D - 1] = true;
        desc.constraints.push(Constraint {
            nodes: vec![on_y],
            axes,
            motion: Motion::Fixed,
        });
    }
    let mut plus_x = Vector::<D>::zeros();
    plus_x[0] = 1.0;
    let mut end = Vector::<D>::zeros();
    end[0] = length;
    let facets = Region::HalfSpace {
        point: end,
        normal: plus_x,
    }
    .select_facets(&desc.mesh);
    let mut traction = Vector::<D>::zeros();
    traction[0] = sigma;
    desc.loads.push(Load::Traction { facets, traction });
    let mut model = Model::new(Vector::<D>::zeros());
    model.add_deformable(desc).unwrap();
    let mut state = model.initial_state();
    let reports = solve_static(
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
    assert!(reports[0].converged);
    model.deformables[0]
        .mesh
        .positions
        .iter()
        .copied()
        .zip(state.deformables[0].positions.iter().copied())
        .collect()
}

#[test]
fn uniaxial_tension_matches_hooke_in_3d() {
    let (e, nu, sigma) = (2.0e6, 0.3, 1.0e3);
    let pairs = uniaxial(
        common::grid3([1.0, 0.2, 0.3], [10, 2, 3]),
        linear(e, nu),
        sigma,
    );
    let mut worst_axial: f64 = 0.0;
    let mut worst_lateral: f64 = 0.0;
    for (rest, x) in pairs {
        let u = x - rest;
        // Linear elements reproduce the linear exact field u = (s/E x, -nu s/E y, -nu s/E z).
        let exact = Vector::<3>::new(
            sigma / e * rest.x,
            -nu * sigma / e * rest.y,
            -nu * sigma / e * rest.z,
        );
        if rest.x > 0.0 {
            worst_axial = worst_axial.max((u.x - exact.x).abs() / exact.x.abs());
        }
        for k in 1..3 {
            if rest[k] > 0.0 {
                worst_lateral = worst_lateral.max((u[k] - exact[k]).abs() / exact[k].abs());
            }
        }
    }
    // The bound: 1e-8 relative (a direct solve of the exact discrete problem).
    assert!(
        worst_axial < 1e-8 && worst_lateral < 1e-8,
        "axial {worst_axial:e}, lateral {worst_lateral:e}"
    );
}

#[test]
fn uniaxial_tension_matches_hooke_in_2d_plane_stress_and_strain() {
    let (e, nu, sigma) = (2.0e6, 0.3, 1.0e3);
    let lame = Lame::from_young_poisson(e, nu).unwrap();
    for (mode, axial, lateral) in [
        (PlaneMode::PlaneStress, sigma / e, -nu * sigma / e),
        (
            PlaneMode::PlaneStrain,
            sigma * (1.0 - nu * nu) / e,
            -nu * (1.0 + nu) * sigma / e,
        ),
    ] {
        let material = MaterialModel::LinearIsotropic(LinearIsotropic::new(lame.for_plane(mode)));
        let pairs = uniaxial(common::grid2([1.0, 0.25], [8, 2]), material, sigma);
        for (rest, x) in pairs {
            let u = x - rest;
            if rest.x > 0.0 {
                assert!(
                    (u.x / rest.x - axial).abs() < 1e-8 * axial.abs(),
                    "{mode:?}"
                );
            }
            if rest.y > 0.0 {
                assert!(
                    (u.y / rest.y - lateral).abs() < 1e-8 * lateral.abs(),
                    "{mode:?}"
                );
            }
        }
    }
}

/// Mean tip deflection of a clamped cantilever (length 1, square section
/// 0.1) under a uniform shear traction P/A on its free end.
fn cantilever_tip(refinement: usize, e: f64, nu: f64, load: f64) -> f64 {
    let (l, h) = (1.0, 0.1);
    let mesh = common::grid3([l, h, h], [10 * refinement, refinement, refinement]);
    let mut desc = DeformableDesc::new("cantilever", mesh, linear(e, nu), 1.0);
    common::clamp_x0(&mut desc);
    let tip = Region::HalfSpace {
        point: Vector::<3>::new(l, 0.0, 0.0),
        normal: Vector::<3>::x(),
    };
    let facets = tip.select_facets(&desc.mesh);
    let tip_nodes = tip.select_nodes(&desc.mesh);
    desc.loads.push(Load::Traction {
        facets,
        traction: Vector::<3>::new(0.0, -load / (h * h), 0.0),
    });
    let mut model = Model::new(Vector::<3>::zeros());
    model.add_deformable(desc).unwrap();
    let mut state = model.initial_state();
    solve_static(
        &model,
        &mut state,
        &NewtonSettings {
            tolerance: 1e-8,
            max_iterations: 5,
            linear_solver: piola::integrator::LinearSolver::Auto,
        },
        1,
    )
    .unwrap();
    let s = &state.deformables[0];
    let rest = &model.deformables[0].mesh.positions;
    -tip_nodes
        .iter()
        .map(|&n| s.positions[n as usize].y - rest[n as usize].y)
        .sum::<f64>()
        / tip_nodes.len() as f64
}

#[test]
fn cantilever_tip_deflection_converges_to_timoshenko() {
    let (e, nu, load) = (1.0e7, 0.3, 1.0);
    let (l, h): (f64, f64) = (1.0, 0.1);
    let i = h * h.powi(3) / 12.0;
    let g = e / (2.0 * (1.0 + nu));
    // Cowper's shear coefficient of a rectangular section.
    let kappa = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu);
    let exact = load * l.powi(3) / (3.0 * e * i) + load * l / (kappa * g * h * h);
    let levels = [1, 2, 4, 8];
    let tips: Vec<f64> = levels
        .iter()
        .map(|&r| cantilever_tip(r, e, nu, load))
        .collect();
    let errors: Vec<f64> = tips.iter().map(|t| (t - exact).abs() / exact).collect();
    println!("exact {exact:.6e}; tips {tips:?}; relative errors {errors:?}");
    // Linear tetrahedra lock in bending: the coarsest mesh is far too stiff ...
    assert!(errors[0] > 0.3, "coarse error {}", errors[0]);
    // ... and the error falls with every refinement.
    for w in errors.windows(2) {
        assert!(w[1] < w[0], "{errors:?}");
    }
    // Richardson extrapolation of the two finest levels, second order in h.
    // It is applied to the stiffness k_h = P / delta_h: locking makes
    // delta_h ~ delta / (1 + c h^2), so k_h is already in its asymptotic
    // h^2 regime (successive differences shrink by ~4, checked here) while
    // delta_h itself is not yet (they shrink by ~2 to 3).
    let k: Vec<f64> = tips.iter().map(|t| load / t).collect();
    let ratio = (k[2] - k[1]) / (k[3] - k[2]);
    assert!(
        (ratio - 4.0).abs() < 0.5,
        "stiffness not in the h^2 regime: ratio {ratio}"
    );
    let k_extrapolated = k[3] - (k[2] - k[3]) / 3.0;
    let richardson = load / k_extrapolated;
    let rich_err = (richardson - exact).abs() / exact;
    let naive = tips[3] + (tips[3] - tips[2]) / 3.0;
    println!(
        "stiffness ratio {ratio:.3}; extrapolated tip {richardson:.6e} (error {rich_err:.4}); deflection-extrapolated {naive:.6e} (error {:.4})",
        (naive - exact).abs() / exact
    );
    assert!(rich_err < 0.02, "Richardson error {rich_err}");
}
