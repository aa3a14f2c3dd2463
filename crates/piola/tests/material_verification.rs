//! Verification of the constitutive models: derivatives against finite
//! differences, rest state, frame indifference, the small-strain limit, the
//! definiteness fix, and model-specific checks. Every model runs in 2D and 3D.

use nalgebra::{DMatrix, SMatrix};
use piola::deformable::{group_rest_lanes, RestGroup};
use piola::dim::{Dim, EigenFilter, Matrix, Spatial, Tangent, Vector};
use piola::linalg::lanes::{MatrixLanes, LANES};
use piola::material::{
    tangent_from_differential, Corotated, Lame, LinearAnisotropic, LinearIsotropic, Material,
    MaterialModel, MaterialPoint, MaterialVisitor, Muscle, NeoHookean, PlaneMode,
    StVenantKirchhoff, StableNeoHookean, Voigt,
};
use piola::PiolaError;

/// xorshift64*: a tiny seeded generator, so the samples are reproducible.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Self(seed.max(1))
    }
    /// Uniform in [-1, 1).
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        2.0 * (bits as f64 / (1u64 << 53) as f64) - 1.0
    }
    fn matrix<const D: usize>(&mut self) -> Matrix<D> {
        Matrix::<D>::from_fn(|_, _| self.uniform())
    }
    /// A random proper rotation (Gram–Schmidt of a random matrix).
    fn rotation<const D: usize>(&mut self) -> Matrix<D>
    where
        Dim<D>: Spatial<D>,
    {
        loop {
            let mut q = self.matrix::<D>();
            let mut ok = true;
            for k in 0..D {
                let mut c: Vector<D> = q.column(k).into_owned();
                for l in 0..k {
                    let prev: Vector<D> = q.column(l).into_owned();
                    c -= prev * prev.dot(&c);
                }
                ok &= c.norm() > 0.1;
                q.set_column(k, &c.normalize());
            }
            if ok {
                if Dim::<D>::determinant(&q) < 0.0 {
                    q.column_mut(0).neg_mut();
                }
                return q;
            }
        }
    }
    /// `Q1 diag(s) Q2^T` with random rotations.
    fn with_singular_values<const D: usize>(&mut self, s: Vector<D>) -> Matrix<D>
    where
        Dim<D>: Spatial<D>,
    {
        self.rotation::<D>() * Matrix::<D>::from_diagonal(&s) * self.rotation::<D>().transpose()
    }
}

/// Young's modulus and Poisson's ratio of the test materials.
const YOUNG: f64 = 10.0;
const POISSON: f64 = 0.3;

fn lame() -> Lame {
    Lame::from_young_poisson(YOUNG, POISSON).unwrap()
}

/// Lamé constants of a D-dimensional model (plane strain or stress in 2D).
fn lame_for<const D: usize>(mode: PlaneMode) -> Lame {
    if D == 2 {
        lame().for_plane(mode)
    } else {
        lame()
    }
}

/// A symmetric positive definite stiffness with all 21 couplings nonzero.
fn anisotropic_voigt() -> Voigt {
    let mut rng = Rng::new(77);
    let b = SMatrix::<f64, 6, 6>::from_fn(|_, _| rng.uniform());
    LinearAnisotropic::isotropic_voigt(lame()) + 0.5 * b * b.transpose()
}

fn muscle() -> Muscle {
    Muscle::new(lame(), 0.3, 5.0).unwrap()
}

/// The nonlinear models once more, nearly incompressible (nu = 0.45, so
/// lambda = 9 mu), where the volumetric terms dominate.
fn nearly_incompressible_models() -> Vec<(&'static str, MaterialModel)> {
    let l = Lame::from_young_poisson(YOUNG, 0.45).unwrap();
    vec![
        ("nearly incompressible corotated", Corotated::new(l).into()),
        (
            "nearly incompressible neo-Hookean",
            NeoHookean::new(l).into(),
        ),
        (
            "nearly incompressible stable neo-Hookean",
            StableNeoHookean::new(l).unwrap().into(),
        ),
        (
            "nearly incompressible muscle",
            Muscle::new(l, 0.3, 5.0).unwrap().into(),
        ),
    ]
}

/// Every model, named, with D-dimensional parameters.
fn models<const D: usize>(mode: PlaneMode) -> Vec<(&'static str, MaterialModel)> {
    let l = lame_for::<D>(mode);
    vec![
        ("linear isotropic", LinearIsotropic::new(l).into()),
        (
            "linear anisotropic",
            LinearAnisotropic::new(anisotropic_voigt(), mode)
                .unwrap()
                .into(),
        ),
        ("St. Venant-Kirchhoff", StVenantKirchhoff::new(l).into()),
        ("corotated", Corotated::new(l).into()),
        ("neo-Hookean", NeoHookean::new(l).into()),
        (
            "stable neo-Hookean",
            StableNeoHookean::new(l).unwrap().into(),
        ),
        ("muscle", muscle().into()),
    ]
}

