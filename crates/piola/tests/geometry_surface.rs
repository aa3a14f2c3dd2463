//! Closed surface meshes: exact signed distance against analytic shapes,
//! sign on a non-convex torus and ring, the cylinder's enclosed volume, the
//! sampled grid and its gradient, and rejection of invalid surfaces.

use crate::common;

use common::Rng;
use piola::geometry::{Aabb, SdfGrid, Shape, SurfaceMesh};
use piola::mesh_gen::{box_surface, cylinder_surface, icosphere, polygon, torus};
use piola::Vector;

/// Largest gap between a polyhedron inscribed in the unit-centred sphere of
/// `radius` and that sphere: radius minus the distance from the centre to
/// the nearest face.
fn inscribed_gap(mesh: &SurfaceMesh<3>, radius: f64) -> f64 {
    let origin = Vector::<3>::zeros();
    let inner = mesh.nearest_point(&origin).point.norm();
    radius - inner
}

#[test]
fn sphere_mesh_distance_is_bracketed_by_the_analytic_spheres() {
    let mesh = icosphere(1.0, 4).unwrap();
    let ball = Shape::<3>::Ball { radius: 1.0 };
    let gap = inscribed_gap(&mesh, 1.0);
    // 5120 faces: the largest (circumradius ~0.048) have a sagitta of
    // about 0.048^2 / 2 = 1.2e-3.
    assert!(gap > 0.0 && gap < 1.5e-3, "gap {gap}");
    let mut rng = Rng::new(7);
    for _ in 0..2000 {
        let x = 1.6 * rng.vector::<3>();
        let exact = ball.signed_distance(&x).distance;
        let d = mesh.signed_distance(&x).distance;
        // The convex polyhedron lies between the ball of radius 1 - gap and
        // the unit ball, and the signed distance is monotone in inclusion:
        // exact <= d <= exact + gap (1e-12 for rounding of the projections).
        assert!(
            d >= exact - 1e-12 && d <= exact + gap + 1e-12,
            "x {x:?}: {d} vs {exact}"
        );
    }
}

#[test]
fn box_mesh_matches_the_analytic_box() {
    let h = Vector::<3>::new(0.5, 0.3, 0.8);
    let mesh = box_surface(h).unwrap();
    let shape = Shape::<3>::Box { half_extents: h };
    assert!((mesh.enclosed_measure() - 8.0 * 0.5 * 0.3 * 0.8).abs() < 1e-15);
    let mut rng = Rng::new(11);
    let mut normals_compared = 0;
    for _ in 0..2000 {
        let x = 1.2 * rng.vector::<3>();
        let a = shape.signed_distance(&x);
        let m = mesh.signed_distance(&x);
        // Same surface, different arithmetic: agreement to rounding.
        assert!((a.distance - m.distance).abs() < 1e-14, "x {x:?}");
        // Inside near the medial axis two faces are nearly equidistant and
        // either normal is right; compare where the nearest face is clear.
        let q: Vec<f64> = (0..3).map(|k| x[k].abs() - h[k]).collect();
        let mut sorted = q.clone();
        sorted.sort_by(f64::total_cmp);
        if a.distance > 0.0 || sorted[2] - sorted[1] > 1e-9 {
            assert!((a.normal - m.normal).norm() < 1e-12, "x {x:?}");
            normals_compared += 1;
        }
    }
    assert!(normals_compared > 1900);
}

#[test]
fn cylinder_mesh_encloses_the_inscribed_prism() {
    let (r, height) = (0.4, 1.5);
    let exact = std::f64::consts::PI * r * r * height;
    for segments in [3, 16, 64] {
        // SurfaceMesh::new accepted it: closed, manifold, outward.
        let mesh = cylinder_surface(r, height, segments).unwrap();
        assert_eq!(mesh.face_count(), 4 * segments);
        let b = mesh.bounds();
        assert!(b.min.y == 0.0 && b.max.y == height, "{b:?}");
        // The cross-section is the inscribed n-gon of area
        // n r^2 sin(2 pi / n) / 2, which is pi r^2 (1 - x^2 / 6 + ...) for
        // x = 2 pi / n, short of the disc by at most x^2 / 6.
        let x = std::f64::consts::TAU / segments as f64;
        let prism = 0.5 * segments as f64 * r * r * x.sin() * height;
        let volume = mesh.enclosed_measure();
        assert!(
            (volume - prism).abs() < 1e-14 * prism,
            "{volume} vs {prism}"
        );
        assert!(volume < exact && exact - volume <= x * x / 6.0 * exact);
    }
    assert!(cylinder_surface(r, height, 2).is_err());
    assert!(cylinder_surface(0.0, height, 8).is_err());
}

