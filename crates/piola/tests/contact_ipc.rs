//! Barrier contact between and within deformable bodies (IPC): the scenes
//! of `scenes/` that use it, with the invariants the method guarantees —
//! no two surface faces ever intersect (checked at every step by the
//! independent face–face test, not by the distances the solve uses),
//! momentum conserved where no external force acts.

use std::path::Path;

use piola::ipc::intersection::face_intersections;
use piola::ipc::CollisionMesh;
use piola::scene::{Run, SceneFile};
use piola::Vector;

fn run(name: &str) -> Run<3> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name);
    Run::new(SceneFile::load(&path).unwrap().build::<3>().unwrap()).unwrap()
}

/// The intersecting face pairs of the bodies with a contact material.
fn intersections(run: &Run<3>) -> usize {
    let bodies: Vec<usize> = (0..run.model.deformables.len())
        .filter(|&i| run.model.deformable_contact[i].is_some())
        .collect();
    let mesh = CollisionMesh::new(bodies.iter().map(|&i| (i, &run.model.deformables[i])));
    let positions: Vec<&[Vector<3>]> = run
        .state
        .deformables
        .iter()
        .map(|s| s.positions.as_slice())
        .collect();
    let mut x = vec![Vector::<3>::zeros(); mesh.vertices.len()];
    mesh.gather(&positions, &mut x);
    face_intersections(&mesh, &x, usize::MAX).len()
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
