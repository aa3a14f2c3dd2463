//! Piola's `rigid-pile` and `pyramid` benchmarks in Rapier (f32, no
//! sleeping, its default 4 solver iterations): `piola-peer-rapier SCENE
//! [SECONDS]` prints one JSON line with the median ms per step, the
//! deepest penetration of any contact over the run and the largest
//! displacement of any box from its start.

use rapier3d::prelude::*;
use std::time::Instant;

struct Scene {
    world: PhysicsWorld,
    boxes: Vec<RigidBodyHandle>,
    seconds: f32,
}

/// A fixed ground, its top face z = 0: a slab far wider than the scene.
fn ground(world: &mut PhysicsWorld, friction: f32) {
    world.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -1.0)),
        ColliderBuilder::cuboid(200.0, 200.0, 1.0)
            .friction(friction)
            .restitution(0.0),
    );
}

fn cube(world: &mut PhysicsWorld, half: f32, at: Vector, friction: f32) -> RigidBodyHandle {
    world
        .insert(
            RigidBodyBuilder::dynamic().translation(at).can_sleep(false),
            ColliderBuilder::cuboid(half, half, half)
                .density(1.0)
                .friction(friction)
                .restitution(0.0),
        )
        .0
}

/// 1000 cubes of edge 0.5 m, density 1, a 10x10x10 grid at a 0.6 m pitch,
/// lowest faces 1 m above the ground; friction 0.5; dt = 1/240 s; 5 s.
fn rigid_pile() -> Scene {
    let mut world = PhysicsWorld::default();
    world.gravity = Vector::new(0.0, 0.0, -9.81);
    world.integration_parameters.dt = 1.0 / 240.0;
    ground(&mut world, 0.5);
    let mut boxes = Vec::new();
    for i in 0..10 {
        for j in 0..10 {
            for k in 0..10 {
                let at = Vector::new(
                    0.6 * (i as f32 - 4.5),
                    0.6 * (j as f32 - 4.5),
                    1.0 + 0.25 + 0.6 * k as f32,
                );
                boxes.push(cube(&mut world, 0.25, at, 0.5));
            }
        }
    }
    Scene {
        world,
        boxes,
        seconds: 5.0,
    }
}

/// 210 unit cubes of 1 kg in the x-z plane, a base row of 20, each row on
/// the one below, offset by half a box; friction 0.6; dt = 1/60 s; 20 s.
fn pyramid() -> Scene {
    let mut world = PhysicsWorld::default();
    world.gravity = Vector::new(0.0, 0.0, -9.81);
    world.integration_parameters.dt = 1.0 / 60.0;
    ground(&mut world, 0.6);
    let mut boxes = Vec::new();
    for row in 0..20 {
        let n = 20 - row;
        for k in 0..n {
            let x = k as f32 - 0.5 * (n - 1) as f32;
            let at = Vector::new(x, 0.0, 0.5 + row as f32);
            boxes.push(cube(&mut world, 0.5, at, 0.6));
        }
    }
    Scene {
        world,
        boxes,
        seconds: 20.0,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("rigid-pile");
    let mut scene = match name {
        "rigid-pile" => rigid_pile(),
        "pyramid" => pyramid(),
        other => {
            eprintln!("unknown scene {other}: rigid-pile or pyramid");
            std::process::exit(2);
        }
    };
    if let Some(seconds) = args.get(2).and_then(|s| s.parse().ok()) {
        scene.seconds = seconds;
    }
    let world = &mut scene.world;
    let steps = (scene.seconds / world.integration_parameters.dt).round() as usize;
    let starts: Vec<Vector> = scene
        .boxes
        .iter()
        .map(|&h| world.bodies[h].translation())
        .collect();
    let (mut times, mut penetration, mut drift) = (Vec::with_capacity(steps), 0.0f32, 0.0f32);
    for _ in 0..steps {
        let t = Instant::now();
        world.step();
        times.push(t.elapsed().as_secs_f64() * 1e3);
        for pair in world.narrow_phase.contact_pairs() {
            for manifold in pair.manifolds() {
                for point in &manifold.points {
                    penetration = penetration.max(-point.dist);
                }
            }
        }
        for (&h, x0) in scene.boxes.iter().zip(&starts) {
            drift = drift.max((world.bodies[h].translation() - *x0).length());
        }
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{{\"engine\":\"rapier3d 0.36.1\",\"scene\":\"{name}\",\"steps\":{steps},\"ms_per_step\":{},\"max_penetration\":{},\"max_drift\":{}}}",
        times[times.len() / 2],
        penetration,
        drift
    );
}
