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
    let explicit = hanging_bar(1)
        .replace("static", "explicit")
        .replace(r#""tolerance": 1e-10"#, "");
    assert!(run_of(&explicit).world().reactions().is_none());
}
