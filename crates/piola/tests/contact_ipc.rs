//! Barrier contact between and within deformable bodies (IPC): the scenes
//! of `scenes/` that use it, with the invariants the method guarantees —
//! no two surface faces ever intersect (checked at every step by the
//! independent face–face test, not by the distances the solve uses),
//! momentum conserved where no external force acts.

use std::path::Path;

use piola::scene::{Run, SceneFile};
use piola::{Dim, Spatial, Vector};
use serde_json::{json, Value};

fn run(name: &str) -> Run<3> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name);
    Run::new(SceneFile::load(&path).unwrap().build::<3>().unwrap()).unwrap()
}

/// The intersecting face pairs of the bodies with a contact material.
fn intersections(run: &Run<3>) -> usize {
    run.model.surface_intersections(&run.state)
}

fn momentum(run: &Run<3>, body: usize) -> Vector<3> {
    let (m, s) = (
        &run.model.deformables[body].mass,
        &run.state.deformables[body],
    );
    s.velocities.iter().zip(m).map(|(v, m)| v * *m).sum()
}

#[test]
fn soft_cubes_meeting_head_on_keep_momentum_and_separate() {
    let mut run = run("soft-cubes-head-on.json");
    let p0 = momentum(&run, 0);
    let scale = p0.norm();
    let (mut touched, mut worst) = (false, 0.0f64);
    let dt = run.max_step();
    let steps = (run.schedule.frame_end(run.schedule.frame_count()) / dt).round() as usize;
    for _ in 0..steps {
        run.step(dt).unwrap();
        assert_eq!(intersections(&run), 0, "t = {}", run.state.time);
        // Backward Euler conserves momentum up to dt times the sum of the
        // Newton residual, ~1e-10 of the forces here (tolerance 1e-10).
        let total = momentum(&run, 0) + momentum(&run, 1);
        worst = worst.max(total.norm() / scale);
        touched |= momentum(&run, 0).x < 0.5 * p0.x;
    }
    assert!(
        worst <= 1e-9,
        "total momentum drifted to {worst:.2e} of one cube's"
    );
    assert!(touched, "the cubes never met");
    // They bounced apart: the left cube moves left, and a gap opened.
    let (left, right) = (&run.state.deformables[0], &run.state.deformables[1]);
    let max_left = left.positions.iter().map(|p| p.x).fold(f64::MIN, f64::max);
    let min_right = right.positions.iter().map(|p| p.x).fold(f64::MAX, f64::min);
    assert!(
        momentum(&run, 0).x < 0.0,
        "left cube still moving right: {}",
        momentum(&run, 0).x
    );
    assert!(
        min_right - max_left > 0.0,
        "no gap: {}",
        min_right - max_left
    );
    eprintln!(
        "momentum error {worst:.2e}, final gap {:.4} m",
        min_right - max_left
    );
}

/// The mean heights of the bottom and top faces of a cube of side `l`
/// (the nodes within `l / 10` of its lowest and highest): in uniaxial
/// stress the faces stay flat.
fn bottom_and_top<const D: usize>(run: &Run<D>, body: usize, l: f64) -> (f64, f64)
where
    Dim<D>: Spatial<D>,
{
    let y: Vec<f64> = run.state.deformables[body]
        .positions
        .iter()
        .map(|p| p[1])
        .collect();
    let mean = |near: f64| {
        let face: Vec<f64> = y
            .iter()
            .copied()
            .filter(|v| (v - near).abs() < 0.1 * l)
            .collect();
        face.iter().sum::<f64>() / face.len() as f64
    };
    (
        mean(y.iter().copied().fold(f64::MAX, f64::min)),
        mean(y.iter().copied().fold(f64::MIN, f64::max)),
    )
}

#[test]
fn soft_cube_rests_on_the_ground_at_the_linear_static_compression() {
    rests_at_the_linear_static_compression(run("soft-cube-on-ground.json"));
}

#[test]
fn soft_cube_rests_on_a_static_box_at_the_linear_static_compression() {
    // The ground plane replaced by a static rigid box, wider than the cube,
    // with its top face at y = 0: the barrier now holds the cube off the
    // box's two top triangles, not a half-space. Five bottom nodes lie right
    // above the top face's diagonal, where a point has a pair with either
    // triangle (docs/contact.md, "Flat obstacles").
    rests_at_the_linear_static_compression(run("soft-cube-on-box.json"));
}

#[test]
fn a_soft_body_that_starts_inside_a_static_box_is_refused_naming_both() {
    // The cube of soft-cube-on-box.json lowered 2 cm into the table.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/soft-cube-on-box.json");
    let mut scene: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    scene["bodies"][0]["transform"]["translation"] = json!([-0.05, -0.02, -0.05]);
    let Err(error) = SceneFile::parse(&scene.to_string(), &path)
        .unwrap()
        .build::<3>()
    else {
        panic!("an intersecting start is refused");
    };
    let error = error.to_string();
    assert!(
        error.contains("body 'cube'") && error.contains("rigid body 'table'"),
        "{error}"
    );
}