/// The isotropic, rotation-invariant (nonlinear) models.
fn isotropic_nonlinear<const D: usize>(l: Lame) -> Vec<(&'static str, MaterialModel)> {
    vec![
        ("St. Venant-Kirchhoff", StVenantKirchhoff::new(l).into()),
        ("corotated", Corotated::new(l).into()),
        ("neo-Hookean", NeoHookean::new(l).into()),
        (
            "stable neo-Hookean",
            StableNeoHookean::new(l).unwrap().into(),
        ),
    ]
}

/// A material point with a random unit fiber and partial activation.
fn point<const D: usize>(rng: &mut Rng) -> MaterialPoint<D> {
    MaterialPoint {
        fiber: Vector::<D>::from_fn(|_, _| rng.uniform()).normalize(),
        activation: 0.6,
    }
}

/// Deformation gradients of the three kinds the derivative checks use:
/// general (det > 0), inverted (det < 0) and nearly collapsed (|det| ~ 1e-3).
fn samples<const D: usize>(rng: &mut Rng) -> Vec<(&'static str, Matrix<D>)>
where
    Dim<D>: Spatial<D>,
{
    let mut out = Vec::new();
    while out.len() < 4 {
        let f = Matrix::<D>::identity() + 0.4 * rng.matrix::<D>();
        if Dim::<D>::determinant(&f) > 0.2 {
            out.push(("general", f));
        }
    }
    for _ in 0..4 {
        let mut s = Vector::<D>::from_fn(|_, _| 1.0 + 0.4 * rng.uniform());
        s[D - 1] = -(0.5 + 0.3 * rng.uniform());
        out.push(("inverted", rng.with_singular_values(s)));
    }
    for sign in [1.0, -1.0] {
        let mut s = Vector::<D>::from_fn(|_, _| 1.0 + 0.3 * rng.uniform());
        s[D - 1] = sign * 1e-3;
        out.push(("near-collapsed", rng.with_singular_values(s)));
    }
    out
}

fn relative_error<const D: usize>(a: &Matrix<D>, b: &Matrix<D>) -> f64 {
    (a - b).norm() / b.norm().max(1e-300)
}

fn check_energy_gradient<const D: usize>(seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    let all = models::<D>(PlaneMode::PlaneStrain).into_iter();
    for (name, model) in all.chain(nearly_incompressible_models()) {
        let p = point::<D>(&mut rng);
        for (kind, f) in samples::<D>(&mut rng) {
            let h = 1e-6;
            let fd = Matrix::<D>::from_fn(|i, j| {
                let mut e = Matrix::<D>::zeros();
                e[(i, j)] = h;
                (model.energy_density(&(f + e), &p) - model.energy_density(&(f - e), &p))
                    / (2.0 * h)
            });
            let err = relative_error(&fd, &model.first_piola(&f, &p));
            // Central differences, h = 1e-6: O(h²) truncation plus O(eps psi / h)
            // rounding, both far below 1e-6 relative.
            assert!(
                err < 1e-6,
                "{D}D {name}, {kind} F: P vs d psi/dF relative error {err:.3e}"
            );
        }
    }
}

fn check_stress_differential<const D: usize>(seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    let all = models::<D>(PlaneMode::PlaneStrain).into_iter();
    for (name, model) in all.chain(nearly_incompressible_models()) {
        let p = point::<D>(&mut rng);
        for (kind, f) in samples::<D>(&mut rng) {
            let df = rng.matrix::<D>();
            let h = 1e-6;
            let fd = (model.first_piola(&(f + h * df), &p) - model.first_piola(&(f - h * df), &p))
                / (2.0 * h);
            let err = relative_error(&fd, &model.first_piola_differential(&f, &df, &p));
            // Same finite-difference error budget as for the gradient.
            assert!(
                err < 1e-6,
                "{D}D {name}, {kind} F: dP vs finite difference relative error {err:.3e}"
            );
        }
    }
}

/// The force loop's lane-wise stress equals the scalar stress bit for bit:
/// a group of well-shaped elements (the vectorised path of closed-form
/// models) and groups that mix in inverted and collapsed ones (their
/// per-lane fallback).
fn check_lanes_equal_scalar<const D: usize>(seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    let all = models::<D>(PlaneMode::PlaneStrain).into_iter();
    for (name, model) in all.chain(nearly_incompressible_models()) {
        let f: Vec<Matrix<D>> = samples::<D>(&mut rng).into_iter().map(|s| s.1).collect();
        for group in f.chunks(LANES) {
            let points: [MaterialPoint<D>; LANES] = std::array::from_fn(|_| point(&mut rng));
            let mut lanes = MatrixLanes::<D>::identity();
            for (l, f) in group.iter().enumerate() {
                lanes.set_lane(l, f);
            }
            let p = model.first_piola_lanes(&lanes, &points);
            for (l, point) in points.iter().enumerate() {
                let scalar = model.first_piola(&lanes.lane(l), point);
                assert!(
                    p.lane(l)
                        .iter()
                        .zip(&scalar)
                        .all(|(a, b)| a.to_bits() == b.to_bits()),
                    "{D}D {name}: lane {l} of the lane-wise stress differs from the scalar stress"
                );
            }
        }
    }
}

/// The force loop's node forces of a group (`Material::node_forces_lanes`;
/// for Neo-Hookean the metric form, with no F or P) equal `-V P(F) Dm^-T` of
/// each element, and each lane is bit for bit what its element gives in a
/// group of other elements (padding `Ds = I`), whichever branch they take.
fn check_node_forces_lanes<const D: usize>(seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    let simplex_factor = (1..=D).product::<usize>() as f64;
    let all = models::<D>(PlaneMode::PlaneStrain).into_iter();
    for (name, model) in all.chain(nearly_incompressible_models()) {
        let f: Vec<Matrix<D>> = samples::<D>(&mut rng).into_iter().map(|s| s.1).collect();
        let dm: Vec<Matrix<D>> = f
            .iter()
            .map(|_| loop {
                let m = Matrix::<D>::identity() + 0.4 * rng.matrix::<D>();
                if Dim::<D>::determinant(&m) > 0.2 {
                    break m;
                }
            })
            .collect();
        let dm_inv: Vec<Matrix<D>> = dm.iter().map(|m| m.try_inverse().unwrap()).collect();
        let volume: Vec<f64> = dm
            .iter()
            .map(|m| Dim::<D>::determinant(m) / simplex_factor)
            .collect();
        let (edges, metric) = group_rest_lanes(&dm_inv, &volume);
        let points: Vec<MaterialPoint<D>> = f.iter().map(|_| point(&mut rng)).collect();
        for (g, group) in f.chunks(LANES).enumerate() {
            let rest = RestGroup {
                edges: &edges[g],
                metric: &metric[g],
            };
            let (mut ds, mut lane_points) =
                (MatrixLanes::identity(), [MaterialPoint::default(); LANES]);
            for (l, f) in group.iter().enumerate() {
                ds.set_lane(l, &(f * dm[g * LANES + l]));
                lane_points[l] = points[g * LANES + l];
            }
            let forces = model.node_forces_lanes(&ds, rest, &lane_points);
            for l in 0..group.len() {
                let e = g * LANES + l;
                let expected = model.first_piola(&(ds.lane(l) * dm_inv[e]), &points[e])
                    * dm_inv[e].transpose()
                    * -volume[e];
                let err = relative_error(&forces.lane(l), &expected);
                // The two differ by the roundings of F (or J and Ds M) and
                // of two products, amplified by the conditioning of P at the
                // near-collapsed samples: 1e-10 leaves 1e5 ulps for that.
                assert!(
                    err < 1e-10,
                    "{D}D {name}, element {e}: relative error {err:.3e}"
                );
                let mut alone = MatrixLanes::identity();
                alone.set_lane(l, &ds.lane(l));
                let alone = model.node_forces_lanes(&alone, rest, &lane_points);
                assert!(
                    forces
                        .lane(l)
                        .iter()
                        .zip(&alone.lane(l))
                        .all(|(a, b)| a.to_bits() == b.to_bits()),
                    "{D}D {name}: lane {l} depends on the other lanes of its group"
                );
            }
        }
    }
}

#[test]
fn lane_node_forces_equal_the_stress_form_2d() {
    check_node_forces_lanes::<2>(13);
}

#[test]
fn lane_node_forces_equal_the_stress_form_3d() {
    check_node_forces_lanes::<3>(14);
}

#[test]
fn lane_wise_stress_equals_scalar_stress_2d() {
    check_lanes_equal_scalar::<2>(11);
}

#[test]
fn lane_wise_stress_equals_scalar_stress_3d() {
    check_lanes_equal_scalar::<3>(12);
}

#[test]
fn first_piola_is_the_energy_gradient_2d() {
    check_energy_gradient::<2>(1);
}

#[test]
fn first_piola_is_the_energy_gradient_3d() {
    check_energy_gradient::<3>(2);
}

#[test]
fn first_piola_differential_is_the_stress_derivative_2d() {
    check_stress_differential::<2>(3);
}

#[test]
fn first_piola_differential_is_the_stress_derivative_3d() {
    check_stress_differential::<3>(4);
}

fn check_rest_and_rotations<const D: usize>(seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    let rest = MaterialPoint::<D> {
        fiber: Vector::<D>::from_fn(|_, _| rng.uniform()).normalize(),
        activation: 0.0,
    };
    let identity = Matrix::<D>::identity();
    for (name, model) in models::<D>(PlaneMode::PlaneStrain) {
        let scale = model.wave_modulus();
        // Rounding of O(1) quantities times the modulus.
        assert!(
            model.first_piola(&identity, &rest).norm() < 1e-12 * scale,
            "{D}D {name}: P(I) != 0"
        );
        assert!(
            model.energy_density(&identity, &rest).abs() < 1e-12 * scale,
            "{D}D {name}: psi(I) != 0"
        );
        if name.starts_with("linear") {
            continue;
        }
        let active = point::<D>(&mut rng);
        for _ in 0..5 {
            let q = rng.rotation::<D>();
            // SVD and cofactor rounding on a rotation: ~1e-14 of the modulus.
            assert!(
                model.first_piola(&q, &rest).norm() < 1e-11 * scale,
                "{D}D {name}: P(Q) != 0"
            );
            assert!(
                model.energy_density(&q, &rest).abs() < 1e-11 * scale,
                "{D}D {name}: psi(Q) != 0"
            );
            for (kind, f) in samples::<D>(&mut rng) {
                let p_f = model.first_piola(&f, &active);
                let p_qf = model.first_piola(&(q * f), &active);
                let err = relative_error(&p_qf, &(q * p_f));
                // Frame indifference is exact; only rounding (incl. the SVD) remains.
                assert!(
                    err < 1e-10,
                    "{D}D {name}, {kind} F: P(QF) != Q P(F), relative error {err:.3e}"
                );
            }
        }
    }
}

#[test]
fn rest_state_is_stress_free_and_stress_is_frame_indifferent_2d() {
    check_rest_and_rotations::<2>(5);
}

#[test]
fn rest_state_is_stress_free_and_stress_is_frame_indifferent_3d() {
    check_rest_and_rotations::<3>(6);
}

/// Hooke's law written with (E, nu) as in the lecture notes, reduced to 2D
/// for plane stress by `sigma_zz = 0`: `sigma = E/(1 - nu²) ((1 - nu) eps + nu tr(eps) I)`.
fn hooke<const D: usize>(eps: &Matrix<D>, mode: PlaneMode) -> Matrix<D> {
    let (e, nu) = (YOUNG, POISSON);
    let identity = Matrix::<D>::identity();
    if D == 2 && mode == PlaneMode::PlaneStress {
        e / (1.0 - nu * nu) * ((1.0 - nu) * eps + identity * (nu * eps.trace()))
    } else {
        e / (1.0 + nu) * eps + identity * (nu * e / ((1.0 + nu) * (1.0 - 2.0 * nu)) * eps.trace())
    }
}

fn check_small_strain<const D: usize>(mode: PlaneMode, seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    let l = lame_for::<D>(mode);
    let mut isotropic = isotropic_nonlinear::<D>(l);
    isotropic.push(("linear isotropic", LinearIsotropic::new(l).into()));
    let p = MaterialPoint::<D>::default();
    for (name, model) in isotropic {
        for _ in 0..3 {
            let g = rng.matrix::<D>();
            let h = 1e-6;
            let linearised = model.first_piola(&(Matrix::<D>::identity() + h * g), &p) / h;
            let expected = hooke(&(0.5 * (g + g.transpose())), mode);
            let err = relative_error(&linearised, &expected);
            // The nonlinear terms are O(h) = 1e-6 relative, rounding O(eps/h) = 1e-10.
            assert!(
                err < 1e-5,
                "{D}D {mode:?} {name}: small-strain limit relative error {err:.3e}"
            );
        }
    }
}

#[test]
fn small_strain_limit_is_hooke_3d() {
    check_small_strain::<3>(PlaneMode::PlaneStrain, 7);
}

#[test]
fn small_strain_limit_is_hooke_plane_strain() {
    check_small_strain::<2>(PlaneMode::PlaneStrain, 8);
}

#[test]
fn small_strain_limit_is_hooke_plane_stress() {
    check_small_strain::<2>(PlaneMode::PlaneStress, 9);
}

fn flatten<const D: usize>(t: &Tangent<D>) -> DMatrix<f64> {
    let n = D * D;
    DMatrix::from_fn(n, n, |row, col| t[col / D][col % D][(row / D, row % D)])
}

/// Smallest eigenvalue of the symmetrised flattened tangent, and its norm.
fn smallest_eigenvalue<const D: usize>(t: &Tangent<D>) -> (f64, f64) {
    let m = flatten(t);
    let sym = 0.5 * (&m + m.transpose());
    (sym.clone().symmetric_eigenvalues().min(), sym.norm())
}

fn check_definite_is_psd<const D: usize>(seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    for (name, model) in models::<D>(PlaneMode::PlaneStrain) {
        let p = point::<D>(&mut rng);
        for (kind, f) in samples::<D>(&mut rng) {
            let clamped = model.stress_derivative_definite(&f, &p, EigenFilter::Clamp);
            let absolute = model.stress_derivative_definite(&f, &p, EigenFilter::Abs);
            let (min, norm) = smallest_eigenvalue(&clamped);
            // Clamped eigenvalues are exactly zero up to the rounding of the
            // eigen-solver and of rotating back: ~1e-15 of the norm.
            assert!(
                min >= -1e-9 * norm,
                "{D}D {name}, {kind} F: definite tangent has eigenvalue {min:.3e}"
            );
            // |l| >= max(l, 0) block by block: the absolute filter is the
            // clamped tangent plus a PSD part (rounding as above).
            let extra = flatten(&absolute) - flatten(&clamped);
            let sym = 0.5 * (&extra + extra.transpose());
            let min = sym.symmetric_eigenvalues().min();
            assert!(
                min >= -1e-9 * norm,
                "{D}D {name}, {kind} F: |l| filter below the clamp by {min:.3e}"
            );
        }
    }
}

#[test]
fn stress_derivative_definite_is_psd_2d() {
    check_definite_is_psd::<2>(10);
}

#[test]
fn stress_derivative_definite_is_psd_3d() {
    check_definite_is_psd::<3>(11);
}

/// `got` equals the `exact` tangent: the same tangent by two routes (the
/// diagonal space or an eigendecomposition round trip against D^2
/// differentials), rounding only: ~1e-14 relative, amplified near collapse
/// by 1/s_min = 1e3, so 1e-9.
fn assert_same_tangent<const D: usize>(label: &str, got: &Tangent<D>, exact: &Tangent<D>) {
    let norm = flatten(exact).norm();
    let diff = (flatten(got) - flatten(exact)).norm();
    assert!(
        diff < 1e-9 * norm,
        "{label}: tangent differs from the exact one by {diff:.3e} (norm {norm:.3e})"
    );
}

fn check_definite_equals_exact<const D: usize>(seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    let passive = MaterialPoint::<D> {
        fiber: Vector::<D>::from_fn(|_, _| rng.uniform()).normalize(),
        activation: 0.0,
    };
    // F = I and mild stretches with distinct singular values above 1, where
    // every model's exact tangent is positive semi-definite.
    let mut states = vec![Matrix::<D>::identity()];
    for _ in 0..3 {
        let s = Vector::<D>::from_fn(|i, _| 1.1 - 0.03 * i as f64 + 0.01 * rng.uniform());
        states.push(rng.with_singular_values(s));
    }
    for (name, model) in models::<D>(PlaneMode::PlaneStrain) {
        for f in &states {
            let exact = tangent_from_differential(&model, f, &passive);
            let (min, norm) = smallest_eigenvalue(&exact);
            assert!(
                min >= -1e-12 * norm,
                "{D}D {name}: test state has an indefinite exact tangent ({min:.3e})"
            );
            for filter in [EigenFilter::Clamp, EigenFilter::Abs] {
                let definite = model.stress_derivative_definite(f, &passive, filter);
                assert_same_tangent(&format!("{D}D {name} {filter:?}"), &definite, &exact);
            }
        }
    }
}

#[test]
fn stress_derivative_definite_equals_exact_where_psd_2d() {
    check_definite_equals_exact::<2>(12);
}

#[test]
fn stress_derivative_definite_equals_exact_where_psd_3d() {
    check_definite_equals_exact::<3>(13);
}

fn check_kept_equals_exact<const D: usize>(seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    for (name, model) in models::<D>(PlaneMode::PlaneStrain) {
        let p = point::<D>(&mut rng);
        for (kind, f) in samples::<D>(&mut rng) {
            let exact = tangent_from_differential(&model, &f, &p);
            let kept = model.stress_derivative_definite(&f, &p, EigenFilter::Keep);
            assert_same_tangent(&format!("{D}D {name}, {kind} F, Keep"), &kept, &exact);
        }
    }
}

#[test]
fn stress_derivative_kept_is_the_exact_tangent_2d() {
    check_kept_equals_exact::<2>(14);
}

#[test]
fn stress_derivative_kept_is_the_exact_tangent_3d() {
    check_kept_equals_exact::<3>(15);
}

fn check_isotropic_anisotropic<const D: usize>(mode: PlaneMode, seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    let aniso = LinearAnisotropic::new(LinearAnisotropic::isotropic_voigt(lame()), mode).unwrap();
    let iso = LinearIsotropic::new(lame_for::<D>(mode));
    let p = MaterialPoint::<D>::default();
    for _ in 0..5 {
        let f = Matrix::<D>::identity() + 0.3 * rng.matrix::<D>();
        let df = rng.matrix::<D>();
        let psi = (
            Material::<D>::energy_density(&aniso, &f, &p),
            Material::<D>::energy_density(&iso, &f, &p),
        );
        // Same formula evaluated in a different order (and, for plane stress, a
        // Schur complement vs the closed-form lambda*): rounding only.
        assert!(
            (psi.0 - psi.1).abs() < 1e-13 * psi.1.abs(),
            "{D}D {mode:?}: energy {psi:?}"
        );
        let err = relative_error(&aniso.first_piola(&f, &p), &iso.first_piola(&f, &p));
        assert!(
            err < 1e-13,
            "{D}D {mode:?}: stress relative error {err:.3e}"
        );
        let err = relative_error(
            &aniso.first_piola_differential(&f, &df, &p),
            &iso.first_piola_differential(&f, &df, &p),
        );
        assert!(
            err < 1e-13,
            "{D}D {mode:?}: differential relative error {err:.3e}"
        );
    }
}

#[test]
fn isotropic_voigt_stiffness_reproduces_linear_isotropic() {
    check_isotropic_anisotropic::<3>(PlaneMode::PlaneStrain, 14);
    check_isotropic_anisotropic::<2>(PlaneMode::PlaneStrain, 15);
    check_isotropic_anisotropic::<2>(PlaneMode::PlaneStress, 16);
}

fn invalid_message<T: std::fmt::Debug>(r: Result<T, PiolaError>) -> String {
    match r {
        Err(PiolaError::InvalidMaterial(msg)) => msg,
        other => panic!("expected InvalidMaterial, got {other:?}"),
    }
}

#[test]
fn anisotropic_constructor_rejects_non_symmetric_and_indefinite_stiffness() {
    let mut c = anisotropic_voigt();
    c[(0, 4)] += 1e-6 * c.amax();
    let msg = invalid_message(LinearAnisotropic::new(c, PlaneMode::PlaneStrain));
    assert!(
        msg.contains("not symmetric") && msg.contains("C[0][4]"),
        "{msg}"
    );

    let mut c = LinearAnisotropic::isotropic_voigt(lame());
    c[(3, 3)] = -1.0;
    let msg = invalid_message(LinearAnisotropic::new(c, PlaneMode::PlaneStrain));
    assert!(msg.contains("not positive definite"), "{msg}");

    // Positive diagonal but indefinite: |C_01| > sqrt(C_00 C_11).
    let mut c = LinearAnisotropic::isotropic_voigt(lame());
    c[(0, 1)] = 2.0 * c[(0, 0)];
    c[(1, 0)] = c[(0, 1)];
    let msg = invalid_message(LinearAnisotropic::new(c, PlaneMode::PlaneStress));
    assert!(msg.contains("not positive definite"), "{msg}");

    // Within the relative tolerance the matrix is accepted (and symmetrised).
    let mut c = anisotropic_voigt();
    c[(0, 4)] += 1e-13 * c.amax();
    assert!(LinearAnisotropic::new(c, PlaneMode::PlaneStrain).is_ok());
}

#[test]
fn constructors_reject_invalid_parameters() {
    let msg = invalid_message(NeoHookean::with_inversion_threshold(lame(), 1.5));
    assert!(msg.contains("inversion_threshold 1.5"), "{msg}");
    let msg = invalid_message(Muscle::new(lame(), 1.2, 1.0));
    assert!(msg.contains("c2_fraction 1.2"), "{msg}");
    let msg = invalid_message(Muscle::new(lame(), 0.2, -3.0));
    assert!(msg.contains("max_isometric_stress -3"), "{msg}");
    // A strongly auxetic plane-stress reduction: lambda* + 2 mu/3 < 0.
    let auxetic = Lame::from_young_poisson(1.0, -0.9)
        .unwrap()
        .for_plane(PlaneMode::PlaneStress);
    let msg = invalid_message(StableNeoHookean::new(auxetic));
    assert!(msg.contains("lambda"), "{msg}");
}

/// Traction along the current fiber direction, `(F a / |F a|) . P a`.
fn fiber_traction<const D: usize>(model: &Muscle, f: &Matrix<D>, p: &MaterialPoint<D>) -> f64
where
    Dim<D>: Spatial<D>,
{
    let w = f * p.fiber;
    w.normalize().dot(&(model.first_piola(f, p) * p.fiber))
}

fn check_muscle<const D: usize>(seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    let model = muscle();
    let fiber = Vector::<D>::from_fn(|_, _| rng.uniform()).normalize();
    let at = |activation| MaterialPoint { fiber, activation };
    // Stretch 1.1 along the fiber plus a small shear-like perturbation.
    let f = Matrix::<D>::identity() + 0.1 * fiber * fiber.transpose() + 0.02 * rng.matrix::<D>();
    let mut previous = f64::NEG_INFINITY;
    for activation in [0.0, 0.25, 0.5, 0.75, 1.0] {
        let t = fiber_traction(&model, &f, &at(activation));
        assert!(
            t > previous,
            "{D}D: fiber traction {t} did not increase at activation {activation}"
        );
        previous = t;
    }
    // Activation 0: the muscle is its matrix plus the passive fiber curve.
    let matrix_only = Muscle {
        max_isometric_stress: 0.0,
        ..model
    };
    let w = f * fiber;
    let stretch = w.norm();
    let passive = (w * fiber.transpose())
        * (model.max_isometric_stress * Muscle::passive_force_length(stretch).0 / stretch);
    let expected = matrix_only.first_piola(&f, &at(0.0)) + passive;
    let err = relative_error(&model.first_piola(&f, &at(0.0)), &expected);
    // The same terms summed in the same way: rounding only.
    assert!(
        err < 1e-13,
        "{D}D: passive response relative error {err:.3e}"
    );
    assert_eq!(
        model.fiber_tension(stretch, 0.0),
        model.max_isometric_stress * Muscle::passive_force_length(stretch).0
    );
    // Shortened below the optimal length, a passive fiber carries no load.
    let short = Matrix::<D>::identity() - 0.1 * fiber * fiber.transpose();
    let err = relative_error(
        &model.first_piola(&short, &at(0.0)),
        &matrix_only.first_piola(&short, &at(0.0)),
    );
    assert!(
        err < 1e-14,
        "{D}D: passive fiber loaded in compression ({err:.3e})"
    );
    // At rest, full activation pulls with sigma_max along the fiber: the bar shortens.
    let t = fiber_traction(&model, &Matrix::<D>::identity(), &at(1.0));
    // Rounding only.
    assert!(
        (t - model.max_isometric_stress).abs() < 1e-12 * t,
        "{D}D: active rest tension {t}"
    );
}

#[test]
fn muscle_fiber_stress_grows_with_activation_and_is_passive_at_zero_2d() {
    check_muscle::<2>(17);
}

#[test]
fn muscle_fiber_stress_grows_with_activation_and_is_passive_at_zero_3d() {
    check_muscle::<3>(18);
}

/// Computes P through the monomorphised path.
struct StressOf<'a, const D: usize> {
    f: &'a Matrix<D>,
    point: &'a MaterialPoint<D>,
}

