//! The example scenes of docs/verification.md against their published
//! values, through the scenes' own sets, loads and probes: NAFEMS LE10
//! (`scenes/le10-thick-plate.json`) and the cantilever with a tip load
//! (`scenes/cantilever-tip-load.json`).

use std::path::Path;

use piola::io::probe::probe_values;
use piola::scene::{Run, SceneFile};

fn scene(name: &str) -> (String, std::path::PathBuf) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name);
    (std::fs::read_to_string(&path).unwrap(), path)
}

/// Runs `text` (a scene at `path`) to its end and gives the run.
fn solved(text: &str, path: &Path) -> Run<3> {
    let file = SceneFile::parse(text, path).unwrap();
    let mut run = Run::new(file.build::<3>().unwrap()).unwrap();
    for _ in 0..run.schedule.frame_count() {
        run.advance_frame().unwrap();
    }
    run
}

/// The value of `component` (index into its components) of probe `name`.
fn probe(run: &Run<3>, name: &str, component: usize) -> f64 {
    let k = run
        .model
        .probes
        .iter()
        .position(|p| p.name == name)
        .unwrap();
    probe_values(&run.model, &run.state)[k][component]
}

#[test]
fn le10_sigma_yy_at_d_converges_toward_the_nafems_value() {
    // NAFEMS LE10: sigma_yy = -5.38 MPa at D = (2, 0, 0.3). Linear
    // tetrahedra on the N = 4, 8, 16 meshes (docs/verification.md has the
    // table): the L2-projected nodal stress at D approaches it with every
    // refinement; within 2.5% on the finest (measured 2.3%; 1.8% at N = 32,
    // which is too large for the test suite).
    let (text, path) = scene("le10-thick-plate.json");
    let published = -5.38e6;
    let mut errors = Vec::new();
    for n in [4, 8, 16] {
        let text = text.replace("le10-16.msh", &format!("le10-{n}.msh"));
        let run = solved(&text, &path);
        let sigma_yy = probe(&run, "D", 4);
        errors.push((sigma_yy - published).abs() / published.abs());
        // The vertical reactions carry the pressure on the top face at its
        // final shape: 1e6 Pa times its area, which the strains (about
        // sigma / E = 3e-5) change by less than 1e-4.
        let body = &run.model.deformables[0];
        let top = body.mesh.set("top").unwrap();
        let area: f64 = top
            .facets
            .chunks_exact(3)
            .map(|f| {
                let x = |k: usize| body.mesh.positions[f[k] as usize];
                0.5 * (x(1) - x(0)).cross(&(x(2) - x(0))).norm()
            })
            .sum();
        let reactions = run.world().reactions().unwrap()[0];
        let fz: f64 = reactions.iter().map(|r| r.force[2]).sum();
        assert!(
            (fz - 1e6 * area).abs() < 1e-4 * 1e6 * area,
            "N = {n}: {fz} against {}",
            1e6 * area
        );
    }
    for w in errors.windows(2) {
        assert!(w[1] < w[0], "{errors:?}");
    }
    assert!(errors[2] < 0.025, "{errors:?}");
}

#[test]
fn the_tip_loaded_cantilever_scene_deflects_as_the_engine_test_and_balances_its_load() {
    // 1 m x 0.1 m x 0.1 m, E = 1e7 Pa, nu = 0.3, 1 N down on the set "tip",
    // clamped on the set "clamp", 80 x 8 x 8 cells: Timoshenko's 4.0306e-3 m
    // is approached from above as fem_statics.rs measures (7.0% stiff at
    // this refinement, from linear tetrahedra locking in bending).
    let (text, path) = scene("cantilever-tip-load.json");
    let run = solved(&text, &path);
    let deflection = -probe(&run, "tip deflection", 1);
    let timoshenko = 4.0306e-3;
    let error = (timoshenko - deflection) / timoshenko;
    assert!((0.06..0.08).contains(&error), "{deflection} ({error})");
    // The clamp carries the 1 N and its moment 1 N m about the origin
    // (the Newton tolerance 1e-10 of the force scale).
    let r = run.world().reactions().unwrap()[0][0];
    assert!((r.force[1] - 1.0).abs() < 1e-9, "{r:?}");
    assert!((r.moment[2] - 1.0).abs() < 1e-9, "{r:?}");
    // Mid-span, top fibre: beam theory's M c / I = 0.5 * 0.05 / (1e-4 / 12)
    // = 3000 Pa, approached from below (4.7% at this refinement).
    let sigma_xx = probe(&run, "mid-span stress", 0);
    assert!((2800.0..3000.0).contains(&sigma_xx), "{sigma_xx}");
}