#[test]
fn soft_square_rests_on_a_static_box_in_2d_at_the_linear_static_compression() {
    // The 2D obstacle path (a box's boundary segments as fixed faces): a
    // 0.1 m square, plane strain with nu = 0 so that uniaxial stress is
    // exact, dropped 1 cm onto a static box whose top is at y = 0.
    let text = r#"{ "settings": { "dimension": 2, "duration": 2.0, "frame_rate": 20,
          "dt": 0.016666666666666666,
          "integrator": { "implicit": { "tolerance": 1e-8, "max_iterations": 100, "soft_contact": {} } } },
        "materials": { "rubber": { "density": 1000, "plane_mode": "plane_strain",
          "model": { "neo_hookean": { "youngs_modulus": 3e5, "poisson_ratio": 0.0 } } } },
        "contact_materials": { "ground": { "restitution": 0.0, "friction": 0.0 } },
        "bodies": [ { "name": "square", "material": "rubber",
          "mesh": { "rectangle": { "size": [0.1, 0.1], "cells": [8, 8] } },
          "transform": { "translation": [-0.05, 0.01] }, "contact": { "friction": 0.0 } } ],
        "rigid_bodies": [ { "name": "table", "kind": "static", "shape": { "box": { "size": [0.3, 0.1] } },
          "position": [0.0, -0.05], "contact_material": "ground" } ] }"#;
    let scene = SceneFile::parse(text, Path::new("square-on-box-2d.json")).unwrap();
    rests_at_the_linear_static_compression(Run::new(scene.build::<2>().unwrap()).unwrap());
}

/// Runs a scene with a frictionless 10 cm rubber cube or square (E = 3e5
/// Pa, 1000 kg/m^3, uniaxial) dropped 1 cm onto a support whose top is at
/// y = 0, and checks the rest state.
fn rests_at_the_linear_static_compression<const D: usize>(mut run: Run<D>)
where
    Dim<D>: Spatial<D>,
{
    let dt = run.max_step();
    let steps = (run.schedule.frame_end(run.schedule.frame_count()) / dt).round() as usize;
    for _ in 0..steps {
        run.step(dt).unwrap();
        assert_eq!(
            run.model.surface_intersections(&run.state),
            0,
            "t = {}",
            run.state.time
        );
        let lowest = run.state.deformables[0]
            .positions
            .iter()
            .map(|p| p[1])
            .fold(f64::MAX, f64::min);
        assert!(
            lowest > 0.0,
            "t = {}: a node at y = {lowest} is below the ground",
            run.state.time
        );
    }
    // Linear elasticity on frictionless ground: uniaxial stress
    // sigma_yy = -rho g (L - y), so the cube shortens by rho g L^2 / (2 E).
    let (rho, g, l, e) = (1000.0, 9.81, 0.1, 3e5);
    let expected = rho * g * l * l / (2.0 * e);
    let s = &run.state.deformables[0];
    let (bottom, top) = bottom_and_top(&run, 0, l);
    let shortening = l - (top - bottom);
    let speed = s.velocities.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let dhat = run.model.soft_contact.unwrap().dhat;
    // The bottom strain is rho g L / E = 0.33%.
    rests_at("shortening", shortening, expected, bottom, dhat, speed);
}

/// Prints and checks a body at rest on a support: every node (and rigid
/// body) slower than 0.1 mm/s, held off the support by the barrier within
/// its reach, and its shortening (or sink) within 1% of the linear
/// estimate: at strains of a few tenths of a percent Neo-Hookean departs
/// from linear elasticity by that order, and 1% (the issue's target)
/// allows it.
fn rests_at(what: &str, measured: f64, expected: f64, gap: f64, dhat: f64, speed: f64) {
    eprintln!(
        "{what} {measured:.4e} m vs linear {expected:.4e} m ({:+.2}%), gap to the support {gap:.3e} m (dhat {dhat:.3e}), fastest {speed:.2e} m/s",
        100.0 * (measured / expected - 1.0)
    );
    assert!(speed < 1e-4, "still moving at {speed} m/s");
    assert!(gap > 0.0 && gap < dhat, "gap {gap} (dhat {dhat})");
    assert!(
        (measured / expected - 1.0).abs() < 0.01,
        "{what} {measured} vs {expected}"
    );
}

