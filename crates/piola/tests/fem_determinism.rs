//! The same scene gives bitwise the same result whatever the thread count.

use piola::integrator::{ExplicitIntegrator, ImplicitIntegrator, NewtonSettings};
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

fn run_implicit(threads: usize) -> State<3> {
    with_threads(threads, || {
        // 6,000 tets: three force blocks and several sum chunks.
        let model = beam(neo_hookean(), [20, 5, 10]).unwrap();
        let mut state = model.initial_state();
        let mut integrator = ImplicitIntegrator::new(&model, NewtonSettings::default()).unwrap();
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
    let one = run_implicit(1);
    assert_eq!(one, run_implicit(3));
}