fn torus_distance(x: &Vector<3>, major: f64, minor: f64) -> f64 {
    let rho = (x.x * x.x + x.y * x.y).sqrt();
    ((rho - major).powi(2) + x.z * x.z).sqrt() - minor
}

#[test]
fn torus_sign_and_distance_and_gradient() {
    let (major, minor) = (1.0, 0.35);
    let mesh = torus(major, minor, 96, 48).unwrap();
    // Vertices lie on the torus; faces deviate from it by at most the
    // sagitta of their edges: (2 pi 1.35 / 96)^2 / 8 / 0.65 + (2 pi 0.35 /
    // 48)^2 / 8 / 0.35 < 0.006 (radius of curvature at least R - r).
    let deviation = 0.006;
    // The hole is outside, 0.65 from the tube.
    let centre = mesh.signed_distance(&Vector::<3>::zeros());
    assert!(
        (centre.distance - (major - minor)).abs() < deviation,
        "{centre:?}"
    );
    let mut rng = Rng::new(3);
    let (mut inside, mut outside, mut smooth) = (0, 0, 0);
    for _ in 0..3000 {
        let x = Vector::<3>::new(
            1.5 * rng.uniform(),
            1.5 * rng.uniform(),
            0.5 * rng.uniform(),
        );
        let exact = torus_distance(&x, major, minor);
        let sd = mesh.signed_distance(&x);
        assert!(
            (sd.distance - exact).abs() < deviation,
            "x {x:?}: {} vs {exact}",
            sd.distance
        );
        if exact.abs() > deviation {
            assert_eq!(sd.distance < 0.0, exact < 0.0, "sign at {x:?}");
            if exact < 0.0 {
                inside += 1
            } else {
                outside += 1
            }
        }
        // Central differences of the exact mesh distance: the normal is its
        // gradient wherever it is smooth (error O(step) = 1e-6 there).
        let step = 1e-6;
        let fd = Vector::<3>::from_fn(|k, _| {
            let mut e = Vector::<3>::zeros();
            e[k] = step;
            (mesh.signed_distance(&(x + e)).distance - mesh.signed_distance(&(x - e)).distance)
                / (2.0 * step)
        });
        if (fd.norm() - 1.0).abs() < 1e-6 {
            assert!((fd - sd.normal).norm() < 1e-5, "x {x:?}");
            smooth += 1;
        }
    }
    assert!(
        inside > 300 && outside > 1500 && smooth > 2500,
        "{inside} {outside} {smooth}"
    );
}

#[test]
fn ring_polygon_sign_and_distance() {
    let (mut vertices, mut faces) = polygon(Vector::<2>::zeros(), 1.0, 256, false);
    let (hole_v, hole_f) = polygon(Vector::<2>::zeros(), 0.5, 128, true);
    let offset = vertices.len() as u32;
    vertices.extend(hole_v);
    faces.extend(hole_f.iter().map(|i| i + offset));
    let ring = SurfaceMesh::<2>::new(vertices, faces).unwrap();
    // Inscribed polygons: chord sagittas 1 (1 - cos(pi/256)) = 7.5e-5 and
    // 0.5 (1 - cos(pi/128)) = 1.5e-4.
    let deviation = 0.5 * (1.0 - (std::f64::consts::PI / 128.0).cos()) + 1e-12;
    let area = std::f64::consts::PI * (1.0 - 0.25);
    assert!((ring.enclosed_measure() - area).abs() < 2.0 * std::f64::consts::TAU * deviation);
    let mut rng = Rng::new(5);
    for _ in 0..2000 {
        let x = 1.3 * rng.vector::<2>();
        let r = x.norm();
        let exact = (r - 1.0).max(0.5 - r);
        let d = ring.signed_distance(&x).distance;
        assert!((d - exact).abs() < deviation, "x {x:?}: {d} vs {exact}");
        if exact.abs() > deviation {
            assert_eq!(d < 0.0, exact < 0.0, "sign at {x:?}");
        }
    }
    assert!(ring.signed_distance(&Vector::<2>::zeros()).distance > 0.49);
}