#[test]
fn four_soft_cubes_stack_at_the_linear_static_compression() {
    let mut run = run("soft-cube-stack.json");
    let dt = run.max_step();
    assert!((dt - 1.0 / 60.0).abs() < 1e-12);
    let steps = (run.schedule.frame_end(run.schedule.frame_count()) / dt).round() as usize;
    for _ in 0..steps {
        run.step(dt).unwrap();
        assert_eq!(intersections(&run), 0, "t = {}", run.state.time);
    }
    // Linear elasticity, uniaxial stress: cube k from the top (k = 1..4)
    // carries k - 1 cubes and its own weight, and shortens by
    // rho g L^2 / E (k - 1/2); the four together by 8 rho g L^2 / E.
    let (rho, g, l, e) = (1000.0, 9.81, 0.1, 3e5);
    let unit = rho * g * l * l / e;
    let dhat = run.model.soft_contact.unwrap().dhat;
    let (mut total, mut below) = (0.0, 0.0);
    let mut height = 0.0;
    for b in 0..4 {
        let (bottom, top) = bottom_and_top(&run, b, l);
        let shortening = l - (top - bottom);
        let expected = unit * (4 - b) as f64 - 0.5 * unit;
        let gap = bottom - below;
        eprintln!(
            "cube {}: shortening {shortening:.4e} m vs linear {expected:.4e} m ({:+.2}%), gap below {gap:.3e} m",
            b + 1,
            100.0 * (shortening / expected - 1.0)
        );
        // Each cube rests on the one below (or the ground) within the barrier's reach.
        assert!(
            gap > 0.0 && gap < dhat,
            "cube {}: gap {gap} (dhat {dhat})",
            b + 1
        );
        total += shortening;
        below = top;
        height = top;
    }
    let expected = 8.0 * unit;
    let speed = run
        .state
        .deformables
        .iter()
        .flat_map(|s| s.velocities.iter())
        .map(|v| v.norm())
        .fold(0.0, f64::max);
    eprintln!(
        "stack: height {height:.5} m, compression {total:.4e} m vs linear {expected:.4e} m ({:+.2}%), fastest node {speed:.2e} m/s",
        100.0 * (total / expected - 1.0)
    );
    // At rest: every node slower than 0.1 mm/s.
    assert!(speed < 1e-4, "still moving at {speed} m/s");
    // The height itself is within 1% of 4 L minus the linear compression
    // (the gaps are below dhat); the compression alone, the stricter test,
    // within the 1% by which Neo-Hookean departs from linear at the bottom
    // cube's strain of 0.6%.
    assert!((height / (4.0 * l - expected) - 1.0).abs() < 0.01);
    assert!(
        (total / expected - 1.0).abs() < 0.01,
        "compression {total} vs {expected}"
    );
}

/// The incline scene (gravity turned by 30 degrees against a level ground)
/// with friction coefficient `mu` on both sides and at most `lagging`
/// friction updates per step: the mean velocity of the cube along the
/// slope and the friction updates made at every step.
fn slide(mu: f64, lagging: usize) -> Vec<(f64, f64, usize)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/soft-cube-incline.json");
    let mut scene: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    scene["contact_materials"]["incline"]["friction"] = json!(mu);
    scene["bodies"][0]["contact"]["friction"] = json!(mu);
    scene["settings"]["integrator"]["implicit"]["soft_contact"]["friction_iterations"] =
        json!(lagging);
    let mut run = Run::new(
        SceneFile::parse(&scene.to_string(), &path)
            .unwrap()
            .build::<3>()
            .unwrap(),
    )
    .unwrap();
    let mass: f64 = run.model.deformables[0].mass.iter().sum();
    let dt = run.max_step();
    let steps = (run.schedule.frame_end(run.schedule.frame_count()) / dt).round() as usize;
    let mut history = Vec::new();
    for _ in 0..steps {
        run.step(dt).unwrap();
        assert_eq!(intersections(&run), 0, "mu {mu}, t = {}", run.state.time);
        let updates = run.world().newton_reports()[0].friction_updates;
        history.push((run.state.time, momentum(&run, 0).x / mass, updates));
    }
    history
}

/// The least-squares slope of the velocity over the second half second.
fn acceleration(history: &[(f64, f64, usize)]) -> f64 {
    let window: Vec<_> = history.iter().filter(|p| p.0 >= 0.5 - 1e-9).collect();
    let n = window.len() as f64;
    let (mt, mv) = (
        window.iter().map(|p| p.0).sum::<f64>() / n,
        window.iter().map(|p| p.1).sum::<f64>() / n,
    );
    window.iter().map(|p| (p.0 - mt) * (p.1 - mv)).sum::<f64>()
        / window.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>()
}

#[test]
fn soft_cube_on_an_incline_sticks_above_tan_theta_and_slides_below() {
    let theta = 30f64.to_radians();
    // mu = 0.6 > tan 30 = 0.577: static friction holds; what moves is the
    // creep of IPC's smoothed friction, below its speed eps_v = 1e-3 m/s.
    let stick = slide(0.6, 1);
    let creep = stick.last().unwrap().1;
    // mu = 0.5: slides at g (sin - mu cos) = 0.657 m/s^2.
    let slope = acceleration(&slide(0.5, 1));
    let expected = 9.81 * (theta.sin() - 0.5 * theta.cos());
    eprintln!(
        "mu 0.6: speed {creep:.3e} m/s after 1 s; mu 0.5: acceleration {slope:.4} m/s^2 vs {expected:.4} ({:+.2}%)",
        100.0 * (slope / expected - 1.0)
    );
    assert!(creep.abs() < 1e-3, "mu 0.6 does not stick: {creep} m/s");
    assert!(
        (slope / expected - 1.0).abs() < 0.02,
        "acceleration {slope} vs {expected}"
    );
}

