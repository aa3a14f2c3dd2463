//! Static solves from scenes (`"integrator": {"static": {}}`) and the
//! reactions at constraints: the uniaxial patch test read from the outputs,
//! free rigid motions named, round-off, load ramps, and the reactions of
//! the implicit integrator against the momentum balance.

use std::path::Path;

use piola::deformable::element_outputs;
use piola::scene::{Run, SceneFile};

fn run_of(text: &str) -> Run<3> {
    let scene = SceneFile::parse(text, Path::new("static.json")).unwrap();
    Run::new(scene.build::<3>().unwrap()).unwrap()
}

fn patch_scene() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/patch-test.json");
    std::fs::read_to_string(path).unwrap()
}

#[test]
fn the_uniaxial_patch_test_reads_hookes_stress_and_the_reaction_balances_the_load() {
    // scenes/patch-test.json: a unit cube, E = 1e5, nu = 0.3, on rollers on
    // its three faces through the origin, traction 1000 Pa on x = 1 ramped
    // over four frames (each a quarter of it, exactly reached). Linear
    // tetrahedra reproduce the uniform exact solution: sigma_xx = 1000,
    // eps_xx = 1e-2, eps_yy = eps_zz = -nu 1e-2. Tolerance 1e-12: the
    // rounding of positions near 1 m against displacements near 1e-2 m
    // leaves about 1e-14 relative.
    let mut run = run_of(&patch_scene());
    for k in 1..=4 {
        run.advance_frame().unwrap();
        let report = run.world().newton_reports()[0];
        assert_eq!(
            report.iterations, 1,
            "a quadratic potential takes one solve"
        );
        let r = run.world().reactions().unwrap()[0][0];
        assert!(
            (r.force[0] + 250.0 * k as f64).abs() < 1e-12 * 1000.0,
            "{r:?}"
        );
    }
    let body = &run.model.deformables[0];
    let s = &run.state.deformables[0];
    for out in element_outputs(body, &s.positions, &s.activations) {
        let sigma = out.cauchy_stress;
        assert!((sigma[(0, 0)] - 1000.0).abs() < 1e-12 * 1000.0, "{sigma}");
        for (i, j) in [(1, 1), (2, 2), (0, 1), (0, 2), (1, 2)] {
            assert!(sigma[(i, j)].abs() < 1e-12 * 1000.0, "{sigma}");
        }
        assert!((out.von_mises - 1000.0).abs() < 1e-12 * 1000.0);
    }
    for (x, rest) in s.positions.iter().zip(&body.mesh.positions) {
        let u = x - rest;
        assert!((u[0] - 1e-2 * rest[0]).abs() < 1e-12 * 1e-2);
        assert!((u[1] + 0.3e-2 * rest[1]).abs() < 1e-12 * 1e-2);
    }
    let reactions = run.world().reactions().unwrap();
    let r = reactions[0];
    assert_eq!(r.len(), 3, "one reaction per scene constraint");
    assert!((r[0].force[0] + 1000.0).abs() < 1e-12 * 1000.0, "{r:?}");
    let total: f64 = r
        .iter()
        .map(|c| c.force.iter().map(|f| f.abs()).sum::<f64>())
        .sum();
    assert!(
        (total - 1000.0).abs() < 1e-12 * 1000.0,
        "only the x rollers carry load: {r:?}"
    );
}

