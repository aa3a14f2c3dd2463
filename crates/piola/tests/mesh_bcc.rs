//! The BCC tetrahedral mesher on a sphere read from an OBJ file, on a
//! torus and on boxes read from ASCII and binary STL: volume against the
//! solid, improving with refinement; a box's edges and corners kept; the
//! same mesh from either STL; every element positively oriented with
//! bounded dihedral angles.

use nalgebra::{Rotation3, Vector3};
use piola::geometry::SurfaceMesh;
use piola::io::{read_obj, read_stl, write_obj, write_stl_ascii, write_stl_binary};
use piola::mesh_gen::{bcc_mesh, box_surface, icosphere, mesh_quality, torus, BccOptions};

fn sphere_from_obj() -> SurfaceMesh<3> {
    let mut obj = Vec::new();
    write_obj(&mut obj, &icosphere(1.0, 4).unwrap()).unwrap();
    read_obj(&obj, "sphere.obj").unwrap()
}

#[test]
fn sphere_volume_converges_and_elements_are_valid() {
    let sphere = sphere_from_obj();
    let exact = 4.0 / 3.0 * std::f64::consts::PI;
    // Measured relative volume errors 5.5%, 1.4%, 0.84% (the 5120-face
    // polyhedron itself is 0.3% smaller than the sphere); the bounds leave
    // a margin above them, the mesher being deterministic.
    let bounds = [(0.4, 0.06), (0.2, 0.02), (0.1, 0.01)];
    let mut errors = Vec::new();
    for (h, bound) in bounds {
        let mesh = bcc_mesh(&sphere, &BccOptions::new(h)).unwrap();
        let q = mesh_quality(&mesh);
        let error = (q.total_measure - exact).abs() / exact;
        assert!(error < bound, "h {h}: volume error {error}");
        assert_eq!(q.inverted, 0);
        assert!(q.min_measure > 0.0);
        // Measured: min 18.5 deg, max 128.6 deg at h = 0.1 (the lattice
        // has 60 and 90); the repair keeps every element's mean ratio
        // above 0.3, which bounds the angles away from 0 and 180.
        assert!(
            q.min_angle_degrees > 15.0 && q.max_angle_degrees < 140.0,
            "h {h}: {q:?}"
        );
        errors.push(error);
    }
    assert!(errors.windows(2).all(|w| w[1] < w[0]), "{errors:?}");
}

#[test]
fn non_convex_torus_mesh_is_valid() {
    let t = torus(1.0, 0.4, 64, 32).unwrap();
    let mesh = bcc_mesh(&t, &BccOptions::new(0.1)).unwrap();
    let q = mesh_quality(&mesh);
    let exact = 2.0 * std::f64::consts::PI.powi(2) * 1.0 * 0.4 * 0.4;
    // Measured 1.7% (tube radius 4 h: as coarse as the sphere at h = 0.25).
    assert!((q.total_measure - exact).abs() / exact < 0.025, "{q:?}");
    assert_eq!(q.inverted, 0);
    // Measured min 25.4 deg, max 134.4 deg.
    assert!(
        q.min_angle_degrees > 15.0 && q.max_angle_degrees < 140.0,
        "{q:?}"
    );
    // Nothing fills the hole: no node within 0.5 of the axis.
    assert!(mesh
        .positions
        .iter()
        .all(|p| (p.x * p.x + p.y * p.y).sqrt() > 0.55));
}

/// A box of `half` extents turned by `rotation` about its centre and moved
/// to `centre`, read back from ASCII and from binary (float32) STL.
fn box_stl(half: [f64; 3], rotation: Rotation3<f64>, centre: [f64; 3]) -> [SurfaceMesh<3>; 2] {
    let b = box_surface(Vector3::from(half)).unwrap();
    let moved = SurfaceMesh::new(
        b.vertices()
            .iter()
            .map(|v| rotation * v + Vector3::from(centre))
            .collect(),
        b.faces().to_vec(),
    )
    .unwrap();
    let (mut ascii, mut binary) = (Vec::new(), Vec::new());
    write_stl_ascii(&mut ascii, &moved).unwrap();
    write_stl_binary(&mut binary, &moved).unwrap();
    [
        read_stl(&ascii, "box.stl").unwrap(),
        read_stl(&binary, "box.stl").unwrap(),
    ]
}

