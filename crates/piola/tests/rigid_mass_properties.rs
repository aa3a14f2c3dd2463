//! Mass properties: primitives, particle sums, closed triangle meshes, the
//! parallel-axis shift, principal frames, and rejection of bad meshes.

use std::f64::consts::PI;

use nalgebra::{Matrix3, UnitQuaternion, Vector2, Vector3};
use piola::rigid::{parallel_axis_shift, MassProperties, RigidSpace};
use piola::{Dim, PiolaError};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn rel_mat(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

/// Analytic values are written here independently of the library formulas;
/// all agree to rounding, so 1e-10 relative (the tolerance) holds
/// with a wide margin.
#[test]
fn primitives_match_analytic_values() {
    let rho = 7.5;
    let (a, b, c) = (0.3, 1.1, 2.4);
    let m = rho * a * b * c;
    let p = MassProperties::cuboid(rho, Vector3::new(a, b, c)).unwrap();
    assert!(rel(p.mass, m) < 1e-10);
    let expect = Matrix3::from_diagonal(&Vector3::new(b * b + c * c, a * a + c * c, a * a + b * b))
        * (m / 12.0);
    assert!(rel_mat(&p.inertia, &expect) < 1e-10);

    let r = 0.7;
    let s = MassProperties::sphere(rho, r).unwrap();
    let ms = rho * 4.0 * PI * r * r * r / 3.0;
    assert!(rel(s.mass, ms) < 1e-10);
    assert!(
        rel_mat(
            &s.inertia,
            &(Matrix3::identity() * (2.0 * ms * r * r / 5.0))
        ) < 1e-10
    );

    let h = 1.9;
    let cy = MassProperties::cylinder(rho, r, h).unwrap();
    let mc = rho * PI * r * r * h;
    assert!(rel(cy.mass, mc) < 1e-10);
    let ixx = mc * (3.0 * r * r + h * h) / 12.0;
    assert!(
        rel_mat(
            &cy.inertia,
            &Matrix3::from_diagonal(&Vector3::new(ixx, ixx, mc * r * r / 2.0))
        ) < 1e-10
    );

    // A capsule of zero length is the sphere; in general its mass and axial
    // inertia are the cylinder's plus the sphere's.
    let cap0 = MassProperties::capsule(rho, r, 0.0).unwrap();
    assert!(rel_mat(&cap0.inertia, &s.inertia) < 1e-12);
    let cap = MassProperties::capsule(rho, r, h).unwrap();
    assert!(rel(cap.mass, mc + ms) < 1e-12);
    assert!(rel(cap.inertia[(2, 2)], cy.inertia[(2, 2)] + s.inertia[(2, 2)]) < 1e-12);
    // Transverse: each hemisphere (mass ms/2, COM 3r/8 from the face) is
    // 2/5 (ms/2) r^2 - (ms/2)(3r/8)^2 about its COM, shifted by h/2 + 3r/8.
    let hemi_com = 2.0 / 5.0 * (ms / 2.0) * r * r - (ms / 2.0) * (3.0 * r / 8.0).powi(2);
    let cap_xx = ixx + 2.0 * (hemi_com + (ms / 2.0) * (h / 2.0 + 3.0 * r / 8.0).powi(2));
    assert!(rel(cap.inertia[(0, 0)], cap_xx) < 1e-12);
}

#[test]
fn primitives_2d_match_analytic_values() {
    let rho = 2.0;
    let d = MassProperties::disk(rho, 0.5).unwrap();
    let md = rho * PI * 0.25;
    assert!(rel(d.mass, md) < 1e-10 && rel(d.inertia, md * 0.25 / 2.0) < 1e-10);
    let rect = MassProperties::rectangle(rho, Vector2::new(0.6, 1.4)).unwrap();
    let mr = rho * 0.6 * 1.4;
    assert!(rel(rect.mass, mr) < 1e-10 && rel(rect.inertia, mr * (0.36 + 1.96) / 12.0) < 1e-10);
    // The same rectangle as a polygon, displaced.
    let off = Vector2::new(3.0, -2.0);
    let corners =
        [(-0.3, -0.7), (0.3, -0.7), (0.3, 0.7), (-0.3, 0.7)].map(|(x, y)| Vector2::new(x, y) + off);
    let poly = MassProperties::polygon(rho, &corners).unwrap();
    assert!(rel(poly.mass, mr) < 1e-10 && rel(poly.inertia, rect.inertia) < 1e-10);
    assert!((poly.center_of_mass - off).norm() < 1e-12);
    // A triangle: area |cross|/2, centroid the vertex mean, polar moment
    // about the centroid m (a^2 + b^2 + c^2) / 36 with a, b, c the side lengths.
    let tri = [
        Vector2::new(0.0, 0.0),
        Vector2::new(2.0, 0.2),
        Vector2::new(0.5, 1.5),
    ];
    let t = MassProperties::polygon(rho, &tri).unwrap();
    let area = 0.5 * ((tri[1] - tri[0]).perp(&(tri[2] - tri[0])));
    let sides: f64 = (0..3)
        .map(|i| (tri[(i + 1) % 3] - tri[i]).norm_squared())
        .sum();
    assert!(rel(t.mass, rho * area) < 1e-10);
    assert!(rel(t.inertia, rho * area * sides / 36.0) < 1e-10);
    assert!((t.center_of_mass - (tri[0] + tri[1] + tri[2]) / 3.0).norm() < 1e-12);
    // Clockwise = inside-out.
    let cw = [tri[0], tri[2], tri[1]];
    assert!(
        matches!(MassProperties::polygon(rho, &cw), Err(PiolaError::InvalidInput(msg)) if msg.contains("counter-clockwise"))
    );
}

/// Box of edge lengths `size` centred at `center`, rotated by `rot`, as 12
/// outward-oriented triangles.
fn box_mesh(
    size: Vector3<f64>,
    center: Vector3<f64>,
    rot: &UnitQuaternion<f64>,
) -> (Vec<Vector3<f64>>, Vec<[usize; 3]>) {
    let vertices = (0..8)
        .map(|i| {
            let corner = Vector3::new(
                if i & 1 == 0 { -0.5 } else { 0.5 },
                if i & 2 == 0 { -0.5 } else { 0.5 },
                if i & 4 == 0 { -0.5 } else { 0.5 },
            );
            center + rot * corner.component_mul(&size)
        })
        .collect();
    // Vertex index bits (x, y, z). Each face counter-clockwise from outside.
    let triangles = vec![
        [0, 2, 3],
        [0, 3, 1], // z = -
        [4, 5, 7],
        [4, 7, 6], // z = +
        [0, 1, 5],
        [0, 5, 4], // y = -
        [2, 6, 7],
        [2, 7, 3], // y = +
        [0, 4, 6],
        [0, 6, 2], // x = -
        [1, 3, 7],
        [1, 7, 5], // x = +
    ];
    (vertices, triangles)
}

#[test]
fn closed_box_mesh_matches_analytic_box() {
    let size = Vector3::new(0.4, 1.3, 2.1);
    let center = Vector3::new(5.0, -3.0, 2.0);
    let rot = UnitQuaternion::from_euler_angles(0.4, -0.7, 1.2);
    let (v, t) = box_mesh(size, center, &rot);
    let rho = 1200.0;
    let p = MassProperties::triangle_mesh(rho, &v, &t).unwrap();
    let exact = MassProperties::cuboid(rho, size).unwrap();
    let r = rot.to_rotation_matrix().into_inner();
    // Exact integration: only rounding remains (~1e-15); the issue asks 1e-10.
    assert!(rel(p.mass, exact.mass) < 1e-10);
    assert!((p.center_of_mass - center).norm() < 1e-10 * center.norm());
    assert!(rel_mat(&p.inertia, &(r * exact.inertia * r.transpose())) < 1e-10);
    // Principal frame: sorted moments and a rotation Q with I = Q diag Q^T.
    let pf = p.principal();
    let mut moments = [
        exact.inertia[(0, 0)],
        exact.inertia[(1, 1)],
        exact.inertia[(2, 2)],
    ];
    moments.sort_by(f64::total_cmp);
    for (got, want) in pf.moments.iter().zip(moments) {
        assert!(rel(*got, want) < 1e-10);
    }
    let q = pf.rotation.to_rotation_matrix().into_inner();
    assert!(
        rel_mat(
            &(q * Matrix3::from_diagonal(&pf.moments) * q.transpose()),
            &p.inertia
        ) < 1e-10
    );
}

#[test]
fn principal_frame_recovers_rotation() {
    let rot = UnitQuaternion::from_euler_angles(-0.3, 0.9, 2.2);
    let r = rot.to_rotation_matrix().into_inner();
    let inertia = r * Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 3.0)) * r.transpose();
    let (moments, q) = <Dim<3> as RigidSpace<3>>::principal_frame(&inertia);
    // Symmetric eigensolver accuracy ~1e-15 for a well-separated spectrum.
    assert!((moments - Vector3::new(1.0, 2.0, 3.0)).norm() < 1e-12);
    let qm = q.to_rotation_matrix().into_inner();
    // Each principal axis agrees with the generating rotation up to sign.
    for k in 0..3 {
        assert!((qm.column(k).dot(&r.column(k)).abs() - 1.0).abs() < 1e-12);
    }
    assert!((qm.determinant() - 1.0).abs() < 1e-12);
}