impl<const D: usize> MaterialVisitor<D> for StressOf<'_, D>
where
    Dim<D>: Spatial<D>,
{
    type Output = Matrix<D>;
    fn visit<M: Material<D>>(self, material: &M) -> Matrix<D> {
        material.first_piola(self.f, self.point)
    }
}

#[test]
fn visitor_and_dispatch_agree() {
    let mut rng = Rng::new(19);
    for (name, model) in models::<3>(PlaneMode::PlaneStrain) {
        let p = point::<3>(&mut rng);
        let f = Matrix::<3>::identity() + 0.3 * rng.matrix::<3>();
        let via_visitor = model.visit(StressOf { f: &f, point: &p });
        // The same function called two ways: bitwise equal.
        assert_eq!(via_visitor, model.first_piola(&f, &p), "{name}");
    }
}

#[test]
fn wave_moduli_are_the_rest_stiffness() {
    let l = lame();
    for (name, model) in isotropic_nonlinear::<3>(l) {
        assert_eq!(
            Material::<3>::wave_modulus(&model),
            l.lambda + 2.0 * l.mu,
            "{name}"
        );
    }
    // Isotropic Voigt stiffness: largest eigenvalue 3 lambda + 2 mu (the bulk mode).
    let aniso = LinearAnisotropic::new(
        LinearAnisotropic::isotropic_voigt(l),
        PlaneMode::PlaneStrain,
    )
    .unwrap();
    let m = Material::<3>::wave_modulus(&aniso);
    // Eigen-solver rounding.
    assert!((m - (3.0 * l.lambda + 2.0 * l.mu)).abs() < 1e-12 * m);
}

