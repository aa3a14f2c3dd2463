//! Probes (`probes.csv`) on the uniaxial patch test, whose exact solution
//! linear elements reproduce: sigma_xx = 1000 Pa everywhere, u = (1e-2 x,
//! -0.3e-2 y, -0.3e-2 z). Points, region reductions, and the errors of bad
//! probe settings naming the setting.

use std::collections::BTreeMap;
use std::path::Path;

use piola::recorder::Recorder;
use piola::scene::{Run, SceneFile};

fn patch_with(probes: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/patch-test.json");
    let text = std::fs::read_to_string(path).unwrap();
    let end = text.rfind('}').unwrap();
    format!("{}, \"probes\": [{probes}]\n}}", &text[..end].trim_end())
}

fn build_error(probes: &str) -> String {
    SceneFile::parse(&patch_with(probes), Path::new("probes.json"))
        .and_then(|s| s.build::<3>().map(|_| ()))
        .unwrap_err()
        .to_string()
}

#[test]
fn probes_read_the_patch_tests_exact_stress_and_displacement_each_frame() {
    let text = patch_with(
        r#"
        { "name": "stress at centre", "body": "cube", "field": "cauchy_stress", "at": [0.5, 0.5, 0.5] },
        { "name": "u inside", "body": "cube", "field": "displacement", "at": [0.3, 0.7, 0.2] },
        { "name": "mean stress", "body": "cube", "field": "cauchy_stress", "region": "all", "reduce": "mean" },
        { "name": "stress integral", "body": "cube", "field": "von_mises", "region": "all", "reduce": "integral" },
        { "name": "end face u max", "body": "cube", "field": "displacement",
          "region": { "half_space": { "point": [1, 0, 0], "normal": [1, 0, 0] } }, "reduce": "max" },
        { "name": "least J", "body": "cube", "field": "volume_ratio", "region": "all", "reduce": "min" },
        { "name": "nodal stress", "body": "cube", "field": "cauchy_stress_l2_projection", "at": [0.3, 0.7, 0.2] },
        { "name": "nodal von Mises", "body": "cube", "field": "von_mises_volume_average", "region": "all", "reduce": "min" },
        { "name": "nodal principal", "body": "cube", "field": "principal_stresses_l2_projection", "region": "all", "reduce": "max" }"#,
    );
    let mut run = Run::new(
        SceneFile::parse(&text, Path::new("probes.json"))
            .unwrap()
            .build::<3>()
            .unwrap(),
    )
    .unwrap();
    let dir = std::env::temp_dir().join(format!("piola-probes-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut recorder = Recorder::create(&dir, &run.model, false).unwrap();
    recorder
        .record(&run.model, &run.state, &run.measures())
        .unwrap();
    for _ in 0..4 {
        run.advance_frame().unwrap();
        recorder
            .record(&run.model, &run.state, &run.measures())
            .unwrap();
    }
    recorder.flush().unwrap();
    let csv = std::fs::read_to_string(dir.join("probes.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("time,probe,component,value"));
    // (time, probe, component) -> value
    let mut rows: BTreeMap<(String, String, String), f64> = BTreeMap::new();
    let mut count = 0;
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        rows.insert(
            (f[0].into(), f[1].into(), f[2].into()),
            f[3].parse().unwrap(),
        );
        count += 1;
    }
    // Per frame: 9 + 3 + 9 + 1 + 3 + 1 + 9 + 1 + 3 components, five frames.
    assert_eq!(count, 5 * 39);
    let at_end = |probe: &str, c: &str| rows[&("1".to_string(), probe.to_string(), c.to_string())];
    // The rounding of 1 m positions against 1e-2 m displacements: 1e-12
    // relative, as in static_solve.rs.
    let close = |a: f64, b: f64, scale: f64| (a - b).abs() < 1e-12 * scale;
    // Nodal values of a constant stress are that stress, by either method.
    for probe in ["stress at centre", "mean stress", "nodal stress"] {
        assert!(close(at_end(probe, "xx"), 1000.0, 1000.0), "{probe}");
        for c in ["yy", "zz", "xy", "yz", "zx"] {
            assert!(close(at_end(probe, c), 0.0, 1000.0), "{probe} {c}");
        }
    }
    assert!(close(at_end("nodal von Mises", "value"), 1000.0, 1000.0));
    assert!(close(at_end("nodal principal", "1"), 1000.0, 1000.0));
    assert!(close(at_end("nodal principal", "2"), 0.0, 1000.0));
    // Von Mises 1000 Pa over the unit cube's volume.
    assert!(close(at_end("stress integral", "value"), 1000.0, 1000.0));
    // Interpolation of the linear displacement field is exact.
    assert!(close(at_end("u inside", "x"), 1e-2 * 0.3, 1e-2));
    assert!(close(at_end("u inside", "y"), -0.3e-2 * 0.7, 1e-2));
    assert!(close(at_end("u inside", "z"), -0.3e-2 * 0.2, 1e-2));
    assert!(close(at_end("end face u max", "x"), 1e-2, 1e-2));
    // J = (1 + 1e-2)(1 - 0.3e-2)^2 in every element.
    let j = 1.01 * 0.997f64.powi(2);
    assert!(close(at_end("least J", "value"), j, 1.0));
    // The load ramps over four frames: a quarter of it at t = 0.25 s.
    let quarter = rows[&(
        "0.25".to_string(),
        "stress at centre".to_string(),
        "xx".to_string(),
    )];
    assert!(close(quarter, 250.0, 1000.0), "{quarter}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_probe_settings_are_refused_naming_the_setting() {
    let cases = [
        (
            r#"{ "name": "p", "body": "cube", "field": "displacement", "at": [2, 0.5, 0.5] }"#,
            "probes[0].at: the point [2.0, 0.5, 0.5] is not inside body 'cube' at rest",
        ),
        (
            r#"{ "name": "p", "body": "ball", "field": "displacement", "at": [0.5, 0.5, 0.5] }"#,
            "probes[0].body: no deformable body named 'ball'",
        ),
        (
            r#"{ "name": "p", "body": "cube", "field": "von_mises", "region": "all" }"#,
            "probes[0].reduce: a probe over a region needs `reduce`",
        ),
        (
            r#"{ "name": "p", "body": "cube", "field": "velocity", "region": "all", "reduce": "integral" }"#,
            "probes[0].reduce: an integral is of a cell field",
        ),
        (
            r#"{ "name": "p", "body": "cube", "field": "von_mises", "at": [0.5, 0.5, 0.5], "region": "all", "reduce": "mean" }"#,
            "not both",
        ),
        (
            r#"{ "name": "p", "body": "cube", "field": "stress", "at": [0.5, 0.5, 0.5] }"#,
            "probes[0].field: unknown field `stress`, expected one of `displacement`, `velocity`, `position`, `von_mises`, `volume_ratio`, `cauchy_stress`, `principal_stresses`,",
        ),
        (
            r#"{ "name": "p", "body": "cube", "field": "von_mises" }"#,
            "a probe needs `at` (a point) or `region` with `reduce`",
        ),
        (
            r#"{ "name": "p", "body": "cube", "field": "von_mises", "region": { "nodes": [0] }, "reduce": "max" }"#,
            "probes[0].region: the region holds no whole element of body 'cube'",
        ),
        (
            r#"{ "name": "p", "body": "cube", "field": "von_mises", "at": [0.5, 0.5] }"#,
            "probes[0].at: has 2 components",
        ),
        (
            r#"{ "name": "p", "body": "cube", "field": "von_mises", "at": [0.5, 0.5, 0.5] },
               { "name": "p", "body": "cube", "field": "volume_ratio", "at": [0.5, 0.5, 0.5] }"#,
            "probes[1].name: name 'p' is already used by probes[0]",
        ),
    ];
    for (probes, expected) in cases {
        let message = build_error(probes);
        assert!(message.contains(expected), "{probes}: {message}");
    }
}