/// Particles at the centres of an n^3 grid of cells: the midpoint sum of
/// x^2 over a cell row of length a is exactly `a^2/12 (1 - 1/n^2)` per unit
/// mass, so the particle inertia equals the box inertia with every a^2
/// replaced by a^2 (1 - 1/n^2), and converges to it as 1/n^2.
#[test]
fn particle_grid_converges_to_box_inertia() {
    let size = Vector3::new(1.0, 2.0, 3.0);
    let mass = 6.0;
    let exact = MassProperties::cuboid(mass / (size.x * size.y * size.z), size).unwrap();
    let offset = Vector3::new(0.3, 0.1, -0.2);
    let mut previous_error = f64::INFINITY;
    for n in [4usize, 8, 16, 32] {
        let mut pos = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let u = Vector3::new(i as f64, j as f64, k as f64).add_scalar(0.5) / n as f64;
                    pos.push(offset + (u - Vector3::repeat(0.5)).component_mul(&size));
                }
            }
        }
        let masses = vec![mass / pos.len() as f64; pos.len()];
        let p = MassProperties::from_particles(&masses, &pos).unwrap();
        let nn = (n * n) as f64;
        let discrete = MassProperties::cuboid(
            mass / (size.x * size.y * size.z),
            size * (1.0 - 1.0 / nn).sqrt(),
        )
        .unwrap();
        // Closed-form discrete sum: exact up to rounding of n^3 terms (~1e-13).
        assert!(
            rel_mat(
                &p.inertia,
                &(discrete.inertia * (exact.mass / discrete.mass))
            ) < 1e-10,
            "n = {n}"
        );
        assert!((p.center_of_mass - offset).norm() < 1e-12);
        let error = rel_mat(&p.inertia, &exact.inertia);
        // Second-order convergence: the error falls 4x per doubling (equal to 1/n^2 here).
        assert!(
            error < 1.0 / nn + 1e-12 && error < previous_error / 3.9,
            "n = {n}: {error}"
        );
        previous_error = error;
    }
}