fn check_restoring<const D: usize>(seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    let p = MaterialPoint::<D>::default();
    let invertible: Vec<(&str, MaterialModel)> = vec![
        ("corotated", Corotated::new(lame()).into()),
        ("neo-Hookean", NeoHookean::new(lame()).into()),
        (
            "stable neo-Hookean",
            StableNeoHookean::new(lame()).unwrap().into(),
        ),
        // The muscle matrix uses the same volumetric extension as neo-Hookean.
        ("muscle", muscle().into()),
    ];
    for (name, model) in invertible {
        for last in [0.0, -0.05, -0.3, -1.0, -3.0] {
            let mut s = Vector::<D>::from_element(1.0);
            s[0] = 1.2;
            s[D - 1] = last;
            let (q1, q2) = (rng.rotation::<D>(), rng.rotation::<D>());
            let f = q1 * Matrix::<D>::from_diagonal(&s) * q2.transpose();
            let stress = model.first_piola(&f, &p);
            assert!(
                stress.iter().all(|x| x.is_finite()),
                "{D}D {name}: non-finite P at s_min = {last}"
            );
            assert!(model.energy_density(&f, &p).is_finite());
            // Growing the inverted/collapsed direction back must lower the energy.
            let mut e = Matrix::<D>::zeros();
            e[(D - 1, D - 1)] = 1.0;
            let towards_uninverted = q1 * e * q2.transpose();
            let slope = piola::dim::ddot(&stress, &towards_uninverted);
            assert!(
                slope < 0.0,
                "{D}D {name}: not restoring at s_min = {last} (dpsi = {slope})"
            );
        }
    }
}

