//! Scene files build the Model they describe: placement, materials, meshes
//! from every source, boundary conditions, initial state, frame schedule,
//! and errors at JSON paths.

use crate::common;

use std::path::{Path, PathBuf};

use common::Rng;
use piola::deformable::SimplexMesh;
use piola::io::mesh_file::write_volume_mesh;
use piola::io::{write_obj, FileEncoding, VolumeMesh};
use piola::material::{Lame, LinearIsotropic, MaterialModel, PlaneMode};
use piola::mesh_gen::{bcc_mesh, mesh_quality, torus, BccOptions};
use piola::scene::{FrameSchedule, IntegratorChoice, SceneFile};
use piola::{Dim, Spatial, Vector};

fn parse(text: &str) -> SceneFile {
    SceneFile::parse(text, Path::new("test.json")).unwrap()
}

fn scene_2d(body: &str) -> String {
    format!(
        r#"{{ "settings": {{ "dimension": 2, "duration": 1, "frame_rate": 10, "dt": 0.01,
              "integrator": {{ "implicit": {{}} }} }},
            "materials": {{ "gel": {{ "density": 10, "plane_mode": "plane_stress",
              "model": {{ "linear": {{ "youngs_modulus": 1e4, "poisson_ratio": 0.3 }} }} }} }},
            "bodies": [ {body} ] }}"#
    )
}

fn scene_3d(body: &str) -> String {
    format!(
        r#"{{ "settings": {{ "dimension": 3, "duration": 1, "frame_rate": 10, "dt": 0.01,
              "integrator": {{ "implicit": {{}} }} }},
            "materials": {{ "gel": {{ "density": 10,
              "model": {{ "linear": {{ "youngs_modulus": 1e4, "poisson_ratio": 0.3 }} }} }} }},
            "bodies": [ {body} ] }}"#
    )
}

/// A temporary scene directory with a `meshes/` folder for the files a scene
/// refers to.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("piola-{name}-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    dir
}

/// The rest mesh of the only body of the scene `text`, saved as `dir/scene.json`.
fn body_mesh<const D: usize>(dir: &Path, text: &str) -> SimplexMesh<D>
where
    Dim<D>: Spatial<D>,
{
    let scene = dir.join("scene.json");
    std::fs::write(&scene, text).unwrap();
    let built = SceneFile::load(&scene).unwrap().build::<D>().unwrap();
    built.model.deformables[0].mesh.clone()
}

#[test]
fn transform_scales_then_rotates_then_translates() {
    let file = parse(
        r#"{ "settings": { "dimension": 3, "duration": 1, "frame_rate": 10,
               "integrator": { "explicit": {} } },
             "bodies": [ {
               "material": { "density": 100, "model": { "corotated": { "youngs_modulus": 1e4, "poisson_ratio": 0.3 } } },
               "mesh": { "box": { "size": [1, 1, 1], "cells": [1, 1, 1] } },
               "transform": { "scale": [2, 1, 1], "rotation": { "axis": [0, 0, 1], "degrees": 90 },
                              "translation": [1, 0, 0] } } ] }"#,
    );
    let built = file.build::<3>().unwrap();
    let body = &built.model.deformables[0];
    // Node 1 of the grid is the corner (1, 0, 0): scaled to (2, 0, 0),
    // rotated to (0, 2, 0), moved to (1, 2, 0). Rounding of cos 90° is 1e-16.
    let corner = body.mesh.positions[1];
    assert!(
        (corner - Vector::<3>::new(1.0, 2.0, 0.0)).norm() < 1e-12,
        "{corner:?}"
    );
    // Mass = density * scaled volume (2 m^3); the lumped sum is exact to rounding.
    let mass: f64 = body.mass.iter().sum();
    assert!((mass - 200.0).abs() < 1e-10, "{mass}");
    assert!(matches!(built.integrator, IntegratorChoice::Explicit { cfl, .. } if cfl == 0.5));
}

#[test]
fn named_and_inline_materials_build_the_same_plane_stress_model() {
    let mesh = r#""mesh": { "rectangle": { "size": [1, 1], "cells": [1, 1] } }"#;
    let inline = r#"{ "density": 10, "plane_mode": "plane_stress",
        "model": { "linear": { "youngs_modulus": 1e4, "poisson_ratio": 0.3 } } }"#;
    let bodies = format!(r#"{{ "material": "gel", {mesh} }}, {{ "material": {inline}, {mesh} }}"#);
    let built = parse(&scene_2d(&bodies)).build::<2>().unwrap();
    let expected = MaterialModel::LinearIsotropic(LinearIsotropic::new(
        Lame::from_young_poisson(1e4, 0.3)
            .unwrap()
            .for_plane(PlaneMode::PlaneStress),
    ));
    for body in &built.model.deformables {
        assert_eq!(body.material, expected);
        assert_eq!(body.density, 10.0);
    }
    assert_eq!(built.model.deformables[1].name, "body 1");
}

