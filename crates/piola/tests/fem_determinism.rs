//! The same scene gives bitwise the same result whatever the thread count.

use piola::integrator::{ExplicitIntegrator, ImplicitIntegrator, LinearSolver, NewtonSettings};
use piola::material::{Lame, MaterialModel, NeoHookean};
use piola::scenarios::beam;
use piola::world::State;

/// Runs `f` on a pool of exactly `threads` worker threads.
fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

fn neo_hookean() -> MaterialModel {
    MaterialModel::NeoHookean(NeoHookean::new(Lame::from_young_poisson(1e5, 0.3).unwrap()))
}

fn run_explicit(threads: usize) -> State<3> {
    with_threads(threads, || {
        // 6,000 tets: three force blocks, so several threads share the work.
        let model = beam(neo_hookean(), [20, 5, 10]).unwrap();
        let mut state = model.initial_state();
        let mut integrator = ExplicitIntegrator::new(&model);
        for _ in 0..200 {
            integrator.step(&model, &mut state, 2e-5).unwrap();
        }
        state
    })
}

fn run_implicit(threads: usize, linear_solver: LinearSolver) -> State<3> {
    with_threads(threads, || {
        // 6,000 tets: three force blocks and several sum chunks.
        let model = beam(neo_hookean(), [20, 5, 10]).unwrap();
        let mut state = model.initial_state();
        let settings = NewtonSettings {
            linear_solver,
            ..NewtonSettings::default()
        };
        let mut integrator = ImplicitIntegrator::new(&model, settings).unwrap();
        for _ in 0..3 {
            integrator.step(&model, &mut state, 1.0 / 60.0).unwrap();
        }
        state
    })
}

#[test]
fn explicit_steps_are_bitwise_identical_for_1_2_and_4_threads() {
    let one = run_explicit(1);
    assert!(
        one.deformables[0].positions.iter().any(|x| x.y < -1e-6),
        "the beam must have moved"
    );
    assert_eq!(one, run_explicit(2));
    assert_eq!(one, run_explicit(4));
}

#[test]
fn implicit_steps_are_bitwise_identical_for_1_and_3_threads() {
    let one = run_implicit(1, LinearSolver::Direct);
    assert_eq!(one, run_implicit(3, LinearSolver::Direct));
}

#[test]
fn multigrid_implicit_steps_are_bitwise_identical_for_1_and_3_threads() {
    // The multigrid setup and CG: products over fixed chunks of rows, dot
    // products over fixed chunks added in order.
    let one = run_implicit(1, LinearSolver::Iterative);
    assert_eq!(one, run_implicit(3, LinearSolver::Iterative));
}

#[test]
fn barrier_contact_steps_are_bitwise_identical_for_1_and_3_threads() {
    // The four soft cubes of `scenes/soft-cube-stack.json` pressing on each
    // other and the ground: barrier pairs, their gradients and Hessians
    // evaluated in parallel, the matrix pattern grown within the steps.
    let run = |threads: usize| {
        with_threads(threads, || {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../scenes/soft-cube-stack.json");
            let built = piola::scene::SceneFile::load(&path)
                .unwrap()
                .build::<3>()
                .unwrap();
            let mut run = piola::scene::Run::new(built).unwrap();
            let dt = run.max_step();
            let mut pairs = 0;
            for _ in 0..4 {
                run.step(dt).unwrap();
                pairs += run
                    .world()
                    .newton_reports()
                    .iter()
                    .map(|r| r.contact_pairs)
                    .sum::<usize>();
            }
            (run.state, pairs)
        })
    };
    let (one, pairs) = run(1);
    assert!(pairs > 0, "the cubes touch");
    assert!(one == run(3).0);
}

/// Every file a recorder writes for two frames of `run`'s model (the
/// initial state, then a deformed one), recorded on `threads` threads.
fn recorded_files(threads: usize, tag: &str) -> Vec<(String, Vec<u8>)> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes/rigid-box-on-soft-block.json");
    let mut scene: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    // 10,368 tets: three chunks of element outputs.
    scene["bodies"][0]["mesh"]["box"]["cells"] = serde_json::json!([12, 12, 12]);
    scene["outputs"] = serde_json::json!({
        "cell_fields": ["cauchy_stress", "principal_stresses", "second_piola_stress",
                        "green_strain", "small_strain", "deformation_gradient"],
        "point_fields": ["von_mises_l2_projection", "cauchy_stress_volume_average"]
    });
    let file = piola::scene::SceneFile::parse(&scene.to_string(), &path).unwrap();
    let run = piola::scene::Run::new(file.build::<3>().unwrap()).unwrap();
    let dir = std::env::temp_dir().join(format!("piola-frames-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    with_threads(threads, || {
        let mut recorder = piola::recorder::Recorder::create(&dir, &run.model, false).unwrap();
        let mut state = run.state.clone();
        recorder
            .record(&run.model, &state, &run.measures())
            .unwrap();
        state.time = 0.05;
        let body = &mut state.deformables[0];
        for (k, (x, v)) in body
            .positions
            .iter_mut()
            .zip(&mut body.velocities)
            .enumerate()
        {
            let s = (k as f64 * 0.37).sin();
            *x *= 1.0 + 0.01 * s;
            v[1] = s;
        }
        recorder
            .record(&run.model, &state, &run.measures())
            .unwrap();
        recorder.finish().unwrap();
    });
    let mut files: Vec<(String, Vec<u8>)> = ["", "frames"]
        .iter()
        .flat_map(|sub| std::fs::read_dir(dir.join(sub)).unwrap())
        .map(|entry| entry.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| {
            let name = p.strip_prefix(&dir).unwrap().display().to_string();
            (name, std::fs::read(&p).unwrap())
        })
        .collect();
    files.sort();
    std::fs::remove_dir_all(&dir).unwrap();
    files
}

#[test]
fn recorded_frames_are_bitwise_identical_for_1_and_3_threads() {
    let one = recorded_files(1, "one");
    let names: Vec<&str> = one.iter().map(|(n, _)| n.as_str()).collect();
    assert!(
        names.contains(&"frames/00001.vtu") && names.contains(&"frames.bin"),
        "{names:?}"
    );
    assert_eq!(one, recorded_files(3, "three"));
}
