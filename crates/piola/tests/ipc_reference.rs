//! Piola's contact primitives against the IPC Toolkit (`ipctk`, an
//! independent implementation): squared distances with gradients and
//! Hessians, the barrier, the edge-edge mollifier and CCD times of impact,
//! on the random and near-degenerate pairs written by
//! `bench/ipctk_reference.py`. The file is named by PIOLA_IPCTK_REFERENCE;
//! CI generates it and sets PIOLA_REQUIRE_IPCTK=1, which makes a missing
//! file a failure instead of a skip.

use piola::ipc::barrier::{self, edge_edge_mollifier};
use piola::ipc::ccd::additive_ccd;
use piola::ipc::distance::{distance_squared, distance_squared_derivatives, PairKind};
use piola::ipc::DistanceForm;
use piola::ipc::Local;
use piola::Vector;
use serde_json::Value;

fn reference() -> Option<Value> {
    let Ok(path) = std::env::var("PIOLA_IPCTK_REFERENCE") else {
        assert!(
            std::env::var("PIOLA_REQUIRE_IPCTK").is_err(),
            "PIOLA_REQUIRE_IPCTK is set but PIOLA_IPCTK_REFERENCE is not"
        );
        eprintln!("PIOLA_IPCTK_REFERENCE not set: skipping the ipctk comparison");
        return None;
    };
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    Some(serde_json::from_str(&text).unwrap())
}

fn floats(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(floats).collect(),
        other => vec![other.as_f64().unwrap()],
    }
}

fn points<const D: usize>(v: &Value) -> [Vector<D>; 4] {
    let mut x = [Vector::<D>::zeros(); 4];
    for (i, p) in v.as_array().unwrap().iter().enumerate() {
        x[i] = Vector::<D>::from_column_slice(&floats(p));
    }
    x
}

/// Flattened gradient and Hessian over the first `n` points.
fn flat<const D: usize>(f: &Local<D, 4>, n: usize) -> (Vec<f64>, Vec<f64>) {
    let gradient = (0..n * D).map(|r| f.gradient[r / D][r % D]).collect();
    let hessian = (0..n * D)
        .flat_map(|r| (0..n * D).map(move |c| f.hessian[r / D][c / D][(r % D, c % D)]))
        .collect();
    (gradient, hessian)
}

/// Largest difference beyond rounding, over the largest reference entry:
/// `max |a - b|` less the absolute allowance `ROUNDING`, relative to
/// `max |b|` (zero when every difference is within rounding).
fn relative(ours: &[f64], theirs: &[f64]) -> f64 {
    relative_beyond(ours, theirs, ROUNDING)
}

/// [`relative`] with the absolute allowance `rounding`.
fn relative_beyond(ours: &[f64], theirs: &[f64], rounding: f64) -> f64 {
    assert_eq!(ours.len(), theirs.len());
    let scale = theirs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = ours
        .iter()
        .zip(theirs)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    (diff - rounding).max(0.0) / (scale + 1e-300)
}

// Values, gradients and Hessians agree to 1e-9 of their scale, as the
// issue asks, beyond an absolute allowance for rounding: a squared
// distance, its gradient 2 (p - q) and the Hessian entries are formed from
// coordinates of size ~1 and carry an absolute rounding of ~1e-16 each,
// which for pairs 1e-8 apart (squared distance 1e-16, gradient 1e-8) is
// most of the value. 1e-14 is that rounding with a margin of 100 for the
// operations of a closed form.
const RELATIVE: f64 = 1e-9;
const ROUNDING: f64 = 1e-14;