#[test]
fn parallel_axis_shift_matches_direct_sum() {
    let masses = [1.0, 2.5, 0.7, 1.3];
    let pts = [
        Vector3::new(0.1, 0.2, 0.3),
        Vector3::new(-1.0, 0.5, 0.0),
        Vector3::new(0.4, -0.8, 1.2),
        Vector3::new(0.9, 0.9, -0.5),
    ];
    let p = MassProperties::from_particles(&masses, &pts).unwrap();
    let o = Vector3::new(2.0, -1.0, 0.5);
    let direct = masses
        .iter()
        .zip(&pts)
        .fold(Matrix3::zeros(), |acc, (m, x)| {
            let r = x - o;
            acc + (Matrix3::identity() * r.norm_squared() - r * r.transpose()) * *m
        });
    // A few O(10) terms: rounding ~1e-15 relative.
    assert!(rel_mat(&p.inertia_about(&o), &direct) < 1e-12);
    assert!(
        rel_mat(
            &parallel_axis_shift::<3>(&p.inertia, p.mass, &(p.center_of_mass - o)),
            &direct
        ) < 1e-12
    );
    // 2D: I_o = I_com + m d^2.
    let p2 = MassProperties::disk(1.0, 0.5).unwrap();
    let d = Vector2::new(0.3, 0.4);
    assert!(rel(p2.inertia_about(&d), p2.inertia + p2.mass * 0.25) < 1e-14);
    // Combining two halves of a box gives the box.
    let half = MassProperties::cuboid(2.0, Vector3::new(0.5, 1.0, 1.0)).unwrap();
    let mut left = half;
    left.center_of_mass.x = -0.25;
    let mut right = half;
    right.center_of_mass.x = 0.25;
    let whole = MassProperties::cuboid(2.0, Vector3::new(1.0, 1.0, 1.0)).unwrap();
    assert!(rel_mat(&left.combine(&right).inertia, &whole.inertia) < 1e-14);
}

#[test]
fn bad_meshes_are_rejected() {
    let (v, t) = box_mesh(
        Vector3::new(1.0, 1.0, 1.0),
        Vector3::zeros(),
        &UnitQuaternion::identity(),
    );
    // Open: drop the last face [1, 7, 5].
    let open = &t[..t.len() - 1];
    match MassProperties::triangle_mesh(1.0, &v, open) {
        Err(PiolaError::InvalidInput(msg)) => {
            assert!(
                msg.contains("not closed") && msg.contains("edge ("),
                "{msg}"
            );
            println!("open mesh: {msg}");
        }
        other => panic!("open mesh accepted: {other:?}"),
    }
    // Inside-out: every face reversed.
    let flipped: Vec<[usize; 3]> = t.iter().map(|f| [f[0], f[2], f[1]]).collect();
    match MassProperties::triangle_mesh(1.0, &v, &flipped) {
        Err(PiolaError::InvalidInput(msg)) => {
            assert!(msg.contains("inside-out") && msg.contains("-1.0"), "{msg}");
            println!("inside-out mesh: {msg}");
        }
        other => panic!("inside-out mesh accepted: {other:?}"),
    }
    // One face reversed: an edge used twice in the same direction.
    let mut one = t.clone();
    one[3] = [one[3][0], one[3][2], one[3][1]];
    match MassProperties::triangle_mesh(1.0, &v, &one) {
        Err(PiolaError::InvalidInput(msg)) => assert!(msg.contains("same direction"), "{msg}"),
        other => panic!("inconsistent mesh accepted: {other:?}"),
    }
    // Out-of-range index.
    let mut bad = t.clone();
    bad[0][1] = 99;
    assert!(
        matches!(MassProperties::triangle_mesh(1.0, &v, &bad), Err(PiolaError::InvalidInput(msg)) if msg.contains("vertex 99"))
    );
}
