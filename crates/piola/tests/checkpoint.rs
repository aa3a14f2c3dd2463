//! Verified checkpoints: a checkpoint reads back exactly, and one that is
//! corrupt, from another scene, or holds a state no run can continue from
//! is refused with a message that says why.

use std::path::Path;

use piola::recorder::checkpoint::{self, Checkpoint};
use piola::scene::{Run, SceneFile};
use serde_json::Value;

fn scene_text() -> String {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/rigid-box-on-soft-block.json");
    std::fs::read_to_string(path).unwrap()
}

fn run_of(text: &str) -> Run<3> {
    let scene = SceneFile::parse(text, Path::new("rigid-box-on-soft-block.json")).unwrap();
    Run::new(scene.build::<3>().unwrap()).unwrap()
}

/// A run of the rigid box on the soft block after two steps, and its checkpoint.
fn saved() -> (Run<3>, Checkpoint<3>) {
    let mut run = run_of(&scene_text());
    let dt = run.max_step();
    run.step(dt).unwrap();
    run.step(dt).unwrap();
    let checkpoint = Checkpoint {
        frame: 0,
        steps: 2,
        state: run.state.clone(),
        contact: run.world().contact_carry(),
    };
    (run, checkpoint)
}

fn bytes(run: &Run<3>, checkpoint: &Checkpoint<3>) -> Vec<u8> {
    let mut out = Vec::new();
    checkpoint::write(&mut out, checkpoint, &run.model).unwrap();
    out
}

fn refused(run: &Run<3>, data: &[u8]) -> String {
    match checkpoint::read(&mut &data[..], &run.model) {
        Ok(_) => panic!("the checkpoint was accepted"),
        Err(e) => e,
    }
}

#[test]
fn a_checkpoint_reads_back_exactly() {
    let (run, saved) = saved();
    let back = checkpoint::read(&mut &bytes(&run, &saved)[..], &run.model).unwrap();
    assert!(back.state == saved.state);
    assert_eq!(back.contact, saved.contact);
    assert_eq!((back.frame, back.steps), (0, 2));
}

#[test]
fn a_flipped_byte_fails_the_checksum() {
    let (run, saved) = saved();
    let mut data = bytes(&run, &saved);
    // Inside the first body's positions (after the 104-byte header).
    data[130] ^= 0x10;
    let error = refused(&run, &data);
    assert!(error.contains("corrupt"), "{error}");
}

#[test]
fn a_checkpoint_of_a_changed_scene_is_refused_naming_what_changed() {
    let (run, saved) = saved();
    let data = bytes(&run, &saved);
    let mut scene: Value = serde_json::from_str(&scene_text()).unwrap();
    scene["materials"]["stiff rubber"]["model"]["neo_hookean"]["youngs_modulus"] = 2e6.into();
    let changed = run_of(&scene.to_string());
    let error = refused(&changed, &data);
    assert!(
        error.contains("materials") && !error.contains("rigid"),
        "{error}"
    );
    scene["settings"]["integrator"]["implicit"]["soft_contact"]["dhat"] = 1e-4.into();
    let error = refused(&run_of(&scene.to_string()), &data);
    assert!(
        error.contains("materials") && error.contains("settings"),
        "{error}"
    );
}

#[test]
fn states_no_run_can_continue_from_are_refused() {
    let (run, saved) = saved();
    let bad = |change: &dyn Fn(&mut Checkpoint<3>), expect: &str| {
        let mut c = Checkpoint {
            frame: saved.frame,
            steps: saved.steps,
            state: saved.state.clone(),
            contact: saved.contact.clone(),
        };
        change(&mut c);
        let error = refused(&run, &bytes(&run, &c));
        assert!(error.contains(expect), "{expect}: {error}");
    };
    bad(&|c| c.state.time = f64::NAN, "time");
    bad(
        &|c| c.state.deformables[0].velocities[3].x = f64::INFINITY,
        "velocit",
    );
    bad(
        &|c| c.state.deformables[0].activations[0] = 2.0,
        "activation",
    );
    bad(
        &|c| {
            c.state.rigid[1].orientation = nalgebra::UnitQuaternion::new_unchecked(
                nalgebra::Quaternion::new(0.0, 0.0, 0.0, 0.0),
            )
        },
        "unit quaternion",
    );
}
