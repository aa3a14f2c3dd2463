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
