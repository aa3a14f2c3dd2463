//! Nodal values of per-element fields (`deformable/nodal_values.rs`): the
//! L2 projection checked against a consistent mass matrix assembled
//! independently by quadrature, the volume average by hand, and both
//! exact on constant fields.

use crate::common;

use common::Rng;
use piola::deformable::{nodal_values, DeformableDesc, DeformableModel, NodalMethod, SimplexMesh};
use piola::material::{Lame, LinearIsotropic, MaterialModel};
use piola::{Dim, Spatial};

fn body<const D: usize>(mesh: SimplexMesh<D>) -> DeformableModel<D>
where
    Dim<D>: Spatial<D>,
{
    let material = MaterialModel::LinearIsotropic(LinearIsotropic::new(
        Lame::from_young_poisson(1e5, 0.3).unwrap(),
    ));
    DeformableModel::new(DeformableDesc::new("b", mesh, material, 1.0)).unwrap()
}

/// A grid whose interior nodes are moved by up to a fifth of a cell.
fn irregular<const D: usize>(mut mesh: SimplexMesh<D>, h: f64, rng: &mut Rng) -> SimplexMesh<D>
where
    Dim<D>: Spatial<D>,
{
    let boundary: std::collections::BTreeSet<u32> = mesh
        .boundary_facets()
        .iter()
        .flat_map(|f| f.nodes.clone())
        .collect();
    for (n, p) in mesh.positions.iter_mut().enumerate() {
        if !boundary.contains(&(n as u32)) {
            *p += rng.vector::<D>() * (0.2 * h);
        }
    }
    mesh
}

/// Barycentric points and weights (fractions of the element's measure) of
/// a rule exact for quadratics: the edge midpoints on triangles, the
/// 4-point rule on tetrahedra (Keast).
fn quadrature(d: usize) -> Vec<(Vec<f64>, f64)> {
    if d == 2 {
        vec![
            (vec![0.5, 0.5, 0.0], 1.0 / 3.0),
            (vec![0.0, 0.5, 0.5], 1.0 / 3.0),
            (vec![0.5, 0.0, 0.5], 1.0 / 3.0),
        ]
    } else {
        let (a, b) = (0.585_410_196_624_968_5, 0.138_196_601_125_010_5);
        (0..4)
            .map(|k| ((0..4).map(|i| if i == k { a } else { b }).collect(), 0.25))
            .collect()
    }
}

fn check_projection<const D: usize>(mesh: SimplexMesh<D>, h: f64, seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    let model = body(irregular(mesh, h, &mut rng));
    let m = model.element_count();
    let n = model.node_count();
    // Two components with unrelated values; the others must stay 0.
    let values: Vec<[f64; 9]> = (0..m)
        .map(|_| {
            let mut v = [0.0; 9];
            v[0] = rng.uniform();
            v[1] = 1e3 * rng.uniform() - 500.0;
            v
        })
        .collect();
    let l2 = nodal_values(&model, NodalMethod::L2Projection, &values, 2);
    let average = nodal_values(&model, NodalMethod::VolumeAverage, &values, 2);
    let rule = quadrature(D);
    for k in 0..2 {
        // Residual of the Galerkin equations: r_i = int phi_i (u_h - f).
        let mut residual = vec![0.0; n];
        let mut load = vec![0.0; n];
        // int (u_h - f)^2 for the projection and for the average.
        let (mut error_l2, mut error_average) = (0.0, 0.0);
        for (e, value) in values.iter().enumerate() {
            let nodes = model.mesh.element(e);
            let measure = model.rest_measure[e];
            for (point, weight) in &rule {
                let at = |u: &[[f64; 9]]| -> f64 {
                    nodes
                        .iter()
                        .zip(point)
                        .map(|(&a, phi)| phi * u[a as usize][k])
                        .sum()
                };
                let gap = at(&l2) - value[k];
                error_l2 += weight * measure * gap * gap;
                error_average += weight * measure * (at(&average) - value[k]).powi(2);
                for (&a, phi) in nodes.iter().zip(point) {
                    residual[a as usize] += weight * measure * phi * gap;
                    load[a as usize] += weight * measure * phi * value[k];
                }
            }
        }
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        // The CG stops at 1e-13 of |b|; the quadrature adds rounding.
        assert!(
            norm(&residual) < 1e-12 * norm(&load),
            "{D}D component {k}: residual {} of {}",
            norm(&residual),
            norm(&load)
        );
        // The projection is the best nodal field in L2.
        assert!(error_l2 < error_average, "{D}D: {error_l2} {error_average}");
    }
    for v in l2.iter().chain(&average) {
        assert!(v[2..].iter().all(|&c| c == 0.0));
    }
}

#[test]
fn the_l2_projection_solves_the_consistent_mass_equations() {
    check_projection(common::grid3([1.0, 1.0, 1.0], [5, 4, 3]), 0.25, 3);
    check_projection(common::grid2([1.0, 1.0], [7, 6]), 1.0 / 7.0, 4);
}

#[test]
fn a_constant_field_stays_constant_and_the_average_weights_by_area() {
    let model = body(common::grid3([1.0, 2.0, 1.0], [3, 3, 3]));
    let constant = vec![[-7.25, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]; model.element_count()];
    for method in NodalMethod::ALL {
        for v in nodal_values(&model, method, &constant, 9) {
            // Rounding of sums of a few dozen terms.
            assert!((v[0] + 7.25).abs() < 1e-13 * 7.25, "{method:?} {}", v[0]);
            assert!((v[8] - 1.0).abs() < 1e-13, "{method:?} {}", v[8]);
        }
    }
    // Two triangles on the diagonal of [0, 2] x [0, 1] (areas 1 and 1)
    // and a third of area 1/2 on the right edge: the shared nodes average
    // by area, the others keep their element's value.
    let mesh = SimplexMesh::<2>::new(
        vec![
            piola::Vector::<2>::new(0.0, 0.0),
            piola::Vector::<2>::new(2.0, 0.0),
            piola::Vector::<2>::new(2.0, 1.0),
            piola::Vector::<2>::new(0.0, 1.0),
            piola::Vector::<2>::new(3.0, 1.0),
        ],
        vec![0, 1, 2, 0, 2, 3, 1, 4, 2],
    )
    .unwrap();
    let model = body(mesh);
    let values = [[1.0; 9], [4.0; 9], [10.0; 9]].map(|mut v| {
        v[1..].fill(0.0);
        v
    });
    let average = nodal_values(&model, NodalMethod::VolumeAverage, &values, 1);
    let expected = [
        (1.0 + 4.0) / 2.0,
        (1.0 + 0.5 * 10.0) / 1.5,
        (1.0 + 4.0 + 0.5 * 10.0) / 2.5,
        4.0,
        10.0,
    ];
    for (n, (v, e)) in average.iter().zip(expected).enumerate() {
        assert!((v[0] - e).abs() < 1e-15 * e, "node {n}: {} vs {e}", v[0]);
    }
}