#[test]
fn inversion_safe_models_are_finite_and_restoring_when_collapsed_or_inverted_2d() {
    check_restoring::<2>(20);
}

#[test]
fn inversion_safe_models_are_finite_and_restoring_when_collapsed_or_inverted_3d() {
    check_restoring::<3>(21);
}

#[test]
fn neo_hookean_is_continuous_across_the_inversion_threshold() {
    let model = NeoHookean::new(lame());
    let p = MaterialPoint::<3>::default();
    let j0 = model.inversion_threshold;
    let mut rng = Rng::new(22);
    let (q1, q2) = (rng.rotation::<3>(), rng.rotation::<3>());
    // F with J = j0 (1 + t): stretches (1.3, 0.8, j0 (1 + t) / 1.04).
    let at = |t: f64| {
        q1 * Matrix::<3>::from_diagonal(&Vector::<3>::new(1.3, 0.8, j0 * (1.0 + t) / 1.04))
            * q2.transpose()
    };
    let (below, above) = (at(-1e-9), at(1e-9));
    let df = rng.matrix::<3>();
    // A C² energy changes by O(|dF|) = 1e-9 relative over a step of 2e-9 in J.
    let psi = (
        model.energy_density(&below, &p),
        model.energy_density(&above, &p),
    );
    assert!((psi.0 - psi.1).abs() < 1e-7 * psi.1.abs(), "energy {psi:?}");
    let err = relative_error(
        &model.first_piola(&below, &p),
        &model.first_piola(&above, &p),
    );
    assert!(err < 1e-7, "stress jump {err:.3e}");
    let err = relative_error(
        &model.first_piola_differential(&below, &df, &p),
        &model.first_piola_differential(&above, &df, &p),
    );
    assert!(err < 1e-7, "stress derivative jump {err:.3e}");
}

fn check_second_piola<const D: usize>(seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    for (name, model) in models::<D>(PlaneMode::PlaneStrain) {
        let p = point::<D>(&mut rng);
        for (kind, f) in samples::<D>(&mut rng) {
            let s = model.second_piola_stress(&f, &p);
            // P = F S; a near-collapsed F (condition 1e3) loses three digits
            // of S = F^-1 P to rounding, far inside 1e-10.
            let err = relative_error(&(f * s), &model.first_piola(&f, &p));
            assert!(err < 1e-10, "{D}D {name}, {kind} F: F S != P ({err:.3e})");
            // Frame-indifferent hyperelastic models: S = 2 dpsi/dC is
            // symmetric. The small-strain models are not frame indifferent.
            if !name.starts_with("linear") {
                let asymmetry = relative_error(&s.transpose(), &s);
                assert!(
                    asymmetry < 1e-10,
                    "{D}D {name}, {kind} F: S not symmetric ({asymmetry:.3e})"
                );
            }
        }
    }
}

#[test]
fn second_piola_stress_gives_back_p_and_is_symmetric_2d() {
    check_second_piola::<2>(41);
}

#[test]
fn second_piola_stress_gives_back_p_and_is_symmetric_3d() {
    check_second_piola::<3>(42);
}