/// ipctk's distance type as a Piola distance form over the same points.
fn ipctk_form(kind: &str, name: &str) -> DistanceForm {
    use DistanceForm::*;
    match (kind, name) {
        ("point_face", "P_T0") | ("point_edge_2d", "P_E0") => PointPoint([(0, 1)]),
        ("point_face", "P_T1") | ("point_edge_2d", "P_E1") => PointPoint([(0, 2)]),
        ("point_face", "P_T2") => PointPoint([(0, 3)]),
        ("point_face", "P_E0") | ("point_edge_2d", "P_E") => PointLine([(0, 1), (2, 1)]),
        ("point_face", "P_E1") => PointLine([(0, 2), (3, 2)]),
        ("point_face", "P_E2") => PointLine([(0, 3), (1, 3)]),
        ("point_face", "P_T") => Plane([(2, 1), (3, 1), (0, 1)]),
        ("edge_edge", "EA0_EB0") => PointPoint([(0, 2)]),
        ("edge_edge", "EA0_EB1") => PointPoint([(0, 3)]),
        ("edge_edge", "EA1_EB0") => PointPoint([(1, 2)]),
        ("edge_edge", "EA1_EB1") => PointPoint([(1, 3)]),
        ("edge_edge", "EA_EB0") => PointLine([(2, 0), (1, 0)]),
        ("edge_edge", "EA_EB1") => PointLine([(3, 0), (1, 0)]),
        ("edge_edge", "EA0_EB") => PointLine([(0, 2), (3, 2)]),
        ("edge_edge", "EA1_EB") => PointLine([(1, 2), (3, 2)]),
        ("edge_edge", "EA_EB") => Plane([(1, 0), (3, 2), (2, 0)]),
        other => panic!("unknown ipctk distance type {other:?}"),
    }
}

/// Whether two squared distances are equal to rounding (see RELATIVE).
fn same_value(a: f64, b: f64) -> bool {
    (a - b).abs() <= RELATIVE * b.abs() + ROUNDING
}

/// Where Piola and ipctk pick different closed forms for a pair.
#[derive(Default)]
struct Disagreements {
    /// Same distance: the pair lies on the boundary between two forms'
    /// regions, where the distance is C1 and its Hessian jumps; either is right.
    boundary: usize,
    /// Nearly parallel edges (|u x v|^2 < 1e-6 |u|^2 |v|^2) for which
    /// Piola's form gives the smaller distance. Every form's value is the
    /// distance of two points of the primitives, so the smaller is nearer
    /// the true one: ipctk's closest-point parameters, ill-conditioned
    /// there, picked the wrong end point.
    ill_conditioned: usize,
}

/// Piola's derivatives of ipctk's form at `x` (so that the closed forms
/// are compared), after checking Piola's own choice of form against it.
fn derivatives<const D: usize>(
    pair: PairKind,
    x: &[Vector<D>; 4],
    theirs: DistanceForm,
    seen: &mut Disagreements,
) -> Local<D, 4>
where
    piola::Dim<D>: piola::geometry::SurfaceSpatial<D>,
{
    let ours = pair.form(x);
    if ours != theirs {
        let (vo, vt) = (distance_squared(&ours, x), distance_squared(&theirs, x));
        if same_value(vo, vt) {
            seen.boundary += 1;
        } else {
            let (u, v) = (x[1] - x[0], x[3] - x[2]);
            let sin2 = 1.0 - u.dot(&v).powi(2) / (u.norm_squared() * v.norm_squared());
            assert!(
                pair == PairKind::EdgeEdge && sin2 < 1e-6 && vo < vt,
                "{pair:?} at {x:?}: Piola's form {ours:?} gives {vo}, ipctk's {theirs:?} {vt}"
            );
            seen.ill_conditioned += 1;
        }
    }
    distance_squared_derivatives(&theirs, x)
}