#[test]
fn a_static_solve_names_the_rigid_motion_its_constraints_leave_free() {
    // Rollers on x = 0 only: y and z translations and the rotation about x
    // are free.
    let text = patch_scene().replace(
        r#"{ "region": { "half_space": { "point": [0, 0, 0], "normal": [0, -1, 0] } }, "axes": ["y"] },
        { "region": { "half_space": { "point": [0, 0, 0], "normal": [0, 0, -1] } }, "axes": ["z"] }"#,
        "",
    );
    let text = text.replace(r#""axes": ["x"] },"#, r#""axes": ["x"] }"#);
    let scene = SceneFile::parse(&text, Path::new("static.json")).unwrap();
    let Err(error) = Run::new(scene.build::<3>().unwrap()) else {
        panic!("a body free to translate must be refused");
    };
    let message = error.to_string();
    for free in [
        "translation along (0, 1, 0)",
        "translation along (0, 0, 1)",
        "rotation about the axis (1, 0, 0) through (0.5, 0.5, 0.5)",
    ] {
        assert!(message.contains(free), "{message}");
    }
    assert!(message.contains("body 'cube'"), "{message}");
}

#[test]
fn a_tolerance_below_round_off_stops_at_round_off_instead_of_failing() {
    let text = patch_scene().replace(
        r#""static": {}"#,
        r#""static": { "tolerance": 1e-300, "max_iterations": 20 }"#,
    );
    let mut run = run_of(&text);
    run.advance_frame().unwrap();
    let report = run.world().newton_reports()[0];
    assert!(report.converged && report.round_off, "{report:?}");
}

/// A Neo-Hookean bar 0.4 x 0.1 x 0.1 m hanging from its x = 0 face under
/// gravity, static over `frames` load steps.
fn hanging_bar(frames: usize) -> String {
    format!(
        r#"{{
  "settings": {{ "dimension": 3, "duration": 1, "frame_rate": {frames}, "integrator": {{ "static": {{ "tolerance": 1e-10 }} }} }},
  "materials": {{ "soft": {{ "density": 1000, "model": {{ "neo_hookean": {{ "youngs_modulus": 2e4, "poisson_ratio": 0.4 }} }} }} }},
  "bodies": [{{
    "name": "bar", "material": "soft",
    "mesh": {{ "box": {{ "size": [0.4, 0.1, 0.1], "cells": [8, 2, 2] }} }},
    "constraints": [{{ "region": {{ "half_space": {{ "point": [0, 0, 0], "normal": [-1, 0, 0] }} }} }}]
  }}]
}}"#
    )
}

#[test]
fn a_nonlinear_static_solve_carries_the_weight_and_ends_where_one_step_does() {
    // The bar sags about 0.2 m (half its length): far from linear. The
    // clamp's reaction must carry the weight (Newton tolerance 1e-10 of the
    // reference force bounds the imbalance), and the equilibrium at full load
    // is unique, so four load steps end where one does (to the tolerance
    // times the sag over the stiffness ratio: 1e-7 m is generous).
    let mut stepped = run_of(&hanging_bar(4));
    for _ in 0..4 {
        stepped.advance_frame().unwrap();
    }
    let weight = 1000.0 * 0.4 * 0.1 * 0.1 * 9.81;
    let r = stepped.world().reactions().unwrap()[0][0];
    assert!((r.force[1] - weight).abs() < 1e-8 * weight, "{r:?}");
    assert!(r.force[0].abs() < 1e-8 * weight && r.force[2].abs() < 1e-8 * weight);
    let tip = |run: &Run<3>| {
        let s = &run.state.deformables[0];
        s.positions
            .iter()
            .map(|x| x[1])
            .fold(f64::INFINITY, f64::min)
    };
    assert!(
        tip(&stepped) < -0.1,
        "the bar sags: tip at {}",
        tip(&stepped)
    );
    let mut direct = run_of(&hanging_bar(1));
    direct.advance_frame().unwrap();
    let a = &stepped.state.deformables[0].positions;
    let b = &direct.state.deformables[0].positions;
    let gap = a
        .iter()
        .zip(b)
        .map(|(p, q)| (p - q).amax())
        .fold(0.0, f64::max);
    assert!(gap < 1e-7, "ramped and direct equilibria differ by {gap} m");
    assert_eq!(stepped.state.time, 1.0);
}