#[test]
fn rotation_motion_follows_the_arc_within_the_chord_error() {
    // A unit square whose right edge turns 90 degrees about the origin in 1 s.
    let body = r#"{ "material": "gel", "mesh": { "rectangle": { "size": [1, 1], "cells": [1, 1] } },
        "constraints": [ { "region": { "box": { "min": [1, 0], "max": [1, 1] } },
          "motion": { "rotation": { "center": [0, 0], "degrees": 90, "duration": 1 } } } ] }"#;
    let built = parse(&scene_2d(body)).build::<2>().unwrap();
    let b = &built.model.deformables[0];
    // One constraint per node of the edge: (1, 0) and (1, 1).
    assert_eq!(b.constraints.len(), 2);
    let c = b.constraints.iter().find(|c| c.nodes == [1]).unwrap();
    let rest = b.mesh.positions[1];
    // At the end the node (1, 0) is at (0, 1) to rounding.
    let end = rest + c.motion.offset(1.0);
    assert!((end - Vector::<2>::new(0.0, 1.0)).norm() < 1e-12, "{end:?}");
    // Between keys (2 degrees apart) the node is on the chord: its distance
    // from the centre stays within r (1 - cos 1°) = 1.52e-4 of the radius 1.
    for k in 0..=100 {
        let x = rest + c.motion.offset(k as f64 / 100.0);
        assert!(
            (x.norm() - 1.0).abs() <= 1.53e-4,
            "t = {}: |x| = {}",
            k as f64 / 100.0,
            x.norm()
        );
    }
}

#[test]
fn initial_state_has_the_body_velocity_on_free_axes_and_starts_scripted_motion() {
    let body = r#"{ "material": "gel", "mesh": { "rectangle": { "size": [1, 1], "cells": [1, 1] } },
        "velocity": [3, 4],
        "constraints": [
          { "region": { "box": { "min": [0, 0], "max": [0, 1] } }, "axes": ["x"] },
          { "region": { "box": { "min": [1, 1], "max": [1, 1] } },
            "motion": { "keyframes": [[0, [0.5, 0]], [1, [0, 0]]] } } ] }"#;
    let built = parse(&scene_2d(body)).build::<2>().unwrap();
    let s = &built.state.deformables[0];
    // Grid nodes: 0 = (0,0), 1 = (1,0), 2 = (0,1), 3 = (1,1).
    assert_eq!(s.velocities[0], Vector::<2>::new(0.0, 4.0)); // x is a roller axis
    assert_eq!(s.velocities[1], Vector::<2>::new(3.0, 4.0)); // free
    assert_eq!(s.velocities[3], Vector::<2>::new(0.0, 0.0)); // scripted
    assert_eq!(s.positions[3], Vector::<2>::new(1.5, 1.0)); // keyframe at t = 0
}