#[test]
fn distances_barrier_and_mollifier_match_ipctk() {
    let Some(reference) = reference() else { return };
    let (mut worst, mut seen) = ([0.0f64; 3], Disagreements::default());
    for case in reference["distances"].as_array().unwrap() {
        let kind = case["kind"].as_str().unwrap();
        let value = case["value"].as_f64().unwrap();
        let theirs = ipctk_form(kind, case["type"].as_str().unwrap());
        let (f_value, (g, h)) = match kind {
            "point_edge_2d" => {
                let x = points::<2>(&case["x"]);
                let f = derivatives(PairKind::PointFace, &x, theirs, &mut seen);
                (f.value, flat(&f, 3))
            }
            _ => {
                let pair = if kind == "edge_edge" {
                    PairKind::EdgeEdge
                } else {
                    PairKind::PointFace
                };
                let x = points::<3>(&case["x"]);
                let f = derivatives(pair, &x, theirs, &mut seen);
                (f.value, flat(&f, 4))
            }
        };
        let value_error = (f_value - value).abs();
        assert!(
            same_value(f_value, value),
            "{kind} {}: value {f_value} vs {value}",
            case["x"]
        );
        let eg = relative(&g, &floats(&case["gradient"]));
        let eh = relative(&h, &floats(&case["hessian"]));
        assert!(
            eg <= RELATIVE,
            "{kind} {}: gradient off by {eg:.2e}",
            case["x"]
        );
        assert!(
            eh <= RELATIVE,
            "{kind} {}: Hessian off by {eh:.2e}",
            case["x"]
        );
        worst[0] = worst[0].max((value_error - ROUNDING).max(0.0) / value.abs().max(1e-300));
        worst[1] = worst[1].max(eg);
        worst[2] = worst[2].max(eh);
    }
    eprintln!(
        "distances: worst relative value / gradient / Hessian {:.2e} / {:.2e} / {:.2e}; \
         forms differ on {} pairs at a region boundary and {} ill-conditioned parallel pairs",
        worst[0], worst[1], worst[2], seen.boundary, seen.ill_conditioned
    );
    // Only the deliberately nearly-parallel families (a quarter of the edge pairs) may disagree.
    assert!(
        seen.ill_conditioned < 250,
        "{} ill-conditioned pairs",
        seen.ill_conditioned
    );
    for case in reference["barriers"].as_array().unwrap() {
        let (d, dhat) = (case["d"].as_f64().unwrap(), case["dhat"].as_f64().unwrap());
        for (ours, key) in [
            (barrier::barrier(d, dhat), "value"),
            (barrier::barrier_first_derivative(d, dhat), "first"),
            (barrier::barrier_second_derivative(d, dhat), "second"),
        ] {
            let theirs = case[key].as_f64().unwrap();
            assert!(
                (ours - theirs).abs() <= RELATIVE * theirs.abs(),
                "barrier {key} at d = {d}, dhat = {dhat}: {ours} vs {theirs}"
            );
        }
    }
    for case in reference["mollifiers"].as_array().unwrap() {
        let x = points::<3>(&case["x"]);
        let eps_x = case["eps_x"].as_f64().unwrap();
        let m = edge_edge_mollifier(&x, eps_x);
        let (g, h) = flat(&m, 4);
        // grad m = m'(e) grad e: the rounding of grad |u x v|^2 (a
        // difference of terms of size ~1 when the edges are parallel) is
        // amplified by m' <= 2 / eps_x.
        let rounding = ROUNDING * 2.0 / eps_x;
        let theirs = case["value"].as_f64().unwrap();
        assert!(
            same_value(m.value, theirs),
            "mollifier at {}: {} vs {theirs}",
            case["x"],
            m.value
        );
        let (eg, eh) = (
            relative_beyond(&g, &floats(&case["gradient"]), rounding),
            relative_beyond(&h, &floats(&case["hessian"]), rounding),
        );
        assert!(
            eg <= RELATIVE && eh <= RELATIVE,
            "mollifier at {}: gradient off by {eg:.2e}, Hessian by {eh:.2e}; ours {g:?} theirs {}",
            case["x"],
            case["gradient"]
        );
    }
}

#[test]
fn ccd_matches_ipctk() {
    let Some(reference) = reference() else { return };
    let (mut hits, mut worst) = (0, 0.0f64);
    for case in reference["ccd"].as_array().unwrap() {
        let kind = if case["kind"] == "edge_edge" {
            PairKind::EdgeEdge
        } else {
            PairKind::PointFace
        };
        let (x0, x1) = (points::<3>(&case["x0"]), points::<3>(&case["x1"]));
        let xi = case["min_distance"].as_f64().unwrap();
        let t = additive_ccd(kind, &x0, &x1, xi, 1.0);
        let ipctk_additive = case["additive_toi"].as_f64().unwrap();
        let tight = case["tight_toi"].as_f64().unwrap();
        // Tight Inclusion brackets the first impact to 1e-6: an additive
        // time past it would let the pair cross.
        if case["tight_hit"].as_bool().unwrap() {
            hits += 1;
            assert!(
                t <= tight + 1e-6,
                "{kind:?} {}: toi {t} past impact {tight}",
                case["x0"]
            );
        }
        // The same algorithm as ipctk's additive CCD with the same s = 0.9.
        worst = worst.max((t - ipctk_additive).abs());
        assert!(
            (t - ipctk_additive).abs() <= 1e-6,
            "{kind:?} {}: toi {t} vs ipctk additive {ipctk_additive}",
            case["x0"]
        );
    }
    eprintln!("ccd: {hits} impacts, worst difference from ipctk's additive CCD {worst:.2e}");
    assert!(hits > 50, "too few impacts to test: {hits}");
}