#[test]
fn lagged_friction_iterates_until_the_solution_stops_moving() {
    // Friction frozen at the step's start, then at each solution until the
    // solution moves by less than the Newton tolerance (1e-8) of the step,
    // at most 8 times: each sliding step re-freezes it at least once (none
    // in the air), and the cube slides at g (sin - mu cos) within 2%.
    let history = slide(0.5, 8);
    let updates: Vec<usize> = history.iter().map(|p| p.2).collect();
    let slope = acceleration(&history);
    let expected = 9.81 * (30f64.to_radians().sin() - 0.5 * 30f64.to_radians().cos());
    eprintln!(
        "friction updates per step {:?}; acceleration {slope:.4} vs {expected:.4} ({:+.2}%)",
        &updates,
        100.0 * (slope / expected - 1.0)
    );
    assert!(updates.iter().all(|&u| u <= 8), "{updates:?}");
    assert!(
        updates[10..].iter().all(|&u| u > 1),
        "not re-lagged: {updates:?}"
    );
    // The criterion, not the cap, ends the late steps (each update shrinks
    // the change about 8-fold from 1e-4 of the step).
    assert!(
        updates[50..].iter().all(|&u| u < 8),
        "never settled: {updates:?}"
    );
    assert!(
        (slope / expected - 1.0).abs() < 0.02,
        "acceleration {slope} vs {expected}"
    );
}

#[test]
fn soft_squares_meeting_head_on_in_2d_keep_momentum_and_separate() {
    // The 2D path (point-edge pairs, segment faces) of the head-on scene:
    // two 0.1 m plane-strain squares at 4 m/s closing speed, no gravity.
    let square = |name: &str, x: f64, y: f64, v: f64| {
        format!(
            r#"{{ "name": "{name}", "material": "rubber",
                 "mesh": {{ "rectangle": {{ "size": [0.1, 0.1], "cells": [5, 5] }} }},
                 "transform": {{ "translation": [{x}, {y}] }}, "velocity": [{v}, 0],
                 "contact": {{ "friction": 0.0 }} }}"#
        )
    };
    let text = format!(
        r#"{{ "settings": {{ "dimension": 2, "duration": 0.15, "frame_rate": 200, "dt": 0.0025,
              "gravity": [0, 0],
              "integrator": {{ "implicit": {{ "tolerance": 1e-10, "max_iterations": 100 }} }} }},
            "materials": {{ "rubber": {{ "density": 1000, "plane_mode": "plane_strain",
              "model": {{ "stable_neo_hookean": {{ "youngs_modulus": 1e5, "poisson_ratio": 0.4 }} }} }} }},
            "bodies": [ {}, {} ] }}"#,
        square("left", -0.125, -0.05, 2.0),
        square("right", 0.025, -0.03, -2.0)
    );
    let scene = SceneFile::parse(&text, Path::new("head-on-2d.json")).unwrap();
    let mut run = Run::new(scene.build::<2>().unwrap()).unwrap();
    let momentum = |run: &Run<2>, b: usize| -> piola::Vector<2> {
        let (m, s) = (&run.model.deformables[b].mass, &run.state.deformables[b]);
        s.velocities.iter().zip(m).map(|(v, m)| v * *m).sum()
    };
    let scale = momentum(&run, 0).norm();
    let mut worst = 0.0f64;
    let dt = run.max_step();
    for _ in 0..60 {
        run.step(dt).unwrap();
        assert_eq!(
            run.model.surface_intersections(&run.state),
            0,
            "t = {}",
            run.state.time
        );
        worst = worst.max((momentum(&run, 0) + momentum(&run, 1)).norm() / scale);
    }
    let max_left = run.state.deformables[0]
        .positions
        .iter()
        .map(|p| p.x)
        .fold(f64::MIN, f64::max);
    let min_right = run.state.deformables[1]
        .positions
        .iter()
        .map(|p| p.x)
        .fold(f64::MAX, f64::min);
    eprintln!(
        "2D: momentum error {worst:.2e}, final gap {:.4} m",
        min_right - max_left
    );
    // As in 3D: the Newton residual (tolerance 1e-10) bounds the drift.
    assert!(worst <= 1e-9, "total momentum drifted to {worst:.2e}");
    assert!(
        momentum(&run, 0).x < 0.0 && min_right - max_left > 0.0,
        "they did not bounce apart"
    );
}

#[test]
fn rigid_box_rests_on_a_soft_block_at_the_linear_static_sink() {
    rigid_box_rests_on_the_soft_block(run("rigid-box-on-soft-block.json"));
}