/// The `piola mesh` default: the largest side of the bounding box / 16.
fn default_spacing(s: &SurfaceMesh<3>) -> f64 {
    let b = s.bounds();
    (b.max - b.min).max() / 16.0
}

#[test]
fn a_box_keeps_its_volume_edges_and_corners_and_either_stl_gives_the_same_mesh() {
    let turned = Rotation3::from_euler_angles(0.35, 0.0, 0.5);
    // (half extents, rotation, centre, volume error bound at h = L/16).
    let cases = [
        // Faces on lattice planes, corner at the origin: the box,
        // 2610 tets from ASCII and 2016 from binary STL before the margin
        // of step 2; now both exact to rounding (measured 2e-16).
        (
            [0.1, 0.1, 0.05],
            Rotation3::identity(),
            [0.1, 0.1, 0.05],
            1e-12,
        ),
        // Sides that are no multiple of h: measured exact as well.
        (
            [0.115, 0.085, 0.055],
            Rotation3::identity(),
            [0.3, 0.2, 0.1],
            1e-12,
        ),
        // Turned against the lattice, h = 0.018 is 5.5 cells across the
        // thinnest side: measured 1.69% (1.3% at another turn; 2.0% before
        // creases and corners were snapped): above the 1% that the finer
        // spacings below reach.
        ([0.1, 0.1, 0.05], turned, [0.0, 0.0, 0.0], 0.018),
    ];
    for (half, rotation, centre, bound) in cases {
        let [ascii, binary] = box_stl(half, rotation, centre);
        let exact = 8.0 * half[0] * half[1] * half[2];
        let h = default_spacing(&ascii);
        let [a, b] = [&ascii, &binary].map(|s| bcc_mesh(s, &BccOptions::new(h)).unwrap());
        // Float32 coordinates are 6e-8 relative to 0.4 m at most; the
        // mesher's steps are continuous in them away from its thresholds.
        assert_eq!(a.elements, b.elements, "{half:?} {centre:?}");
        let moved = a
            .positions
            .iter()
            .zip(&b.positions)
            .map(|(p, q)| (p - q).norm())
            .fold(0.0, f64::max);
        assert!(moved < 1e-6, "{half:?} {centre:?}: nodes differ by {moved}");
        let q = mesh_quality(&a);
        let error = (q.total_measure - exact).abs() / exact;
        assert!(error < bound, "{half:?} {centre:?}: volume error {error}");
        assert_eq!(q.inverted, 0);
        // Measured 14.2 deg (turned) to 36.9 deg (aligned); mean ratio
        // at least 0.3 everywhere bounds the angles away from 0 and 180.
        assert!(
            q.min_angle_degrees > 13.0 && q.max_angle_degrees < 155.0,
            "{q:?}"
        );
        if rotation == Rotation3::identity() {
            // Every corner of the box is a node.
            for k in 0..8 {
                let corner = Vector3::from_fn(|i, _| {
                    centre[i] + if k >> i & 1 == 1 { half[i] } else { -half[i] }
                });
                assert!(a.positions.iter().any(|p| (p - corner).norm() < 1e-12));
            }
        }
    }
    // The turned box converges: measured 1.09% at h = 0.0125 (8 cells
    // across the thinnest side), 0.68% at 0.009 and 0.30% at 0.0045.
    let [turned_box, _] = box_stl([0.1, 0.1, 0.05], turned, [0.0; 3]);
    let mut errors = Vec::new();
    for (h, bound) in [(0.0125, 0.012), (0.009, 0.0075)] {
        let q = mesh_quality(&bcc_mesh(&turned_box, &BccOptions::new(h)).unwrap());
        let error = (q.total_measure - 4e-3).abs() / 4e-3;
        assert!(error < bound, "h {h}: volume error {error}");
        errors.push(error);
    }
    assert!(errors[1] < errors[0]);
}

#[test]
fn a_sphere_at_the_default_spacing_keeps_its_volume_to_half_a_percent() {
    let sphere = sphere_from_obj();
    let mesh = bcc_mesh(&sphere, &BccOptions::new(default_spacing(&sphere))).unwrap();
    let enclosed = sphere.enclosed_measure();
    let error = (mesh_quality(&mesh).total_measure - enclosed).abs() / enclosed;
    // Measured 0.43% of the polyhedron's volume (0.65% of the sphere's):
    // boundary facets are chords of the surface.
    assert!(error < 0.005, "volume error {error}");
}
