//! Element-level checks of the finite-volume force of Teran et al. 2003.

use crate::common;

use common::Rng;
use piola::deformable::{
    forces::element_node_forces, DeformableDesc, DeformableModel, SimplexMesh,
};
use piola::material::{Lame, LinearIsotropic, MaterialModel};
use piola::{Matrix, PiolaError, Vector};

fn linear() -> MaterialModel {
    MaterialModel::LinearIsotropic(LinearIsotropic::new(
        Lame::from_young_poisson(1e4, 0.3).unwrap(),
    ))
}

#[test]
fn b_form_equals_the_face_normal_form_in_3d() {
    let mut rng = Rng::new(1);
    for _ in 0..20 {
        let mut x: Vec<Vector<3>> = (0..4).map(|_| rng.vector::<3>()).collect();
        let dm = Matrix::<3>::from_columns(&[x[1] - x[0], x[2] - x[0], x[3] - x[0]]);
        if dm.determinant() < 0.0 {
            x.swap(1, 2);
        }
        if dm.determinant().abs() < 1e-3 {
            continue;
        }
        let mesh = SimplexMesh::new(x.clone(), vec![0, 1, 2, 3]).unwrap();
        let body = DeformableModel::new(DeformableDesc::new("tet", mesh, linear(), 1.0)).unwrap();
        let p = rng.matrix::<3>();
        let g = p * body.b(0);
        let forces_b: Vec<Vector<3>> = (0..4)
            .map(|i| {
                if i == 0 {
                    -(g.column(0) + g.column(1) + g.column(2))
                } else {
                    g.column(i - 1).into_owned()
                }
            })
            .collect();
        let centroid = (x[0] + x[1] + x[2] + x[3]) / 4.0;
        for (i, f_b) in forces_b.iter().enumerate() {
            // The seed's form: f_i = -1/3 P (A1 N1 + A2 N2 + A3 N3) over the three
            // faces that contain node i, with outward area-weighted normals.
            let mut sum = Vector::<3>::zeros();
            for opposite in (0..4).filter(|&o| o != i) {
                let face: Vec<usize> = (0..4).filter(|&a| a != opposite).collect();
                let mut an = 0.5 * (x[face[1]] - x[face[0]]).cross(&(x[face[2]] - x[face[0]]));
                if an.dot(&(x[face[0]] - centroid)) < 0.0 {
                    an = -an;
                }
                sum += an;
            }
            let f_seed = -(p * sum) / 3.0;
            // Both are the same closed form; rounding only (1e-12 of |P| |x|^2).
            assert!((f_seed - f_b).norm() < 1e-12 * (1.0 + p.norm()), "node {i}");
        }
    }
}

#[test]
fn b_form_equals_the_edge_normal_form_in_2d() {
    let mut rng = Rng::new(2);
    for _ in 0..20 {
        let mut x: Vec<Vector<2>> = (0..3).map(|_| rng.vector::<2>()).collect();
        let dm = Matrix::<2>::from_columns(&[x[1] - x[0], x[2] - x[0]]);
        if dm.determinant() < 0.0 {
            x.swap(1, 2);
        }
        if dm.determinant().abs() < 1e-3 {
            continue;
        }
        let mesh = SimplexMesh::new(x.clone(), vec![0, 1, 2]).unwrap();
        let body = DeformableModel::new(DeformableDesc::new("tri", mesh, linear(), 1.0)).unwrap();
        let p = rng.matrix::<2>();
        let g = p * body.b(0);
        let centroid = (x[0] + x[1] + x[2]) / 3.0;
        for i in 0..3 {
            let f_b = if i == 0 {
                -(g.column(0) + g.column(1))
            } else {
                g.column(i - 1).into_owned()
            };
            // f = -1/2 P (e1 n1 + e2 n2) over the two edges at node i.
            let mut sum = Vector::<2>::zeros();
            for j in (0..3).filter(|&j| j != i) {
                let e = x[j] - x[i];
                let mut en = Vector::<2>::new(e.y, -e.x);
                if en.dot(&((x[i] + x[j]) / 2.0 - centroid)) < 0.0 {
                    en = -en;
                }
                sum += en;
            }
            let f_seed = -(p * sum) / 2.0;
            assert!((f_seed - f_b).norm() < 1e-12 * (1.0 + p.norm()), "node {i}");
        }
    }
}