#[test]
fn static_solves_refuse_rigid_bodies() {
    let text = hanging_bar(1).replace(
        r#""bodies": ["#,
        r#""rigid_bodies": [{ "shape": { "ball": { "radius": 0.1 } }, "density": 100, "position": [1, 0, 0] }],
  "bodies": ["#,
    );
    let scene = SceneFile::parse(&text, Path::new("static.json")).unwrap();
    let message = scene.build::<3>().unwrap_err().to_string();
    assert!(
        message.contains("rigid_bodies[0]") && message.contains("static"),
        "{message}"
    );
}

#[test]
fn implicit_reactions_close_the_momentum_balance() {
    // Backward Euler: sum over nodes of m (v1 - v0) / dt = weight + sum of
    // reactions (internal forces cancel). Relative 1e-9: the Newton
    // tolerance bounds the free nodes' residual, which enters the balance.
    let text = hanging_bar(10)
        .replace(
            r#""static": { "tolerance": 1e-10 }"#,
            r#""implicit": { "tolerance": 1e-10 }"#,
        )
        .replace(r#""frame_rate": 10,"#, r#""frame_rate": 10, "dt": 0.01,"#);
    let mut run = run_of(&text);
    let dt = 0.01;
    for _ in 0..3 {
        let before = run.model.linear_momentum(&run.state);
        run.step(dt).unwrap();
        let after = run.model.linear_momentum(&run.state);
        let r = run.world().reactions().unwrap()[0][0];
        let weight = -1000.0 * 0.4 * 0.1 * 0.1 * 9.81;
        let rate = (after[1] - before[1]) / dt;
        assert!(
            (rate - (weight + r.force[1])).abs() < 1e-9 * weight.abs(),
            "dp/dt {rate} against weight {weight} + reaction {}",
            r.force[1]
        );
    }
}

#[test]
fn explicit_reactions_close_the_momentum_balance_of_every_step() {
    // Symplectic Euler: v1 = v0 + dt (f(x0) / m + g) on free axes, so the
    // momentum's rate over one step is the weight, the traction and the
    // clamp's reaction (internal and viscous forces cancel in the sum) to
    // the rounding of a sum over 135 nodes: 1e-12 of the weight.
    let text = hanging_bar(1)
        .replace(r#""static": { "tolerance": 1e-10 }"#, r#""explicit": {}"#)
        .replace(
            r#""constraints""#,
            r#""damping": { "stiffness_proportional": 0.01 },
    "loads": [{ "traction": { "region": { "half_space": { "point": [0.4, 0, 0], "normal": [1, 0, 0] } }, "traction": [0, 0, 50] } }],
    "constraints""#,
        );
    let run = run_of(&text);
    let (model, mut state) = (run.model, run.state);
    let mut integrator = piola::integrator::ExplicitIntegrator::new(&model);
    assert!(
        integrator.reactions().is_none(),
        "no reactions before a step"
    );
    let dt = 0.5 * piola::integrator::stable_time_step(&model, 1.0);
    let weight = -1000.0 * 0.4 * 0.1 * 0.1 * 9.81;
    let pull = 50.0 * 0.1 * 0.1;
    let mut largest: f64 = 0.0;
    for _ in 0..200 {
        let before = model.linear_momentum(&state);
        integrator.step(&model, &mut state, dt).unwrap();
        let rate = (model.linear_momentum(&state) - before) / dt;
        let r = integrator.reactions().unwrap()[0][0];
        let expected = [r.force[0], weight + r.force[1], pull + r.force[2]];
        for k in 0..3 {
            assert!(
                (rate[k] - expected[k]).abs() < 1e-12 * weight.abs(),
                "axis {k}: dp/dt {} against {}",
                rate[k],
                expected[k]
            );
        }
        largest = largest.max(r.force[1].abs());
    }
    // The clamp does work: the bar falls and pulls on it.
    assert!(largest > 0.1 * weight.abs(), "{largest}");
}

/// The Cook's membrane scene on the Gmsh mesh of N x N cells: u_y at the
/// point C = (48, 52), read through the mesh's physical group "C".
fn cook_membrane(n: usize) -> f64 {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let text = std::fs::read_to_string(dir.join("cook-membrane.json"))
        .unwrap()
        .replace("cook-membrane-16", &format!("cook-membrane-{n}"));
    let scene = SceneFile::parse(&text, &dir.join("cook-membrane.json")).unwrap();
    let mut run = Run::<2>::new(scene.build::<2>().unwrap()).unwrap();
    // Four load steps of a quarter each; a linear material, so the last
    // equals one solve at full load.
    while run.frame < run.schedule.frame_count() {
        run.advance_frame().unwrap();
    }
    let body = &run.model.deformables[0];
    let c = body.mesh.set("C").unwrap().nodes[0] as usize;
    // The clamp carries the whole shear load of 1 (Newton tolerance 1e-10).
    let r = run.world().reactions().unwrap()[0][0];
    assert!((r.force[1] + 1.0).abs() < 1e-9, "{r:?}");
    run.state.deformables[0].positions[c][1] - body.mesh.positions[c][1]
}

#[test]
fn cooks_membrane_converges_to_the_published_tip_displacement() {
    // Plane stress, E = 1, nu = 1/3, shear load 1 on the right edge: u_y at
    // (48, 52) is 23.96 in the literature. Linear triangles converge from
    // below at second order, the error falling by 2.9 to 4.0 per halving
    // (measured: 18.28, 22.02, 23.41, 23.82, 23.92; Richardson: 23.960); at
    // N = 64 it is 0.036, so 0.05 is the bound, and each refinement must
    // cut the error by at least 2.5.
    let values: Vec<f64> = [4, 8, 16, 32, 64]
        .iter()
        .map(|&n| cook_membrane(n))
        .collect();
    let errors: Vec<f64> = values.iter().map(|u| 23.96 - u).collect();
    for w in errors.windows(2) {
        assert!(w[1] > 0.0 && w[0] / w[1] > 2.5, "{values:?}");
    }
    assert!(errors[4] < 0.05, "{values:?}");
}

#[test]
fn named_sets_that_do_not_exist_or_do_not_fit_the_load_are_refused() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let text = std::fs::read_to_string(dir.join("cook-membrane.json")).unwrap();
    let refuse = |from: &str, to: &str, expected: &str| {
        let scene =
            SceneFile::parse(&text.replace(from, to), &dir.join("cook-membrane.json")).unwrap();
        let message = scene.build::<2>().unwrap_err().to_string();
        assert!(message.contains(expected), "{message}");
    };
    refuse(
        r#""set": "clamp""#,
        r#""set": "clamps""#,
        "bodies[0].constraints[0].region.set: no set 'clamps' in the mesh; its sets are 'C', 'clamp', 'load', 'membrane'",
    );
    refuse(
        r#""set": "load""#,
        r#""set": "membrane""#,
        "bodies[0].loads[0].traction.region.set: set 'membrane' is a group of dimension 2: a traction acts on boundary facets, a group of dimension 1 (lines in 2D)",
    );
    refuse(
        r#""set": "load""#,
        r#""set": "C""#,
        "set 'C' is a group of dimension 0",
    );
    let generated = text.replace(
        r#"{ "file": "meshes/cook-membrane-16.msh" }"#,
        r#"{ "rectangle": { "size": [48, 60], "cells": [4, 4] } }"#,
    );
    let scene = SceneFile::parse(&generated, &dir.join("cook-membrane.json")).unwrap();
    let message = scene.build::<2>().unwrap_err().to_string();
    assert!(message.contains("the mesh has no named sets"), "{message}");
}

#[test]
fn a_nodal_force_on_a_set_is_carried_by_the_constraints() {
    // Cook's membrane loaded by 0.5 on its node C instead of the traction:
    // equilibrium makes the clamp's reaction -0.5 (Newton tolerance 1e-10).
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let text = std::fs::read_to_string(dir.join("cook-membrane.json"))
        .unwrap()
        .replace(
            r#"{ "traction": { "region": { "set": "load" }, "traction": [0, 0.0625] } }"#,
            r#"{ "nodal_force": { "region": { "set": "C" }, "force": [0, 0.5] } }"#,
        );
    let scene = SceneFile::parse(&text, &dir.join("cook-membrane.json")).unwrap();
    let mut run = Run::<2>::new(scene.build::<2>().unwrap()).unwrap();
    while run.frame < run.schedule.frame_count() {
        run.advance_frame().unwrap();
    }
    let r = run.world().reactions().unwrap()[0][0];
    assert!(
        (r.force[1] + 0.5).abs() < 1e-10 && r.force[0].abs() < 1e-10,
        "{r:?}"
    );
    let body = &run.model.deformables[0];
    let c = body.mesh.set("C").unwrap().nodes[0] as usize;
    assert!(run.state.deformables[0].positions[c][1] > body.mesh.positions[c][1] + 1.0);
}

/// A unit square (2D) or a 1 x 1 x 0.25 slab (3D) on rollers on its faces
/// through the origin, nominal traction `traction` on x = 1, static.
fn rollers_under_traction(dimension: usize, material: &str, extra: &str) -> String {
    let (mesh, axes, point) = if dimension == 2 {
        (
            r#"{ "rectangle": { "size": [1, 1], "cells": [2, 2] } }"#,
            2,
            "[1, 0]",
        )
    } else {
        (
            r#"{ "box": { "size": [1, 1, 0.25], "cells": [2, 2, 1] } }"#,
            3,
            "[1, 0, 0]",
        )
    };
    let normal = |k: usize, sign: &str| {
        let mut n = vec!["0"; axes];
        n[k] = sign;
        format!("[{}]", n.join(", "))
    };
    let origin = if dimension == 2 {
        "[0, 0]"
    } else {
        "[0, 0, 0]"
    };
    let mut constraints = vec![
        format!(
            r#"{{ "region": {{ "half_space": {{ "point": {origin}, "normal": {} }} }}, "axes": ["x"] }}"#,
            normal(0, "-1")
        ),
        format!(
            r#"{{ "region": {{ "half_space": {{ "point": {origin}, "normal": {} }} }}, "axes": ["y"] }}"#,
            normal(1, "-1")
        ),
    ];
    if dimension == 3 {
        // Both z faces on rollers: the slab is in plane strain.
        constraints.push(r#"{ "region": "all", "axes": ["z"] }"#.into());
    }
    let traction = if dimension == 2 {
        "[2e4, 0]"
    } else {
        "[2e4, 0, 0]"
    };
    format!(
        r#"{{
  "settings": {{ "dimension": {dimension}, "duration": 1, "frame_rate": 1, "gravity": {origin}, "integrator": {{ "static": {{ "tolerance": 1e-12 }} }} }},
  {extra}
  "materials": {{ "m": {{ "density": 1000, "model": {{ "{material}": {{ "youngs_modulus": 1e5, "poisson_ratio": 0.3 }} }} }} }},
  "bodies": [{{ "name": "b", "material": "m", "mesh": {mesh},
    "constraints": [{}],
    "loads": [{{ "traction": {{ "region": {{ "half_space": {{ "point": {point}, "normal": {} }} }}, "traction": {traction} }} }}] }}]
}}"#,
        constraints.join(", "),
        normal(0, "1")
    )
}

/// The element outputs of the first element after the static solve.
fn solved_outputs<const D: usize>(text: &str) -> piola::deformable::ElementOutput<D>
where
    piola::Dim<D>: piola::Spatial<D>,
{
    let scene = SceneFile::parse(text, Path::new("rollers.json")).unwrap();
    let mut run = Run::<D>::new(scene.build::<D>().unwrap()).unwrap();
    run.advance_frame().unwrap();
    let (body, s) = (&run.model.deformables[0], &run.state.deformables[0]);
    element_outputs(body, &s.positions, &s.activations)[0]
}

#[test]
fn plane_strain_outputs_carry_the_out_of_plane_stress_of_the_3d_solid() {
    // Linear, plane strain, uniaxial sigma_xx = 2e4: sigma_zz = nu sigma_xx
    // exactly, principal stresses (2e4, 6e3, 0), von Mises
    // sqrt(sx^2 - sx sz + sz^2); 1e-12 relative as in the patch test.
    let linear = solved_outputs::<2>(&rollers_under_traction(2, "linear", ""));
    let (sx, sz) = (2e4, 0.3 * 2e4);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * 2e4;
    assert!(
        close(linear.cauchy_stress_3d[(2, 2)], sz),
        "{}",
        linear.cauchy_stress_3d
    );
    let p = linear.principal_stresses();
    assert!(
        close(p[0], sx) && close(p[1], sz) && close(p[2], 0.0),
        "{p:?}"
    );
    assert!(close(
        linear.von_mises,
        (sx * sx - sx * sz + sz * sz).sqrt()
    ));
    // Neo-Hookean at 20% strain: the 2D plane-strain element's sigma_zz and
    // sigma_xx equal those of a 3D slab held on z rollers, which is plane
    // strain in fact. Both states are homogeneous, solved to 1e-12 of the
    // load: 1e-9 relative bounds what the two Newton solves leave.
    let flat = solved_outputs::<2>(&rollers_under_traction(2, "neo_hookean", ""));
    let slab = solved_outputs::<3>(&rollers_under_traction(3, "neo_hookean", ""));
    for (i, j) in [(0, 0), (1, 1), (2, 2)] {
        let (a, b) = (flat.cauchy_stress_3d[(i, j)], slab.cauchy_stress_3d[(i, j)]);
        assert!((a - b).abs() <= 1e-9 * 2e4, "sigma_{i}{j}: 2D {a}, 3D {b}");
    }
    assert!(
        flat.cauchy_stress_3d[(2, 2)] > 1e3,
        "a real out-of-plane stress"
    );
    // S = F^-1 P and E = (F^T F - I)/2 against their definitions: the
    // slab's S_xx is the nominal traction over F_xx (uniaxial, dead load).
    let f = slab.deformation_gradient;
    assert!((slab.second_piola_stress[(0, 0)] - 2e4 / f[(0, 0)]).abs() < 1e-8 * 2e4);
    let e = slab.green_strain;
    assert!((e[(0, 0)] - 0.5 * (f[(0, 0)].powi(2) - 1.0)).abs() < 1e-14);
    assert!((slab.small_strain[(0, 0)] - (f[(0, 0)] - 1.0)).abs() < 1e-14);
}

#[test]
fn frames_write_the_cell_fields_the_scene_asks_for() {
    use piola::io::series::FrameMeasures;
    use piola::recorder::Recorder;
    let dir = std::env::temp_dir().join(format!("piola-static-fields-{}", std::process::id()));
    let frame = |extra: &str| {
        let _ = std::fs::remove_dir_all(&dir);
        let text = rollers_under_traction(2, "linear", extra);
        let scene = SceneFile::parse(&text, Path::new("rollers.json")).unwrap();
        let run = Run::<2>::new(scene.build::<2>().unwrap()).unwrap();
        let mut recorder = Recorder::create(&dir, &run.model, false).unwrap();
        recorder
            .record(&run.model, &run.state, &FrameMeasures::default())
            .unwrap();
        recorder.flush().unwrap();
        std::fs::read_to_string(dir.join("frames/00000.vtu")).unwrap()
    };
    let default = frame("");
    assert!(default.contains(r#"Name="cauchy_stress" NumberOfComponents="9""#));
    assert!(default.contains(r#"Name="principal_stresses" NumberOfComponents="3""#));
    // Compressed by default; ASCII on request, with the values as text.
    assert!(default.contains(r#"compressor="vtkZLibDataCompressor""#));
    let chosen = frame(
        r#""outputs": { "cell_fields": ["green_strain", "deformation_gradient"],
                        "vtu_encoding": "ascii" },"#,
    );
    assert!(!chosen.contains("compressor"));
    assert!(!chosen.contains("cauchy_stress") && chosen.contains(r#"Name="green_strain""#));
    // At rest F = I: its 2D padding has F_zz = 1.
    assert!(
        chosen.contains("1e0 0e0 0e0 0e0 1e0 0e0 0e0 0e0 1e0"),
        "{chosen}"
    );
    let none = frame(r#""outputs": { "cell_fields": [] },"#);
    assert!(!none.contains("NumberOfComponents=\"9\""));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_reactions_moment_is_about_its_constraints_point() {
    // The patch test's x rollers carry F = (-1000, 0, 0) N spread over the
    // face x = 0 as uniform stress: its centre (0, 0.5, 0.5) contracts by
    // nu 1e-2 to (0, 0.4985, 0.4985) at the end. About the origin the
    // moment is r_c x F = (0, -498.5, 498.5); about the point p = (0, 0.5,
    // 0.5) given to the constraint it is that minus p x F = (0, -500, 500).
    // Tolerance 1e-12 of 1000 N m, the rounding of the stress test above.
    let rollers = r#""normal": [-1, 0, 0] } }, "axes": ["x"] }"#;
    let text = patch_scene().replace(
        rollers,
        r#""normal": [-1, 0, 0] } }, "axes": ["x"], "moment_about": [0, 0.5, 0.5] }"#,
    );
    for (scene, expected) in [
        (patch_scene(), [0.0, -498.5, 498.5]),
        (text, [0.0, 1.5, -1.5]),
    ] {
        let mut run = run_of(&scene);
        for _ in 0..4 {
            run.advance_frame().unwrap();
        }
        let r = run.world().reactions().unwrap()[0][0];
        for k in 0..3 {
            assert!(
                (r.moment[k] - expected[k]).abs() < 1e-12 * 1000.0,
                "{r:?} against {expected:?}"
            );
        }
    }
    let bad = SceneFile::parse(
        &patch_scene().replace(
            rollers,
            r#""normal": [-1, 0, 0] } }, "axes": ["x"], "moment_about": [0, 0.5] }"#,
        ),
        Path::new("static.json"),
    )
    .unwrap()
    .build::<3>()
    .unwrap_err()
    .to_string();
    assert!(
        bad.contains("bodies[0].constraints[0].moment_about: has 2 components"),
        "{bad}"
    );
}