#[test]
fn mesh_files_resolve_against_the_scene_directory() {
    let dir = temp_dir("scene-mesh");
    std::fs::write(
        dir.join("meshes/triangle.json"),
        r#"{ "nodes": [[0, 0], [2, 0], [0, 1]], "elements": [[0, 1, 2]] }"#,
    )
    .unwrap();
    let scene = dir.join("scene.json");
    std::fs::write(
        &scene,
        scene_2d(r#"{ "material": "gel", "mesh": { "file": "meshes/triangle.json" } }"#),
    )
    .unwrap();
    let built = SceneFile::load(&scene).unwrap().build::<2>().unwrap();
    // Area 1 m^2 at 10 kg/m^2; lumped masses sum exactly.
    let mass: f64 = built.model.deformables[0].mass.iter().sum();
    assert!((mass - 10.0).abs() < 1e-12);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn volume_mesh_files_give_back_the_mesh_they_were_written_from() {
    let dir = temp_dir("scene-volume-files");
    // A grid with every node moved by up to 1% of a cell, so coordinates
    // use all their digits; the writers print the shortest decimal that
    // reads back to the same double, so the round trip is exact.
    let mut rng = Rng::new(3);
    let mut mesh = common::grid3([0.3, 0.1, 0.2], [3, 1, 2]);
    for p in &mut mesh.positions {
        *p += 1e-3 * rng.vector::<3>();
    }
    let every = ["msh", "node", "vtu", "vtk", "mesh"].map(|e| (e, FileEncoding::Ascii));
    let binary = ["msh", "vtu", "vtk"].map(|e| (e, FileEncoding::Binary));
    for (ext, encoding) in every.into_iter().chain(binary) {
        let file = format!("meshes/block-{encoding:?}.{ext}");
        write_volume_mesh(
            &dir.join(&file),
            &VolumeMesh::from_simplex_mesh(&mesh),
            encoding,
        )
        .unwrap();
        let body = format!(r#"{{ "material": "gel", "mesh": {{ "file": "{file}" }} }}"#);
        let read = body_mesh::<3>(&dir, &scene_3d(&body));
        assert_eq!(read, mesh, "{ext} {encoding:?}");
    }
    let refused = write_volume_mesh(
        &dir.join("meshes/block.mesh"),
        &VolumeMesh::from_simplex_mesh(&mesh),
        FileEncoding::Binary,
    )
    .unwrap_err()
    .to_string();
    assert!(refused.contains("written as text only"), "{refused}");
    let square = common::grid2([0.7, 0.3], [2, 3]);
    write_volume_mesh(
        &dir.join("meshes/square.msh"),
        &VolumeMesh::from_simplex_mesh(&square),
        FileEncoding::Ascii,
    )
    .unwrap();
    let body = r#"{ "material": "gel", "mesh": { "file": "meshes/square.msh" } }"#;
    assert_eq!(body_mesh::<2>(&dir, &scene_2d(body)), square);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Total lumped mass of the only body of `text`, and its bounding box.
fn mass_and_bounds(text: &str) -> (f64, Vector<3>, Vector<3>) {
    let built = parse(text).build::<3>().unwrap();
    let body = &built.model.deformables[0];
    let (mut min, mut max) = (Vector::<3>::repeat(f64::MAX), Vector::<3>::repeat(f64::MIN));
    for p in &body.mesh.positions {
        min = min.inf(p);
        max = max.sup(p);
    }
    (body.mass.iter().sum(), min, max)
}

#[test]
fn sphere_body_has_the_mass_of_the_ball_centred_at_the_origin() {
    let (r, h) = (0.3, 0.05);
    let body = format!(
        r#"{{ "material": "gel", "mesh": {{ "sphere": {{ "radius": {r}, "spacing": {h} }} }} }}"#
    );
    let (mass, min, max) = mass_and_bounds(&scene_3d(&body));
    let exact = 10.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    // The mesher's volume error on the sphere is 1.4% at spacing r / 5 and
    // 0.84% at r / 10 (tests/mesh_bcc.rs, on the same 5120-face icosphere
    // that spacing r / 6 generates, itself 0.2% small); measured here 1.0%.
    let error = (mass - exact).abs() / exact;
    assert!(error < 0.015, "mass {mass} vs {exact}: {error}");
    // Boundary nodes lie on the surface, up to the ones the mesher's repair
    // sends back towards the lattice (less than a spacing).
    for k in 0..3 {
        assert!(
            (min[k] + r).abs() < h && (max[k] - r).abs() < h,
            "{min} {max}"
        );
    }
}

#[test]
fn cylinder_body_has_the_mass_of_the_cylinder_standing_on_the_origin() {
    let (r, height, h) = (0.1, 0.3, 0.0125);
    let body = format!(
        r#"{{ "material": "gel", "mesh": {{ "cylinder": {{ "radius": {r}, "height": {height}, "spacing": {h} }} }} }}"#
    );
    let (mass, min, max) = mass_and_bounds(&scene_3d(&body));
    let exact = 10.0 * std::f64::consts::PI * r * r * height;
    // Projecting the boundary nodes onto the surface cuts the two
    // right-angled rims: measured deficits 9.7%, 2.8% and 0.63% at spacing
    // r / 2, r / 4 and r / 8 follow 4 a h^2 / (r height), a cut of about
    // a h^2 = 0.3 h^2 of cross-section along each rim; the 101-gon the
    // surface is built on adds (2 pi / 101)^2 / 6 = 6e-4. The bound leaves
    // margin over the 0.63%.
    let error = (mass - exact).abs() / exact;
    assert!(error < 0.01, "mass {mass} vs {exact}: {error}");
    // The axis is y, the base on y = 0 centred at the origin.
    assert!(min.y.abs() < h && (max.y - height).abs() < h, "{min} {max}");
    for k in [0, 2] {
        assert!(
            (min[k] + r).abs() < h && (max[k] - r).abs() < h,
            "{min} {max}"
        );
    }
}

#[test]
fn surface_files_are_filled_by_the_bcc_mesher() {
    let dir = temp_dir("scene-surface-file");
    let (major, minor, h) = (0.2, 0.08, 0.02);
    let surface = torus(major, minor, 64, 32).unwrap();
    let mut obj = Vec::new();
    write_obj(&mut obj, &surface).unwrap();
    std::fs::write(dir.join("meshes/ring.obj"), obj).unwrap();
    let body = format!(
        r#"{{ "material": "gel", "mesh": {{ "surface": {{ "file": "meshes/ring.obj", "spacing": {h} }} }} }}"#
    );
    let mesh = body_mesh::<3>(&dir, &scene_3d(&body));
    // The OBJ round trip is exact, so the scene meshes the same surface.
    assert_eq!(mesh, bcc_mesh(&surface, &BccOptions::new(h)).unwrap());
    // tests/mesh_bcc.rs measures 1.7% on this torus scaled by 5 (the
    // mesher is scale invariant: its lattice starts a spacing below the
    // surface's bounds).
    let exact = 2.0 * std::f64::consts::PI.powi(2) * major * minor * minor;
    let volume = mesh_quality(&mesh).total_measure;
    assert!(
        (volume - exact).abs() / exact < 0.025,
        "{volume} vs {exact}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_surface_given_as_a_volume_mesh_file_is_pointed_to_surface() {
    let text = scene_3d(r#"{ "material": "gel", "mesh": { "file": "meshes/bunny.stl" } }"#);
    let err = parse(&text).build::<3>().unwrap_err();
    assert_eq!(err.path, "bodies[0].mesh.file");
    assert!(
        err.message.contains("bunny.stl") && err.message.contains(r#"{"surface": {"file""#),
        "{err}"
    );
}

#[test]
fn engine_errors_are_reported_at_the_json_path_of_their_input() {
    let text = scene_2d(
        r#"{ "material": "gel", "mesh": { "rectangle": { "size": [1, 1], "cells": [1, 1] } } }"#,
    )
    .replace("0.3 }", "0.7 }");
    let err = parse(&text).build::<2>().unwrap_err();
    assert_eq!(err.path, "materials.gel.model");
    assert!(err
        .to_string()
        .starts_with("test.json: materials.gel.model: poisson_ratio 0.7"));
    // Type errors come from serde with the path and the line.
    let err = SceneFile::parse(&scene_2d("{}"), Path::new("test.json")).unwrap_err();
    assert_eq!(err.path, "bodies[0]");
    assert!(
        err.message
            .starts_with("missing field `material` at line 5"),
        "{err}"
    );
}

#[test]
fn frame_schedule_counts_whole_frames_and_ends_on_the_duration() {
    // 1 s at 30 frames/s is 30 frames, although 1.0 * 30.0 may round above 30.
    assert_eq!(FrameSchedule::new(1.0, 30.0).frame_count(), 30);
    let s = FrameSchedule::new(0.25, 30.0);
    assert_eq!(s.frame_count(), 8);
    assert_eq!(s.frame_end(8), 0.25);
    // The last frame is the remainder, 0.25 - 7/30 s (exact to rounding).
    assert!((s.frame_length(8) - (0.25 - 7.0 / 30.0)).abs() < 1e-15);
}

#[test]
fn rigid_bodies_take_their_mass_pose_and_joints_from_the_scene() {
    // Parsed as if in scenes/, so the mesh path resolves there.
    let scene_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/x.json");
    let text = r#"{
      "settings": { "dimension": 3, "duration": 1, "frame_rate": 10, "dt": 0.01,
                    "integrator": { "explicit": {} }, "solver": { "contact_iterations": 3 } },
      "rigid_bodies": [
        { "name": "floor", "kind": "static", "shape": { "plane": { "normal": [0, 2, 0] } } },
        { "name": "ball", "shape": { "ball": { "radius": 0.1 } }, "mass": 2,
          "position": [0, 1, 0], "angular_velocity": [0, 0, 3],
          "contact_material": { "restitution": 0.4 } },
        { "name": "gem", "shape": { "mesh": { "file": "meshes/octahedron.obj", "resolution": 0.02 } },
          "density": 1000, "position": [1, 2, 3],
          "orientation": { "quaternion": [0, 0, 1, 0] } }
      ],
      "joints": [ { "kind": { "ball": {} }, "body_a": "ball", "body_b": "gem", "anchor": [0.5, 1.5, 1.5] } ]
    }"#;
    let built = SceneFile::parse(text, &scene_path)
        .unwrap()
        .build::<3>()
        .unwrap();
    let (model, state) = (&built.model, &built.state);
    assert_eq!(model.solver.contact_iterations, 3);
    assert_eq!(model.rigid_bodies.len(), 3);
    assert!(!model.rigid_bodies[0].model.is_dynamic());
    // The mass is the given one, up to the rounding of rescaling the
    // density (a few ulps; 1e-12 relative is far above it).
    let ball = &model.rigid_bodies[1];
    assert!(
        (ball.model.mass - 2.0).abs() < 1e-12 * 2.0,
        "{}",
        ball.model.mass
    );
    let collider = ball.collider.as_ref().unwrap();
    assert_eq!(collider.material.restitution, 0.4);
    assert_eq!(collider.material.friction, 0.5);
    // L = I omega with the sphere's I = 2/5 m r^2 = 0.008 kg m^2: 0.024 about z.
    let l = state.rigid[1].angular_momentum;
    assert!(
        (l.z - 0.024).abs() < 1e-15 && l.x == 0.0 && l.y == 0.0,
        "{l:?}"
    );
    // The octahedron |x| + |y| + |z| <= 0.1 holds 4/3 a^3 = 1.3333e-3 m^3;
    // its centre of mass is the file's origin, so the state sits at the
    // given position. The mesh integrals are exact up to rounding.
    let gem = &model.rigid_bodies[2];
    let expected = 1000.0 * 4.0 / 3.0 * 1e-3;
    assert!(
        (gem.model.mass - expected).abs() < 1e-12 * expected,
        "{}",
        gem.model.mass
    );
    assert!((state.rigid[2].position - Vector::<3>::new(1.0, 2.0, 3.0)).norm() < 1e-15);
    let q = state.rigid[2].orientation;
    assert_eq!([q.w, q.i, q.j, q.k], [0.0, 0.0, 1.0, 0.0]);
    // The joint's anchors meet at the given point at t = 0 (to rounding of
    // the object-space transforms, 1e-15 m at these magnitudes).
    let joint = &model.joints[0];
    assert_eq!((joint.body_a, joint.body_b), (1, 2));
    let (a, b) = joint.world_anchors(&state.rigid[1], &state.rigid[2]);
    let anchor = Vector::<3>::new(0.5, 1.5, 1.5);
    assert!(
        (a - anchor).norm() < 1e-14 && (b - anchor).norm() < 1e-14,
        "{a} {b}"
    );
}

#[test]
fn rigid_bodies_in_2d_take_an_angle_and_a_scalar_angular_velocity() {
    let text = r#"{
      "settings": { "dimension": 2, "duration": 1, "frame_rate": 10, "dt": 0.01,
                    "integrator": { "explicit": {} } },
      "rigid_bodies": [
        { "name": "disk", "shape": { "ball": { "radius": 0.05 } }, "density": 500,
          "orientation": { "degrees": 90 }, "angular_velocity": -2 }
      ]
    }"#;
    let built = parse(text).build::<2>().unwrap();
    let body = &built.model.rigid_bodies[0];
    // m = rho pi r^2 = 3.927 kg/m, I = m r^2 / 2; both to rounding.
    let m = 500.0 * std::f64::consts::PI * 0.0025;
    assert!((body.model.mass - m).abs() < 1e-12 * m);
    let s = &built.state.rigid[0];
    assert!((s.orientation - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    let l = -2.0 * 0.5 * m * 0.0025;
    assert!(
        (s.angular_momentum - l).abs() < 1e-12 * l.abs(),
        "{}",
        s.angular_momentum
    );
}

/// A 2D scene of rigid bodies (explicit, no deformables) around `bodies`.
fn rigid_scene_2d(dt: f64, duration: f64, bodies: &str) -> String {
    format!(
        r#"{{ "settings": {{ "dimension": 2, "duration": {duration}, "frame_rate": 10, "dt": {dt},
              "integrator": {{ "explicit": {{}} }} }},
            "rigid_bodies": [ {bodies} ] }}"#
    )
}

/// An L of two legs, [0, 0.3] x [0, 0.1] along x and [0, 0.1] x [0.1, 0.4]
/// up y, counter-clockwise from the corner at the origin.
const L_OUTLINE: &str = "[[0, 0], [0.3, 0], [0.3, 0.1], [0.1, 0.1], [0.1, 0.4], [0, 0.4]]";

#[test]
fn an_l_shaped_polygon_has_the_mass_inertia_and_centre_of_its_two_rectangles() {
    let l = |rest: &str| {
        format!(
            r#"{{ "shape": {{ "polygon": {{ "vertices": {L_OUTLINE}, "resolution": 0.01 }} }}, {rest} }}"#
        )
    };
    let text = rigid_scene_2d(
        0.01,
        1.0,
        &[
            l(r#""density": 500, "position": [1, 2], "orientation": { "degrees": 30 }"#),
            l(r#""mass": 6"#),
            l(r#""kind": "static", "position": [-1, 0]"#),
            l(r#""kind": "kinematic", "velocity": [0.5, 0], "angular_velocity": 1"#),
        ]
        .join(", "),
    );
    let built = parse(&text).build::<2>().unwrap();
    let (bodies, states) = (&built.model.rigid_bodies, &built.state.rigid);
    // The legs as (width, height, centre): their areas add, their centres
    // average by area, and each adds its own (w^2 + h^2) / 12 per unit mass
    // about its centre plus its offset from the L's centre squared.
    let legs = [
        (0.3, 0.1, Vector::<2>::new(0.15, 0.05)),
        (0.1, 0.3, Vector::<2>::new(0.05, 0.25)),
    ];
    let area: f64 = legs.iter().map(|(w, h, _)| w * h).sum();
    let com = legs.iter().map(|(w, h, c)| c * (w * h)).sum::<Vector<2>>() / area;
    let polar_per_density: f64 = legs
        .iter()
        .map(|(w, h, c)| w * h * ((w * w + h * h) / 12.0 + (c - com).norm_squared()))
        .sum();
    // The polygon integrals are exact in exact arithmetic; the non-binary
    // corners and a few dozen operations round at ~1e-16 relative, so
    // 1e-12 relative is far above the rounding.
    let close = |got: f64, want: f64| (got - want).abs() <= 1e-12 * want.abs();
    let l_density = &bodies[0].model;
    assert!(close(l_density.mass, 500.0 * area), "{}", l_density.mass);
    assert!(
        close(l_density.inertia_object_space, 500.0 * polar_per_density),
        "{} vs {}",
        l_density.inertia_object_space,
        500.0 * polar_per_density
    );
    // A given mass rescales the density, and the inertia with it.
    let l_mass = &bodies[1].model;
    assert!(close(l_mass.mass, 6.0), "{}", l_mass.mass);
    assert!(close(
        l_mass.inertia_object_space,
        6.0 / area * polar_per_density
    ));
    // Every kind is placed with the outline's origin at `position`, so its
    // state (the centre of mass) is the rotated centre from there; the
    // rotation's rounding at these magnitudes is ~1e-16 m.
    let (s, c) = 30f64.to_radians().sin_cos();
    let rotated = Vector::<2>::new(c * com.x - s * com.y, s * com.x + c * com.y);
    let placed = [
        Vector::<2>::new(1.0, 2.0) + rotated,
        com,
        Vector::<2>::new(-1.0, 0.0) + com,
        com,
    ];
    for (k, want) in placed.iter().enumerate() {
        assert!(
            (states[k].position - want).norm() < 1e-14,
            "body {k}: {} vs {want}",
            states[k].position
        );
    }
    assert!(!bodies[2].model.is_dynamic() && !bodies[3].model.is_dynamic());
    assert_eq!(states[3].velocity, Vector::<2>::new(0.5, 0.0));
    // The collider is the outline about the centre of mass: its area is the
    // L's and its corner nearest the origin of the outline sits at -com.
    let surface = bodies[0]
        .collider
        .as_ref()
        .unwrap()
        .surface
        .clone()
        .unwrap();
    assert!(close(surface.enclosed_measure(), area));
    assert!((surface.vertices()[0] + com).norm() < 1e-15);
}

/// An inverted U (a cap: 0.5 m wide and tall, 0.1 m walls and roof, its
/// slot 0.3 m wide and 0.4 m high) dropped from 0.5 m over a post 0.1 m wide
/// and 0.3 m tall, 5 cm off the post's axis, lands upright with its walls
/// on the floor around the post. Any convex shape with the cap's corners
/// covers the slot and lands on the post's top instead (measured with the
/// hull, the 0.5 m square: it tips off the post and ends on its side at
/// x = 0.37 m, its centre at 0.25 m), which fails every bound below.
#[test]
fn a_cap_shaped_polygon_falls_over_a_post_onto_the_floor() {
    let cap = "[[-0.25, 0], [-0.15, 0], [-0.15, 0.4], [0.15, 0.4], [0.15, 0], [0.25, 0], [0.25, 0.5], [-0.25, 0.5]]";
    let bodies = format!(
        r#"{{ "name": "floor", "kind": "static", "shape": {{ "plane": {{ "normal": [0, 1] }} }} }},
           {{ "name": "post", "kind": "static", "shape": {{ "box": {{ "size": [0.1, 0.3] }} }},
             "position": [0, 0.15] }},
           {{ "name": "cap", "shape": {{ "polygon": {{ "vertices": {cap}, "resolution": 0.01 }} }},
             "density": 500, "position": [0.05, 0.5] }}"#
    );
    let text = rigid_scene_2d(1.0 / 240.0, 2.0, &bodies);
    let mut run = piola::scene::Run::new(parse(&text).build::<2>().unwrap()).unwrap();
    let mut deepest: f64 = 0.0;
    while run.frame < run.schedule.frame_count() {
        run.advance_frame().unwrap();
        deepest = deepest.max(run.max_penetration);
    }
    // The cap's centre of mass above its walls' feet: roof 0.5 x 0.1 at
    // y = 0.45, two walls 0.1 x 0.4 at y = 0.2.
    let height = (0.05 * 0.45 + 2.0 * 0.04 * 0.2) / (0.05 + 2.0 * 0.04);
    let cap = &run.state.rigid[2];
    // The feet stand on the plane, which the cap's corners meet exactly
    // (analytic half-space, samples at the corners); what is left is the
    // resting penetration, within the recovery slop of 1e-5 m (measured
    // 3e-7 m), so 1e-4 m bounds it with room.
    assert!(
        (cap.position.y - height).abs() < 1e-4,
        "cap centre at height {} (on the floor: {height})",
        cap.position.y
    );
    // The post is still inside the slot, which holds it while the cap's
    // centre is within 0.1 m of the post's axis, and the cap stands
    // upright: one foot 1e-4 m higher than the other, 0.4 m away, would
    // tilt it 2.5e-4 rad (measured 1.2e-6 rad).
    assert!(cap.position.x.abs() < 0.1, "cap at x = {}", cap.position.x);
    assert!(
        cap.orientation.abs() < 1e-3,
        "cap turned {} rad",
        cap.orientation
    );
    // The landing at 3.1 m/s is caught within a step (measured 7e-7 m
    // deep at most); the cap's grid spacing, 1 cm, bounds it with room.
    assert!(deepest < 0.01, "penetration {deepest}");
}

#[test]
fn bad_polygons_are_errors_at_their_json_path() {
    let polygon = |vertices: &str| {
        format!(
            r#"{{ "shape": {{ "polygon": {{ "vertices": {vertices}, "resolution": 0.01 }} }}, "density": 500 }}"#
        )
    };
    let error = |text: &str| parse(text).build::<2>().unwrap_err();
    let at = "rigid_bodies[0].shape.polygon.vertices";
    let cases = [
        ("[[0, 0], [1, 0]]", "2 vertices: a polygon needs at least 3"),
        (
            "[[0, 0], [0, 1], [1, 1], [1, 0]]",
            "segments are oriented inward (enclosed area -1.000e0 is not positive)",
        ),
        (
            "[[0, 0], [1, 0], [2, 0]]",
            "segments are oriented inward (enclosed area 0.000e0 is not positive)",
        ),
        // A bow tie whose loop still encloses a positive area.
        (
            "[[0, 0], [2, 0], [2, 2], [1, 2], [1, -1], [0, -1]]",
            "self-intersecting surface: edge 0 (vertices 0 and 1) and edge 3 (vertices 3 and 4) intersect",
        ),
        (
            "[[0, 0], [1, 0], [1, 0], [0, 1]]",
            "edge 1 (vertices 1 and 2): degenerate",
        ),
    ];
    for (vertices, message) in cases {
        let e = error(&rigid_scene_2d(0.01, 1.0, &polygon(vertices)));
        assert_eq!(e.path, at, "{vertices}: {e}");
        assert!(e.message.starts_with(message), "{vertices}: {e}");
        // Located on the line of the value: the scene's first two lines
        // hold the settings, the third the bodies.
        assert!(e.message.ends_with("(line 3)"), "{vertices}: {e}");
    }
    // Scenes built in code can hold non-finite numbers, which JSON cannot.
    let mut file = parse(&rigid_scene_2d(0.01, 1.0, &polygon(L_OUTLINE)));
    if let piola::scene::ShapeSpec::Polygon(p) = &mut file.scene.rigid_bodies[0].shape {
        p.vertices[2][1] = f64::NAN;
    }
    let e = file.build::<2>().unwrap_err();
    assert_eq!(e.path, at);
    assert!(
        e.message
            .starts_with("vertex 2: coordinates [0.3, NaN] are not finite"),
        "{e}"
    );
    // The resolution, and the shape in the wrong dimension.
    let text = rigid_scene_2d(0.01, 1.0, &polygon(L_OUTLINE)).replace("0.01 }", "0 }");
    let e = error(&text);
    assert_eq!(e.path, "rigid_bodies[0].shape.polygon.resolution", "{e}");
    assert!(
        e.message
            .starts_with("resolution 0 must be a positive length"),
        "{e}"
    );
    let text = rigid_scene_2d(0.01, 1.0, &polygon(L_OUTLINE))
        .replace(r#""dimension": 2"#, r#""dimension": 3"#);
    let e = parse(&text).build::<3>().unwrap_err();
    assert_eq!(e.path, "rigid_bodies[0].shape.polygon", "{e}");
    assert!(e.message.starts_with("polygon shapes are 2D only"), "{e}");
    let mesh =
        r#"{ "shape": { "mesh": { "file": "x.obj", "resolution": 0.01 } }, "density": 500 }"#;
    let e = error(&rigid_scene_2d(0.01, 1.0, mesh));
    assert_eq!(e.path, "rigid_bodies[0].shape.mesh", "{e}");
    assert!(e.message.starts_with("mesh shapes are 3D only"), "{e}");
}

#[test]
fn an_inline_surface_is_the_same_body_as_its_file_and_angles_and_momenta_come_exactly() {
    // scenes/meshes/octahedron.obj inline (OBJ indices are 1-based).
    let octahedron = r#""vertices": [[0.1, 0, 0], [-0.1, 0, 0], [0, 0.1, 0], [0, -0.1, 0], [0, 0, 0.1], [0, 0, -0.1]],
        "faces": [[0, 2, 4], [0, 5, 2], [0, 4, 3], [0, 3, 5], [1, 4, 2], [1, 2, 5], [1, 3, 4], [1, 5, 3]]"#;
    let scene = |mesh: &str, pose: &str| {
        format!(
            r#"{{ "settings": {{ "dimension": 3, "duration": 1, "frame_rate": 10, "dt": 0.01,
                  "integrator": {{ "explicit": {{}} }} }},
                "rigid_bodies": [ {{ "name": "gem", "density": 1000, "position": [1, 2, 3], {pose}
                  "shape": {{ "mesh": {{ {mesh}, "resolution": 0.02 }} }} }} ] }}"#
        )
    };
    let scene_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/x.json");
    let build = |text: &str| {
        SceneFile::parse(text, &scene_path)
            .unwrap()
            .build::<3>()
            .unwrap()
    };
    let pose = r#""orientation": { "axis": [0, 0, 1], "radians": 0.3 }, "angular_momentum": [1e-3, -2e-3, 5e-4],"#;
    let from_file = build(&scene(r#""file": "meshes/octahedron.obj""#, pose));
    let inline = build(&scene(octahedron, pose));
    let (a, b) = (
        &from_file.model.rigid_bodies[0],
        &inline.model.rigid_bodies[0],
    );
    assert_eq!(a.model, b.model);
    assert_eq!(from_file.state, inline.state);
    // The same collider (signed distance grid, samples, material).
    assert!(a.collider == b.collider);
    // The angle in radians is taken as given (from_axis_angle of exactly
    // 0.3) and the angular momentum is the state's, bit for bit.
    let expected = nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), 0.3);
    assert_eq!(inline.state.rigid[0].orientation, expected);
    assert_eq!(
        inline.state.rigid[0].angular_momentum,
        nalgebra::Vector3::new(1e-3, -2e-3, 5e-4)
    );

    // 2D: an angle in radians and a scalar angular momentum, exactly.
    let text = rigid_scene_2d(
        0.01,
        1.0,
        r#"{ "shape": { "box": { "size": [0.2, 0.1] } }, "density": 500,
             "orientation": { "radians": 0.1 }, "angular_momentum": -0.25 }"#,
    );
    let built = parse(&text).build::<2>().unwrap();
    assert_eq!(built.state.rigid[0].orientation, 0.1);
    assert_eq!(built.state.rigid[0].angular_momentum, -0.25);
}

#[test]
fn inline_surfaces_angles_and_momenta_refuse_ambiguous_input_at_their_path() {
    let error = |body: &str| {
        parse(&rigid_scene_2d(0.01, 1.0, body).replace(r#""dimension": 2"#, r#""dimension": 3"#))
            .build::<3>()
            .unwrap_err()
    };
    let cases = [
        (
            r#"{ "shape": { "mesh": { "file": "x.obj", "vertices": [[0, 0, 0]], "faces": [[0, 0, 0]], "resolution": 0.01 } }, "density": 1 }"#,
            "rigid_bodies[0].shape.mesh",
            "give the surface as a file, or inline as vertices and faces",
        ),
        (
            r#"{ "shape": { "mesh": { "vertices": [[0, 0, 0]], "resolution": 0.01 } }, "density": 1 }"#,
            "rigid_bodies[0].shape.mesh",
            "give the surface as a file, or inline as vertices and faces",
        ),
        // An open surface (one triangle) is refused by the surface checks.
        (
            r#"{ "shape": { "mesh": { "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "faces": [[0, 1, 2]], "resolution": 0.01 } }, "density": 1 }"#,
            "rigid_bodies[0].shape.mesh",
            "",
        ),
        (
            r#"{ "shape": { "ball": { "radius": 1 } }, "density": 1, "angular_velocity": [0, 0, 1], "angular_momentum": [0, 0, 1] }"#,
            "rigid_bodies[0].angular_momentum",
            "give angular_velocity or angular_momentum, not both",
        ),
        (
            r#"{ "shape": { "ball": { "radius": 1 } }, "kind": "kinematic", "angular_momentum": [0, 0, 1] }"#,
            "rigid_bodies[0].angular_momentum",
            "a kinematic body turns with its angular_velocity",
        ),
        (
            r#"{ "shape": { "ball": { "radius": 1 } }, "kind": "static", "angular_momentum": [0, 0, 1] }"#,
            "rigid_bodies[0].kind",
            "a static body never moves",
        ),
        (
            r#"{ "shape": { "ball": { "radius": 1 } }, "density": 1, "orientation": { "axis": [0, 0, 1], "degrees": 10, "radians": 0.1 } }"#,
            "rigid_bodies[0].orientation.radians",
            "give degrees or radians, not both",
        ),
    ];
    for (body, path, message) in cases {
        let e = error(body);
        assert_eq!(e.path, path, "{body}: {e}");
        assert!(e.message.starts_with(message), "{body}: {e}");
    }
}

#[test]
fn explicit_deformables_bound_the_step_of_rigid_bodies_without_dt() {
    // No dt: the world steps at the deformables' CFL step; rigid bodies
    // alone would have no bound (the corpus case rigid-without-dt.json).
    let text = scene_2d(
        r#"{ "material": "gel", "mesh": { "rectangle": { "size": [0.2, 0.1], "cells": [4, 2] } } } ],
            "rigid_bodies": [ { "shape": { "ball": { "radius": 0.05 } }, "density": 500,
                                "position": [1, 1] } "#,
    )
    .replace(r#""dt": 0.01,"#, "")
    .replace(r#"{ "implicit": {} }"#, r#"{ "explicit": {} }"#);
    let built = parse(&text).build::<2>().unwrap();
    let stable = piola::integrator::stable_time_step(&built.model, 0.5);
    let run = piola::scene::Run::new(built).unwrap();
    assert_eq!(run.max_step(), stable);
    assert!(stable.is_finite() && stable > 0.0);
}

#[test]
fn barrier_contact_refuses_what_it_cannot_keep_apart() {
    let cube = |name: &str, x: f64, contact: &str| {
        format!(
            r#"{{ "name": "{name}", "material": "gel",
                 "mesh": {{ "box": {{ "size": [0.1, 0.1, 0.1], "cells": [1, 1, 1] }} }},
                 "transform": {{ "translation": [{x}, 0, 0] }}, "contact": {contact} }}"#
        )
    };
    let error = |text: String| parse(&text).build::<3>().unwrap_err().to_string();
    // Two cubes 0.1 m apart, as the other cases start from.
    let apart = scene_3d(&[cube("a", 0.0, "{}"), cube("b", 0.2, "{}")].join(", "));
    // Two overlapping cubes: named by body and element.
    let e = error(scene_3d(
        &[cube("a", 0.0, "{}"), cube("b", 0.05, "{}")].join(", "),
    ));
    let named = e.contains("body 'a'") && e.contains("body 'b'") && e.contains("element");
    assert!(named, "{e}");
    // Restitution has no meaning for the barrier.
    let bouncy = apart.replacen(
        r#""contact": {}"#,
        r#""contact": { "restitution": 0.5 }"#,
        1,
    );
    assert!(error(bouncy).contains("restitution 0.5"));
    // Nor for a dynamic rigid body that joins the barrier solve.
    let crate_box = r#"], "rigid_bodies": [ { "name": "crate",
        "shape": { "box": { "size": [0.1, 0.1, 0.1] } }, "density": 100,
        "position": [0.4, 0, 0], "contact_material": { "restitution": 0.3 } } ] }"#;
    let with_crate = format!(
        "{}{crate_box}",
        apart
            .trim_end()
            .trim_end_matches('}')
            .trim_end()
            .trim_end_matches(']')
    );
    let e = error(with_crate);
    assert!(
        e.contains("restitution 0.3 on rigid body 'crate'") && e.contains("rigid_bodies[0]"),
        "{e}"
    );
    // The explicit integrator cannot keep two soft bodies apart.
    let explicit = apart.replace(r#""implicit": {}"#, r#""explicit": {}"#);
    assert!(error(explicit).contains("use the implicit integrator"));
    // dhat must be a positive distance.
    let no_reach = r#""implicit": { "soft_contact": { "dhat": 0 } }"#;
    let bad_dhat = apart.replace(r#""implicit": {}"#, no_reach);
    assert!(error(bad_dhat).contains("dhat 0 must be a positive"));
    // Friction lagging is bounded work: 1 to 100 solves per step.
    for k in [0, 101] {
        let lagging =
            format!(r#""implicit": {{ "soft_contact": {{ "friction_iterations": {k} }} }}"#);
        let bad = apart.replace(r#""implicit": {}"#, &lagging);
        assert!(
            error(bad).contains(&format!(
                "friction_iterations {k} must be between 1 and 100"
            )),
            "{k}"
        );
    }
    // Separated cubes build, with the default dhat (1e-3 of the 0.3 m x
    // 0.1 m x 0.1 m box's diagonal).
    let built = parse(&apart).build::<3>().unwrap();
    let dhat = built.model.soft_contact.unwrap().dhat;
    assert!((dhat - 1e-3 * 0.11f64.sqrt()).abs() < 1e-15, "{dhat}");
}