#[test]
fn rigid_box_rests_on_a_soft_block_in_2d_at_the_linear_static_sink() {
    // The scene of rigid-box-on-soft-block.json in the plane (plane strain,
    // nu = 0: uniaxial stress exactly), the box's mass per unit depth the
    // 3D box's per unit area times the block's width.
    let text = r#"{ "settings": { "dimension": 2, "duration": 2.0, "frame_rate": 20,
          "dt": 0.016666666666666666,
          "integrator": { "implicit": { "tolerance": 1e-8, "max_iterations": 100, "soft_contact": {} } } },
        "materials": { "stiff rubber": { "density": 1000, "plane_mode": "plane_strain",
          "model": { "neo_hookean": { "youngs_modulus": 1e6, "poisson_ratio": 0.0 } } } },
        "contact_materials": { "rough": { "restitution": 0.0, "friction": 0.5 } },
        "bodies": [ { "name": "soft block", "material": "stiff rubber",
          "mesh": { "rectangle": { "size": [0.2, 0.2], "cells": [4, 4] } },
          "transform": { "translation": [-0.1, 0.001] }, "contact": { "friction": 0.5 } } ],
        "rigid_bodies": [
          { "name": "ground", "kind": "static", "shape": { "plane": { "normal": [0, 1] } },
            "contact_material": "rough" },
          { "name": "rigid box", "shape": { "box": { "size": [0.3, 0.1] } }, "density": 906.25,
            "position": [0.0, 0.252], "contact_material": "rough" } ] }"#;
    let scene = SceneFile::parse(text, Path::new("rigid-box-on-soft-block-2d.json")).unwrap();
    rigid_box_rests_on_the_soft_block(Run::new(scene.build::<2>().unwrap()).unwrap());
}

/// The mean heights of the bottom and top faces of the structured block
/// `deformables[0]` (side `h`, its lowest rest face at its lowest node),
/// each node weighted by its share of the face (1/2 per side of the face
/// it lies on): by Betti's theorem their difference under any loads with
/// the same resultants is the linear shortening of uniaxial stress.
fn tributary_bottom_and_top<const D: usize>(run: &Run<D>, h: f64) -> (f64, f64)
where
    Dim<D>: Spatial<D>,
{
    let rest = &run.model.deformables[0].mesh.positions;
    let low = Vector::<D>::from_fn(|k, _| rest.iter().map(|p| p[k]).fold(f64::MAX, f64::min));
    let on = |a: f64, b: f64| (a - b).abs() < 1e-9 * h;
    let mean = |level: f64| {
        let (mut sum, mut weight) = (0.0, 0.0);
        for (x, r) in run.state.deformables[0].positions.iter().zip(rest) {
            if on(r[1], level) {
                let w: f64 = (0..D)
                    .filter(|&k| k != 1 && (on(r[k], low[k]) || on(r[k], low[k] + h)))
                    .map(|_| 0.5)
                    .product();
                sum += w * x[1];
                weight += w;
            }
        }
        sum / weight
    };
    (mean(low[1]), mean(low[1] + h))
}

/// A dynamic rigid box (wider than the block, rigid body 1) dropped 1 mm
/// onto a soft block (0.2 m, E = 1e6 Pa, nu = 0, 1000 kg/m^3) at
/// dt = 1/60 s, both degrees of freedom of one Newton solve (the box an
/// affine body): after 2 s it rests, and the block has shortened by the
/// linear static amount `m g H / (E A) + rho g H^2 / (2 E)` (uniaxial stress
/// under the box's weight and its own), measured between the faces'
/// tributary means: the barrier's nodal loads are not the consistent ones
/// of a uniform pressure (the corners, less loaded, sit 20 um farther from
/// the box than the middle), and the plain means of the coarse faces
/// differ from the tributary ones by 1%.
fn rigid_box_rests_on_the_soft_block<const D: usize>(mut run: Run<D>)
where
    Dim<D>: Spatial<D>,
{
    let dt = run.max_step();
    assert!((dt - 1.0 / 60.0).abs() < 1e-12);
    let steps = (run.schedule.frame_end(run.schedule.frame_count()) / dt).round() as usize;
    for _ in 0..steps {
        run.step(dt).unwrap();
        assert_eq!(
            run.model.surface_intersections(&run.state),
            0,
            "t = {}",
            run.state.time
        );
    }
    let (rho, g, h, e): (f64, f64, f64, f64) = (1000.0, 9.81, 0.2, 1e6);
    let area = h.powi(D as i32 - 1);
    let mass = run.model.rigid_bodies[1].model.mass;
    let expected = mass * g * h / (e * area) + rho * g * h * h / (2.0 * e);
    let (bottom, top) = tributary_bottom_and_top(&run, h);
    let sink = h - (top - bottom);
    let body = &run.state.rigid[1];
    let gap = body.position[1] - 0.05 - top;
    let dhat = run.model.soft_contact.unwrap().dhat;
    let speed = run.state.deformables[0]
        .velocities
        .iter()
        .map(|v| v.norm())
        .fold(body.velocity.norm(), f64::max);
    // Strain 0.3% at the bottom.
    rests_at("sink", sink, expected, gap, dhat, speed);
}

