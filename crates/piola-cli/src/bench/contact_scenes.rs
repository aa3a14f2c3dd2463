//! Contact benchmarks of issue 4: `rigid-pile`, `pyramid`, `ball-bounce`
//! and `cradle`. Each reports the median wall time per step, the largest
//! penetration seen, the mean speed at the end and the largest
//! displacement of any body from its start.

use std::time::Instant;

use nalgebra::Vector3;
use piola::contact::ContactMaterial;
use piola::geometry::Shape;
use piola::rigid::{RigidBodyState, RigidSpace};
use piola::world::{Model, State};
use piola::{Dim, Simulation};

use super::{checked_steps, peak_rss_bytes, BenchArgs, JsonLine};

struct Run {
    ms_per_step: f64,
    max_penetration: f64,
    mean_speed: f64,
    max_drift: f64,
    steps: usize,
    /// Contacts in the last step.
    contacts: usize,
    /// Rigid pairs whose contacts the last step carried over from an
    /// earlier narrow phase.
    reused_pairs: usize,
    state: State<3>,
}

fn ground(model: &mut Model<3>, material: ContactMaterial) -> Result<(), String> {
    model
        .add_ground(Vector3::z(), material)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

fn cube(
    model: &mut Model<3>,
    name: &str,
    edge: f64,
    density: f64,
    at: Vector3<f64>,
    material: ContactMaterial,
) -> Result<(), String> {
    model
        .add_dynamic_shape(
            name,
            Shape::Box {
                half_extents: Vector3::repeat(0.5 * edge),
            },
            density,
            material,
            RigidBodyState::at_rest(at, Dim::<3>::identity_orientation()),
        )
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// Steps `model` for `duration` at `dt`, timing every step.
fn simulate(
    model: &Model<3>,
    mut state: State<3>,
    dt: f64,
    duration: f64,
    mut each: impl FnMut(&State<3>),
) -> Result<Run, String> {
    let mut sim = Simulation::explicit(model);
    let starts: Vec<Vector3<f64>> = state.rigid.iter().map(|s| s.position).collect();
    let steps = checked_steps(duration, dt)?;
    let mut times = Vec::with_capacity(steps);
    let (mut max_penetration, mut max_drift) = (0.0f64, 0.0f64);
    for _ in 0..steps {
        let t = Instant::now();
        sim.step(model, &mut state, dt).map_err(|e| e.to_string())?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        max_penetration = max_penetration.max(sim.max_penetration());
        for ((b, s), x0) in model.rigid_bodies.iter().zip(&state.rigid).zip(&starts) {
            if b.model.is_dynamic() {
                max_drift = max_drift.max((s.position - x0).norm());
            }
        }
        each(&state);
    }
    times.sort_by(f64::total_cmp);
    let dynamic: Vec<_> = model
        .rigid_bodies
        .iter()
        .zip(&state.rigid)
        .filter(|(b, _)| b.model.is_dynamic())
        .map(|(_, s)| s.velocity.norm())
        .collect();
    Ok(Run {
        ms_per_step: times[times.len() / 2],
        max_penetration,
        mean_speed: dynamic.iter().sum::<f64>() / dynamic.len().max(1) as f64,
        max_drift,
        steps,
        contacts: sim.contact_count(),
        reused_pairs: sim.reused_contact_pairs(),
        state,
    })
}

fn report(name: &str, run: &Run, bodies: usize) -> JsonLine {
    JsonLine::default()
        .text("bench", name)
        .integer("bodies", bodies as i64)
        .integer("steps", run.steps as i64)
        .number("ms_per_step", run.ms_per_step)
        .number("max_penetration", run.max_penetration)
        .number("mean_speed", run.mean_speed)
        .number("max_drift", run.max_drift)
        .integer("contacts", run.contacts as i64)
        .integer("reused_pairs", run.reused_pairs as i64)
}

/// `--boxes` cubes (default 1000) of edge 0.5 m, density 1, in a square
/// grid of side ceil(cbrt N) at a 0.6 m pitch centred on x = y = 0, filled
/// from the bottom layer (1000: 10x10x10), lowest faces 1 m above the
/// ground; friction 0.5, restitution 0, dt = 1/240 s, 5 s. Reports the
/// peak memory.
pub fn rigid_pile(args: &BenchArgs) -> Result<JsonLine, String> {
    let count = args.boxes.unwrap_or(1000) as usize;
    let side = (1..).find(|s: &usize| s.pow(3) >= count).unwrap_or(1);
    let half = 0.5 * (side as f64 - 1.0);
    let material = ContactMaterial::new(0.0, 0.5).map_err(|e| e.to_string())?;
    let mut model = Model::<3>::new(Vector3::new(0.0, 0.0, -9.81));
    ground(&mut model, material)?;
    for i in 0..side {
        for j in 0..side {
            for k in (0..side).take_while(|k| (k * side + j) * side + i < count) {
                let at = Vector3::new(
                    0.6 * (i as f64 - half),
                    0.6 * (j as f64 - half),
                    1.0 + 0.25 + 0.6 * k as f64,
                );
                cube(
                    &mut model,
                    &format!("cube{i}_{j}_{k}"),
                    0.5,
                    1.0,
                    at,
                    material,
                )?;
            }
        }
    }
    let state = model.initial_state();
    let run = simulate(
        &model,
        state,
        1.0 / 240.0,
        args.duration.unwrap_or(5.0),
        |_| {},
    )?;
    Ok(report("rigid-pile", &run, count)
        .integer("peak_rss_bytes", peak_rss_bytes().map_or(-1, |b| b as i64)))
}

/// 210 unit cubes of 1 kg in the x-z plane, base row of 20, each row
/// resting exactly on the one below and offset by half a box; friction
/// 0.6, dt = 1/60 s, 20 s.
pub fn pyramid(args: &BenchArgs) -> Result<JsonLine, String> {
    let material = ContactMaterial::new(0.0, 0.6).map_err(|e| e.to_string())?;
    let mut model = Model::<3>::new(Vector3::new(0.0, 0.0, -9.81));
    ground(&mut model, material)?;
    let mut count = 0;
    for row in 0..20 {
        let n = 20 - row;
        for k in 0..n {
            let x = k as f64 - 0.5 * (n - 1) as f64;
            let at = Vector3::new(x, 0.0, 0.5 + row as f64);
            cube(&mut model, &format!("box{row}_{k}"), 1.0, 1.0, at, material)?;
            count += 1;
        }
    }
    let state = model.initial_state();
    let run = simulate(
        &model,
        state,
        1.0 / 60.0,
        args.duration.unwrap_or(20.0),
        |_| {},
    )?;
    Ok(report("pyramid", &run, count))
}

/// A sphere of radius 0.1 dropped from 1 m (lowest point) with restitution
/// 0.5 at dt = 1/240 s: the first three apex heights (expected 0.25,
/// 0.0625, 0.015625 m).
pub fn ball_bounce(args: &BenchArgs) -> Result<JsonLine, String> {
    let material = ContactMaterial::new(0.5, 0.0).map_err(|e| e.to_string())?;
    let mut model = Model::<3>::new(Vector3::new(0.0, 0.0, -9.81));
    ground(&mut model, material)?;
    let radius = 0.1;
    model
        .add_dynamic_shape(
            "ball",
            Shape::Ball { radius },
            1000.0,
            material,
            RigidBodyState::at_rest(
                Vector3::new(0.0, 0.0, 1.0 + radius),
                Dim::<3>::identity_orientation(),
            ),
        )
        .map_err(|e| e.to_string())?;
    let state = model.initial_state();
    let mut apexes = Vec::new();
    let (mut previous, mut highest) = (0.0f64, f64::NEG_INFINITY);
    let run = simulate(
        &model,
        state,
        1.0 / 240.0,
        args.duration.unwrap_or(2.5),
        |s| {
            let (z, v) = (s.rigid[1].position.z - radius, s.rigid[1].velocity.z);
            if v > 0.0 && previous <= 0.0 {
                highest = f64::NEG_INFINITY;
            }
            highest = highest.max(z);
            if previous > 0.0 && v <= 0.0 {
                apexes.push(highest);
            }
            previous = v;
        },
    )?;
    let mut line = report("ball-bounce", &run, 1);
    for (k, h) in apexes.iter().take(3).enumerate() {
        line = line.number(&format!("apex{}", k + 1), *h);
    }
    Ok(line)
}

/// Newton's cradle: five touching spheres of radius 0.1, restitution 1, no
/// friction or gravity; the first hits the other four at 1 m/s. Reports
/// the final velocities (the ideal: 0, 0, 0, 0, 1).
pub fn cradle(args: &BenchArgs) -> Result<JsonLine, String> {
    let material = ContactMaterial::new(1.0, 0.0).map_err(|e| e.to_string())?;
    let mut model = Model::<3>::new(Vector3::zeros());
    for k in 0..5 {
        let mut initial = RigidBodyState::at_rest(
            Vector3::new(0.2 * k as f64, 0.0, 0.0),
            Dim::<3>::identity_orientation(),
        );
        if k == 0 {
            initial.velocity = Vector3::new(1.0, 0.0, 0.0);
        }
        model
            .add_dynamic_shape(
                &format!("ball{k}"),
                Shape::Ball { radius: 0.1 },
                1000.0,
                material,
                initial,
            )
            .map_err(|e| e.to_string())?;
    }
    let state = model.initial_state();
    let run = simulate(
        &model,
        state,
        1.0 / 240.0,
        args.duration.unwrap_or(1.0),
        |_| {},
    )?;
    let mut line = report("cradle", &run, 5);
    for (k, s) in run.state.rigid.iter().enumerate() {
        line = line.number(&format!("v{k}"), s.velocity.x);
    }
    Ok(line)
}