#[test]
fn degenerate_and_inverted_rest_elements_are_named() {
    let good = [
        Vector::<3>::zeros(),
        Vector::<3>::x(),
        Vector::<3>::y(),
        Vector::<3>::z(),
    ];
    let mut positions = good.to_vec();
    positions.push(Vector::<3>::new(1.0, 1.0, 0.0)); // coplanar with 0, 1, 2
                                                     // Element 0 fine, element 1 flat (all in z = 0), element 2 inverted.
    let elements = vec![0, 1, 2, 3, 0, 1, 2, 4, 0, 2, 1, 3];
    let mesh = SimplexMesh::new(positions.clone(), elements).unwrap();
    let err = DeformableModel::new(DeformableDesc::new("b", mesh, linear(), 1.0)).unwrap_err();
    assert!(
        matches!(err, PiolaError::DegenerateElement { index: 1, .. }),
        "{err}"
    );
    assert!(
        err.to_string()
            .starts_with("body 'b': element 1: rest volume"),
        "{err}"
    );
    let mesh = SimplexMesh::new(positions, vec![0, 1, 2, 3, 0, 2, 1, 3]).unwrap();
    let err = DeformableModel::new(DeformableDesc::new("b", mesh, linear(), 1.0)).unwrap_err();
    assert!(
        err.to_string().contains("element 1") && err.to_string().contains("inverted"),
        "{err}"
    );
    // 2D: a zero-area triangle.
    let tri = vec![
        Vector::<2>::zeros(),
        Vector::<2>::x(),
        Vector::<2>::new(2.0, 0.0),
    ];
    let mesh = SimplexMesh::new(tri, vec![0, 1, 2]).unwrap();
    let err = DeformableModel::new(DeformableDesc::new("t", mesh, linear(), 1.0)).unwrap_err();
    assert!(
        err.to_string()
            .starts_with("body 't': element 0: rest area"),
        "{err}"
    );
    // Structural errors name the element and the index.
    let err = SimplexMesh::<3>::new(good.to_vec(), vec![0, 1, 2, 7]).unwrap_err();
    assert!(
        err.to_string()
            .contains("element 0: node index 7 out of range"),
        "{err}"
    );
    let err = SimplexMesh::<3>::new(good.to_vec(), vec![0, 1, 1, 2]).unwrap_err();
    assert!(
        err.to_string().contains("element 0: node 1 appears twice"),
        "{err}"
    );
}

#[test]
fn lumped_mass_totals_density_times_volume() {
    let mesh = common::grid3([0.4, 0.1, 0.2], [4, 2, 3]);
    let body = DeformableModel::new(DeformableDesc::new("box", mesh, linear(), 1200.0)).unwrap();
    let total: f64 = body.mass.iter().sum();
    // Sum of 144 positive terms: rounding ~1e-15 relative.
    assert!((total - 1200.0 * 0.4 * 0.1 * 0.2).abs() < 1e-12 * total);
}

#[test]
fn element_forces_sum_to_zero() {
    let mut rng = Rng::new(3);
    let mesh = common::grid3([1.0, 1.0, 1.0], [2, 2, 2]);
    let body = DeformableModel::new(DeformableDesc::new("box", mesh, linear(), 1.0)).unwrap();
    let x: Vec<Vector<3>> = body
        .mesh
        .positions
        .iter()
        .map(|p| p + 0.1 * rng.vector::<3>())
        .collect();
    for e in 0..body.element_count() {
        let g = element_node_forces(&body, e, &x, 0.0);
        let sum: Vector<3> = g.iter().sum();
        let scale: f64 = g.iter().map(|f| f.norm()).sum();
        // Node 0 takes minus the others' sum: zero up to one rounding per term.
        assert!(sum.norm() <= 1e-14 * scale.max(1.0));
    }
}