#[test]
fn a_jointed_collider_beside_barrier_rigid_bodies_is_refused_naming_it() {
    // rigid-box-on-soft-block.json with a paddle hinged to a static post:
    // it would meet the box (a degree of freedom of the implicit solve)
    // outside the solve.
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/rigid-box-on-soft-block.json");
    let mut scene: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let rigid = scene["rigid_bodies"].as_array_mut().unwrap();
    rigid.push(json!({
        "name": "paddle", "kind": "dynamic", "density": 500,
        "shape": { "box": { "size": [0.1, 0.02, 0.1] } }, "position": [0.5, 0.5, 0.0]
    }));
    rigid.push(json!({
        "name": "post", "kind": "static", "shape": { "ball": { "radius": 0.01 } },
        "position": [0.5, 0.6, 0.0]
    }));
    scene["joints"] = json!([{ "kind": { "ball": {} }, "body_a": "post", "body_b": "paddle", "anchor": [0.5, 0.6, 0.0] }]);
    let built = SceneFile::parse(&scene.to_string(), &path)
        .unwrap()
        .build::<3>()
        .unwrap();
    let Err(error) = Run::new(built) else {
        panic!("a jointed collider beside barrier rigid bodies is refused");
    };
    let error = error.to_string();
    assert!(
        error.contains("rigid body 'paddle'") && error.contains("held by a joint"),
        "{error}"
    );
}