#[test]
fn sampled_grid_interpolates_within_the_trilinear_bound() {
    let spacing = 0.025;
    let ball = Shape::<3>::Ball { radius: 1.0 };
    let bounds = Aabb {
        min: Vector::<3>::repeat(-1.2),
        max: Vector::<3>::repeat(1.2),
    };
    let grid = SdfGrid::sample(&bounds, spacing, |x| ball.signed_distance(x).distance).unwrap();
    let mut rng = Rng::new(17);
    let mut checked = 0;
    while checked < 1000 {
        let x = 1.15 * rng.vector::<3>();
        let r = x.norm();
        if r < 0.6 {
            continue;
        }
        checked += 1;
        let sd = grid.signed_distance(&x);
        // Tensor-product linear interpolation errs by at most h^2/8 times the
        // sum of |d2 phi / dx_k^2| <= 1/r over the cell (r >= 0.6 - sqrt(3) h).
        let r_min = r - 3f64.sqrt() * spacing;
        let bound = 3.0 * spacing * spacing / (8.0 * r_min);
        assert!((sd.distance - (r - 1.0)).abs() <= bound, "x {x:?}");
        // The interpolant's gradient errs by at most sqrt(3) h max|phi''|
        // per unit gradient; the unit normal by twice that.
        assert!((sd.normal - x / r).norm() <= 2.0 * 3f64.sqrt() * spacing / r_min);
        // Finite differences of the interpolant inside one cell are exact
        // up to rounding: it is linear along each axis (1e-6 covers the
        // 1e-16 / 1e-7 cancellation).
        let (_, gradient) = grid.value_and_gradient(&x);
        let step = 1e-7;
        for k in 0..3 {
            let mut e = Vector::<3>::zeros();
            e[k] = step;
            let cell = |y: &Vector<3>| ((y[k] + 1.2) / spacing).floor();
            if cell(&(x + e)) != cell(&(x - e)) {
                continue;
            }
            let fd = (grid.value_and_gradient(&(x + e)).0 - grid.value_and_gradient(&(x - e)).0)
                / (2.0 * step);
            assert!((fd - gradient[k]).abs() < 1e-6, "x {x:?} axis {k}");
        }
    }
    // Outside the grid the extension phi(c) + |x - c| is exact along a
    // radius of a sphere (up to the interpolation error at c).
    let far = grid.signed_distance(&Vector::<3>::new(3.0, 0.0, 0.0));
    assert!((far.distance - 2.0).abs() < 3.0 * spacing * spacing / 8.0);
    // Its normal carries the tangential gradient of the interpolant at c,
    // bounded like the normals above (r = 1.2 there).
    assert!((far.normal - Vector::<3>::x()).norm() < 2.0 * 3f64.sqrt() * spacing / 1.2);
}

#[test]
fn grid_of_a_mesh_agrees_with_its_exact_distance() {
    let mesh = icosphere(1.0, 3).unwrap();
    let gap = inscribed_gap(&mesh, 1.0);
    let spacing = 0.05;
    let grid = SdfGrid::from_surface(&mesh, spacing, 0.3).unwrap();
    let b = grid.bounds();
    assert!(b.min.iter().all(|&m| m <= -1.3 + 1e-12) && b.max.iter().all(|&m| m >= 1.3 - 1e-12));
    let mut rng = Rng::new(23);
    for _ in 0..500 {
        let x = 1.25 * rng.vector::<3>();
        let r = x.norm();
        if r < 0.6 {
            continue;
        }
        // Node values lie in [ball, ball + gap]; interpolation with
        // non-negative weights keeps that, plus the ball's own trilinear
        // error bound.
        let interp = 3.0 * spacing * spacing / (8.0 * (r - 3f64.sqrt() * spacing));
        let d = grid.signed_distance(&x).distance;
        assert!(
            d >= r - 1.0 - interp && d <= r - 1.0 + gap + interp,
            "x {x:?}"
        );
    }
}

