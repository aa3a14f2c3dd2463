//! `piola bench` refuses settings whose numbers would mean nothing.

mod common;

use common::piola_refused;

#[test]
fn an_explicit_beam_step_beyond_the_stable_step_is_refused() {
    let stderr = piola_refused(&["bench", "fem-beam", "--dt", "1"]);
    assert!(
        stderr.contains("--dt 1 exceeds the explicit stable step"),
        "{stderr}"
    );
}