#[test]
fn a_soft_cube_on_a_kinematic_conveyor_slides_at_mu_g_then_rides_with_it() {
    // scenes/soft-cube-on-conveyor.json: a belt (kinematic box) moving at
    // 0.5 m/s under a cube at rest, mu = 0.5: Coulomb friction accelerates
    // the cube at mu g = 4.905 m/s^2 until t = 0.102 s, then it rides at the
    // belt's speed (static friction: IPC's creep is below eps_v = 1e-3 m/s).
    let mut run = run("soft-cube-on-conveyor.json");
    let mass: f64 = run.model.deformables[0].mass.iter().sum();
    let dt = run.max_step();
    let mut history = Vec::new();
    for _ in 0..30 {
        run.step(dt).unwrap();
        assert_eq!(intersections(&run), 0, "t = {}", run.state.time);
        history.push((run.state.time, momentum(&run, 0).x / mass));
    }
    // The least-squares slope while sliding, after the first contact steps.
    let window: Vec<_> = history
        .iter()
        .filter(|p| p.0 > 0.025 && p.0 < 0.085)
        .collect();
    let n = window.len() as f64;
    let (mt, mv) = (
        window.iter().map(|p| p.0).sum::<f64>() / n,
        window.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let slope = window.iter().map(|p| (p.0 - mt) * (p.1 - mv)).sum::<f64>()
        / window.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
    let riding = history.last().unwrap().1;
    let belt = &run.state.rigid[0];
    eprintln!(
        "conveyor: slope {slope:.4} m/s^2 vs 4.905 ({:+.2}%), speed at 0.3 s {riding:.5} m/s, belt at x = {}",
        100.0 * (slope / 4.905 - 1.0),
        belt.position.x
    );
    assert!((slope / 4.905 - 1.0).abs() < 0.02, "slope {slope}");
    // Static friction's creep (below eps_v) at most 0.2% of 0.5 m/s.
    assert!((riding - 0.5).abs() < 1e-3, "speed {riding}");
    // The belt follows its script to rounding: 0.5 m/s for 0.3 s.
    assert!(
        (belt.position.x - 0.15).abs() < 1e-12,
        "belt at {}",
        belt.position.x
    );
    assert_eq!(belt.velocity, Vector::<3>::new(0.5, 0.0, 0.0));
}

#[test]
fn a_run_rebuilt_from_its_state_takes_the_same_steps() {
    // A resumed run builds its solvers afresh: from the state (and contact
    // carry) of every step of the cube's landing on the ground, a new run
    // takes bitwise the same next step. (The first CCD of a fresh solver
    // once missed the ground, which the last solve had set up: its initial
    // guess crossed the ground and Newton failed where contact begins.)
    let mut whole = run("soft-cube-on-ground.json");
    let dt = whole.max_step();
    for _ in 0..8 {
        let mut rebuilt = run("soft-cube-on-ground.json");
        rebuilt.resume_at(
            whole.state.clone(),
            whole.world().contact_carry(),
            whole.frame,
            whole.steps,
        );
        whole.step(dt).unwrap();
        rebuilt.step(dt).unwrap();
        assert!(whole.state == rebuilt.state, "t = {}", whole.state.time);
    }
    assert!(
        whole.world().newton_reports()[0].contact_pairs > 0,
        "the cube reached the ground"
    );
}

/// Runs the scene's whole duration (`steps` steps of its dt), asserting no
/// surface intersection after any step.
fn run_to_end_without_intersection(run: &mut Run<3>, steps: usize) {
    let dt = run.max_step();
    assert_eq!((run.schedule.duration / dt).round() as usize, steps);
    for _ in 0..steps {
        run.step(dt).unwrap();
        assert_eq!(intersections(run), 0, "t = {}", run.state.time);
    }
}

#[test]
fn twenty_soft_balls_poured_into_the_bowl_rest_inside_it_and_never_intersect() {
    // `scenes/soft-pile.json`: twenty Neo-Hookean balls (960 tets each)
    // dropped into the static bowl mesh, implicit with barrier contact at
    // dt = 1/60 s, for the scene's 3 s.
    let mut pile = run("soft-pile.json");
    run_to_end_without_intersection(&mut pile, 180);
    // At rest: a mean speed below 1 mm/s, KE < m (1e-3 m/s)^2 / 2.
    let mass: f64 = pile
        .model
        .deformables
        .iter()
        .map(|b| b.mass.iter().sum::<f64>())
        .sum();
    let kinetic = pile.model.kinetic_energy(&pile.state);
    assert!(kinetic < 0.5 * mass * 1e-6, "kinetic energy {kinetic} J");
    // Inside the bowl (`meshes/bowl.obj` at the origin: rim radius
    // 0.606 m, rim height 0.35 m): every ball's centroid below the rim.
    for (body, state) in pile.model.deformables.iter().zip(&pile.state.deformables) {
        let n = state.positions.len() as f64;
        let c = state.positions.iter().sum::<Vector<3>>() / n;
        assert!(
            c.y > 0.0 && c.y < 0.35 && c.x.hypot(c.z) < 0.606,
            "'{}' ends at {c:?}",
            body.name
        );
    }
}

#[test]
fn the_demo_ball_knocks_the_box_stack_into_the_bowl_without_intersection() {
    // `scenes/demo.json`: the muscle ball (2,202 tets) falls off-centre onto
    // three stacked rigid boxes (affine bodies of the barrier solve) in the
    // static bowl, implicit at dt = 1/60 s for the scene's 4 s.
    let mut demo = run("demo.json");
    let start: Vec<Vector<3>> = demo.state.rigid.iter().map(|s| s.position).collect();
    run_to_end_without_intersection(&mut demo, 240);
    // The upper two boxes (rigid bodies 3 and 4, 0.15 m cubes) have come
    // down by more than a third of their size and tilted by more than 20
    // degrees: the stack fell (standing, they would sink by a fraction of
    // dhat, 0.4 mm).
    for r in [3, 4] {
        let s = &demo.state.rigid[r];
        let name = &demo.model.rigid_bodies[r].name;
        assert!(
            s.position.y < start[r].y - 0.05,
            "'{name}' at {:?}",
            s.position
        );
        let up = s.rotation_matrix() * Vector::<3>::y();
        assert!(up.y.abs() < 20f64.to_radians().cos(), "'{name}' up {up:?}");
    }
    // The ball ends inside the bowl (rim radius 0.606 m, rim height 0.35 m).
    let ball = &demo.state.deformables[0].positions;
    let c = ball.iter().sum::<Vector<3>>() / ball.len() as f64;
    assert!(c.y > 0.0 && c.y < 0.35 && c.x.hypot(c.z) < 0.606, "{c:?}");
}

#[test]
fn a_rod_twisted_four_turns_each_way_coils_without_passing_through_itself() {
    // `scenes/twisting-rod.json` (IPC's twisting rod): a 0.4 x 0.02 x 0.02 m
    // stable Neo-Hookean rod, no gravity, its end faces rotated about the
    // rod's axis by four turns in opposite directions over 4 s, barrier
    // self-contact, implicit at dt = 1/100 s.
    let mut rod = run("twisting-rod.json");
    run_to_end_without_intersection(&mut rod, 400);
    let x = &rod.state.deformables[0].positions;
    // The ends followed their rotations: 1440 degrees bring every end
    // node back to its rest position (to the solver's rounding).
    let rest = &rod.model.deformables[0].mesh.positions;
    for (p, p0) in x.iter().zip(rest) {
        if p0.x == 0.0 || p0.x == 0.4 {
            assert!((p - p0).norm() < 1e-9, "end node at {p:?}, rest {p0:?}");
        }
    }
    // Coiled: a straight twisted rod keeps every node within its
    // half-diagonal (0.0141 m) of the axis; the loop it forms reaches
    // beyond three times that (0.058 m measured).
    let reach = x.iter().map(|p| p.y.hypot(p.z)).fold(0.0, f64::max);
    assert!(reach > 3.0 * 0.01 * 2f64.sqrt(), "reach {reach} m");
}

#[test]
fn barrier_contacts_of_a_cube_held_above_the_ground_are_its_bottom_nodes_pushed_up() {
    // The ground as a half-space, and as the top face of a static box (its
    // two triangles: point–face and edge–edge pairs of the contact surface).
    for scene in ["soft-cube-on-ground.json", "soft-cube-on-box.json"] {
        cube_above_the_ground_has_its_bottom_nodes_in_contact(run(scene));
    }
}

fn cube_above_the_ground_has_its_bottom_nodes_in_contact(mut run: Run<3>) {
    // The cube's bottom face placed at half the barrier's reach above y = 0.
    let dhat = run.model.soft_contact.as_ref().unwrap().dhat;
    let gap = 0.5 * dhat;
    let positions = &mut run.state.deformables[0].positions;
    let bottom = positions.iter().map(|p| p[1]).fold(f64::MAX, f64::min);
    for p in positions.iter_mut() {
        // The bottom face exactly at the gap, the rest shifted with it.
        p[1] = if p[1] == bottom {
            gap
        } else {
            p[1] + gap - bottom
        };
    }
    let bottom_nodes: Vec<Vector<3>> = positions.iter().filter(|p| p[1] == gap).copied().collect();
    assert_eq!(bottom_nodes.len(), 25);
    let contacts = run.model.barrier_contacts(&run.state);
    // Every active pair is within reach, and no nearer than the gap (the
    // ground is at y = 0). Its point lies on its first primitive, on the
    // cube's bottom face (pushed up) or on the ground (pushed down), under
    // the cube.
    for c in &contacts {
        assert!(
            c.distance < dhat && c.distance >= gap * (1.0 - 1e-12),
            "{c:?}"
        );
        assert!((c.normal.norm() - 1.0).abs() < 1e-12, "{c:?}");
        let on_cube = (c.point[1] - gap).abs() < 1e-12 * gap && c.normal[1] > 0.0;
        let on_ground = c.point[1].abs() < 1e-12 * gap && c.normal[1] < 0.0;
        assert!(on_cube || on_ground, "{c:?}");
        assert!(
            c.point[0].abs() <= 0.05 + dhat && c.point[2].abs() <= 0.05 + dhat,
            "{c:?}"
        );
    }
    // Each bottom node is pushed straight up from the ground, at the gap.
    for node in &bottom_nodes {
        assert!(
            contacts.iter().any(|c| c.point == *node
                && (c.distance - gap).abs() < 1e-12 * gap
                && (c.normal - Vector::<3>::y()).norm() < 1e-12),
            "node {node:?} has no contact"
        );
    }
    // Lifted beyond dhat, nothing is active.
    for p in run.state.deformables[0].positions.iter_mut() {
        p[1] += dhat;
    }
    assert!(run.model.barrier_contacts(&run.state).is_empty());
}

#[test]
fn barrier_contacts_between_two_cubes_lie_on_their_facing_faces_and_push_them_apart() {
    // Left cube's right face at x = -gap/2, the right cube's left face at
    // x = +gap/2: turned 45 degrees about x, so the facing squares cross
    // (line–line edge pairs), and shifted half a cell along y, so its
    // nodes sit above the left cube's edges (an edge's end point nearest
    // the other edge, the second primitive's).
    for (angle, shift) in [(std::f64::consts::FRAC_PI_4, 0.0), (0.0, 0.0125)] {
        cubes_facing_at_a_gap_touch_on_their_faces(angle, shift);
    }
}

fn cubes_facing_at_a_gap_touch_on_their_faces(angle: f64, shift: f64) {
    const AT: [f64; 2] = [0.3, 0.2];
    let mut run = run("soft-cubes-head-on.json");
    let dhat = run.model.soft_contact.as_ref().unwrap().dhat;
    let half = 0.25 * dhat;
    let place = |positions: &mut [Vector<3>], face_x: f64, right: bool| {
        let centre: Vector<3> = positions.iter().sum::<Vector<3>>() / positions.len() as f64;
        let face = if right {
            positions.iter().map(|p| p[0]).fold(f64::MAX, f64::min)
        } else {
            positions.iter().map(|p| p[0]).fold(f64::MIN, f64::max)
        };
        let (c, s) = if right {
            (angle.cos(), angle.sin())
        } else {
            (1.0, 0.0)
        };
        let dy = if right { shift } else { 0.0 };
        for p in positions.iter_mut() {
            let x = if p[0] == face {
                face_x
            } else {
                p[0] - face + face_x
            };
            let (y, z) = (p[1] - centre[1], p[2] - centre[2]);
            // Centred at (y, z) = AT, away from the origin.
            *p = Vector::<3>::new(x, AT[0] + c * y - s * z + dy, AT[1] + s * y + c * z);
        }
    };
    place(&mut run.state.deformables[0].positions, -half, false);
    place(&mut run.state.deformables[1].positions, half, true);
    let contacts = run.model.barrier_contacts(&run.state);
    assert!(contacts.len() > 25, "{} contacts", contacts.len());
    for c in &contacts {
        assert!((c.distance - 2.0 * half).abs() < 1e-9 * half, "{c:?}");
        let on_left =
            (c.point[0] + half).abs() < 1e-12 && (c.normal + Vector::<3>::x()).norm() < 1e-9;
        let on_right =
            (c.point[0] - half).abs() < 1e-12 && (c.normal - Vector::<3>::x()).norm() < 1e-9;
        assert!(on_left || on_right, "angle {angle}, shift {shift}: {c:?}");
        let (dy, dz) = (c.point[1] - AT[0], c.point[2] - AT[1]);
        assert!(dy.abs() <= 0.075 && dz.abs() <= 0.075, "{c:?}");
    }
    // Both orders occur: points on the left face and on the right face.
    assert!(contacts.iter().any(|c| c.point[0] < 0.0) && contacts.iter().any(|c| c.point[0] > 0.0));
}