fn message<const D: usize>(vertices: Vec<Vector<D>>, faces: Vec<u32>) -> String
where
    piola::Dim<D>: piola::geometry::SurfaceSpatial<D>,
{
    SurfaceMesh::<D>::new(vertices, faces)
        .unwrap_err()
        .to_string()
}

fn tetrahedron(offset: Vector<3>) -> (Vec<Vector<3>>, Vec<u32>) {
    let v = vec![
        offset,
        offset + Vector::<3>::x(),
        offset + Vector::<3>::y(),
        offset + Vector::<3>::z(),
    ];
    (v, vec![0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3])
}

#[test]
fn invalid_surfaces_are_rejected_with_the_defect_named() {
    let (v, f) = tetrahedron(Vector::<3>::zeros());
    assert!(SurfaceMesh::<3>::new(v.clone(), f.clone()).is_ok());
    let open = message(v.clone(), f[..9].to_vec());
    assert!(open.starts_with("open surface: edge"), "{open}");
    let mut flipped = f.clone();
    flipped.swap(0, 1);
    let m = message(v.clone(), flipped);
    assert!(
        m.starts_with("inconsistent orientation: face 0 and face"),
        "{m}"
    );
    let inward: Vec<u32> = f.chunks(3).flat_map(|t| [t[0], t[2], t[1]]).collect();
    let m = message(v.clone(), inward);
    assert!(m.starts_with("faces are oriented inward"), "{m}");
    let mut triple = f.clone();
    triple.extend_from_slice(&[0, 2, 1]);
    let m = message(v.clone(), triple);
    assert!(m.starts_with("non-manifold surface: edge"), "{m}");
    let mut nan = v.clone();
    nan[2].y = f64::NAN;
    assert!(message(nan, f.clone()).starts_with("vertex 2: coordinates"));
    let mut out_of_range = f.clone();
    out_of_range[4] = 9;
    let m = message(v.clone(), out_of_range);
    assert_eq!(
        m,
        "face 1: vertex index 9 out of range (surface has 4 vertices)"
    );
    let mut flat = v.clone();
    flat[3] = Vector::<3>::new(0.25, 0.25, 0.0);
    let m = message(flat, f.clone());
    assert!(m.contains("degenerate") || m.contains("inward"), "{m}");
    // Two tetrahedra through each other.
    let (v2, f2) = tetrahedron(Vector::<3>::new(0.2, 0.2, 0.2));
    let mut both_v = v.clone();
    both_v.extend(v2);
    let mut both_f = f.clone();
    both_f.extend(f2.iter().map(|i| i + 4));
    let m = message(both_v, both_f);
    assert!(m.starts_with("self-intersecting surface: face "), "{m}");
    // Two tetrahedra touching at one vertex (a pinch point).
    let (v3, f3) = tetrahedron(Vector::<3>::new(1.0, 0.0, 0.0));
    let mut pinch_v = v.clone();
    pinch_v.extend(v3[1..].iter().copied());
    let mut pinch_f = f.clone();
    let remap = |i: u32| if i == 0 { 1 } else { i + 3 };
    pinch_f.extend(f3.iter().map(|&i| remap(i)));
    let m = message(pinch_v, pinch_f);
    assert!(m.contains("do not form a single fan"), "{m}");
    // 2D: a bow-tie quadrilateral and an open polyline.
    let bowtie = vec![
        Vector::<2>::new(0.0, 0.0),
        Vector::<2>::new(1.0, 1.0),
        Vector::<2>::new(1.0, 0.0),
        Vector::<2>::new(0.0, 1.0),
    ];
    let m = message(bowtie.clone(), vec![0, 2, 2, 3, 3, 1, 1, 0]);
    assert!(
        m.starts_with("self-intersecting surface: face 0 and face 2") || m.contains("inward"),
        "{m}"
    );
    let m = message(bowtie, vec![0, 2, 2, 1, 1, 3]);
    assert!(m.starts_with("open surface: vertex"), "{m}");
}
