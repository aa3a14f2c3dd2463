//! Explicit symplectic Euler: `v += dt f(x, v) / m`, then `x += dt v`.

use rayon::prelude::*;

use crate::attachment::is_held;
use crate::deformable::forces::{internal_forces, ForceScratch, NODE_CHUNK};
use crate::deformable::{reactions, DeformableModel, DeformableState, Reaction};
use crate::dim::{Dim, Spatial, Vector};
use crate::error::Result;
use crate::world::{Model, State};

/// Largest stable step of the explicit integrator, from the rest state:
/// the CFL condition `dt = cfl * h_min / c` with `h_min` the smallest
/// element altitude and `c = sqrt(M / rho)` the dilatational wave speed (M
/// the P-wave modulus), reduced for viscous damping to
/// `dt = cfl * (h_min / c) (sqrt(1 + xi^2) - xi)` with
/// `xi = k omega / 2`, `omega = 2 c / h_min` the highest frequency and
/// `k = (2 eta + zeta) / M` the stiffness-proportional damping time (the
/// stability limit of a damped oscillator under an explicit update).
/// Mass damping with coefficient c adds the limit `dt <= cfl * 2 / c`.
/// `cfl` around 0.5 is safe for symplectic Euler on linear simplices near
/// rest; strongly compressed or inverted states are stiffer (Neo-Hookean's
/// extension below `J0` by up to `h''(J0) / h''(1)`) and need a smaller one.
pub fn stable_time_step<const D: usize>(model: &Model<D>, cfl: f64) -> f64
where
    Dim<D>: Spatial<D>,
{
    model
        .deformables
        .iter()
        .map(|b| {
            let modulus = crate::material::Material::<D>::wave_modulus(&b.material);
            let c = (modulus / b.density).sqrt();
            let h = b.min_altitude();
            let k = (2.0 * b.damping.shear_viscosity + b.damping.volume_viscosity) / modulus;
            let xi = k * c / h;
            let elastic = cfl * (h / c) * ((1.0 + xi * xi).sqrt() - xi);
            // Mass damping `-c m v` under the explicit update needs c dt < 2.
            let mass = if b.damping.mass > 0.0 {
                cfl * 2.0 / b.damping.mass
            } else {
                f64::INFINITY
            };
            elastic.min(mass)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Symplectic Euler with scratch buffers allocated once.
#[derive(Debug, Clone)]
pub struct ExplicitIntegrator<const D: usize> {
    /// Fraction of the CFL limit used by [`ExplicitIntegrator::advance`].
    pub cfl: f64,
    scratch: Vec<ForceScratch<D>>,
    internal: Vec<Vec<Vector<D>>>,
    external: Vec<Vec<Vector<D>>>,
    /// Per body and node: the momentum balance `m a - f` of the last step
    /// on its constrained axes (other entries are stale).
    balance: Vec<Vec<Vector<D>>>,
    /// Per body, the reaction of each constraint after the last step.
    reactions: Vec<Vec<Reaction>>,
    stepped: bool,
}

impl<const D: usize> ExplicitIntegrator<D>
where
    Dim<D>: Spatial<D>,
{
    pub fn new(model: &Model<D>) -> Self {
        Self {
            cfl: 0.5,
            scratch: model.deformables.iter().map(ForceScratch::new).collect(),
            internal: model
                .deformables
                .iter()
                .map(|b| vec![Vector::<D>::zeros(); b.node_count()])
                .collect(),
            external: model
                .deformables
                .iter()
                .map(|b| vec![Vector::<D>::zeros(); b.node_count()])
                .collect(),
            balance: model
                .deformables
                .iter()
                .map(|b| vec![Vector::<D>::zeros(); b.node_count()])
                .collect(),
            reactions: vec![Vec::new(); model.deformables.len()],
            stepped: false,
        }
    }

    /// The reaction of each constraint of each body at the end of the last
    /// step: the momentum balance `m (v1 - v0) / dt - f(x0) - m g` of its
    /// axes, exact for symplectic Euler. `None` before the first step.
    pub fn reactions(&self) -> Option<Vec<&[Reaction]>> {
        self.stepped
            .then(|| self.reactions.iter().map(Vec::as_slice).collect())
    }

    /// One step of size dt (a positive finite number, or an error).
    pub fn step(&mut self, model: &Model<D>, state: &mut State<D>, dt: f64) -> Result<()> {
        self.step_applied(model, state, dt, &[])
    }

    /// [`Self::step`] with `applied[i]` added to the forces on the nodes of
    /// deformable body `i` (missing or empty entries: none).
    fn step_applied(
        &mut self,
        model: &Model<D>,
        state: &mut State<D>,
        dt: f64,
        applied: &[Vec<Vector<D>>],
    ) -> Result<()> {
        super::check_time_step(dt)?;
        let t0 = state.time;
        for (i, (body, s)) in model
            .deformables
            .iter()
            .zip(state.deformables.iter_mut())
            .enumerate()
        {
            let buffers = Buffers {
                scratch: &mut self.scratch[i],
                internal: &mut self.internal[i],
                external: &mut self.external[i],
                balance: &mut self.balance[i],
                applied: applied.get(i).map_or(&[][..], Vec::as_slice),
            };
            step_body(body, s, model.gravity, t0, dt, buffers);
            reactions(body, &s.positions, &self.balance[i], &mut self.reactions[i]);
        }
        state.time = t0 + dt;
        self.stepped = true;
        Ok(())
    }

    /// Advances by `duration` in equal sub-steps no larger than the stable
    /// step; returns the number of sub-steps. Fails if the state becomes non-finite.
    pub fn advance(
        &mut self,
        model: &Model<D>,
        state: &mut State<D>,
        duration: f64,
    ) -> Result<usize> {
        self.advance_applied(model, state, duration, &[])
    }

    /// [`Self::advance`] with the node forces `applied` (as in
    /// [`Self::step_applied`]) held over every sub-step.
    pub(crate) fn advance_applied(
        &mut self,
        model: &Model<D>,
        state: &mut State<D>,
        duration: f64,
        applied: &[Vec<Vector<D>>],
    ) -> Result<usize> {
        if !(self.cfl.is_finite() && self.cfl > 0.0) {
            return Err(crate::PiolaError::InvalidInput(format!(
                "cfl {} must be a positive finite number",
                self.cfl
            )));
        }
        super::check_time_step(duration)?;
        let dt_max = stable_time_step(model, self.cfl);
        let steps = (duration / dt_max).ceil().max(1.0) as usize;
        let dt = duration / steps as f64;
        for _ in 0..steps {
            self.step_applied(model, state, dt, applied)?;
        }
        model.check_finite(state)?;
        Ok(steps)
    }
}

struct Buffers<'a, const D: usize> {
    scratch: &'a mut ForceScratch<D>,
    internal: &'a mut [Vector<D>],
    external: &'a mut [Vector<D>],
    balance: &'a mut [Vector<D>],
    /// Forces applied to the nodes from outside (empty: none).
    applied: &'a [Vector<D>],
}

fn step_body<const D: usize>(
    body: &DeformableModel<D>,
    s: &mut DeformableState<D>,
    gravity: Vector<D>,
    t0: f64,
    dt: f64,
    buffers: Buffers<'_, D>,
) where
    Dim<D>: Spatial<D>,
{
    let Buffers {
        scratch,
        internal,
        external,
        balance,
        applied,
    } = buffers;
    if !body.activation.is_empty() {
        s.activations.fill(body.activation_at(t0));
    }
    internal_forces(
        body,
        &s.positions,
        &s.velocities,
        &s.activations,
        scratch,
        internal,
    );
    let has_loads = !body.loads.is_empty() || !applied.is_empty();
    if has_loads {
        external.fill(Vector::<D>::zeros());
        for load in &body.loads {
            load.accumulate(&body.mesh.positions, &s.positions, &body.mass, external);
        }
        for (f, a) in external.iter_mut().zip(applied) {
            *f += a;
        }
    }
    let mass_damping = body.damping.mass;
    // The force on node n at velocity v, gravity aside.
    let force = |n: usize, v: &Vector<D>| {
        let mut f = internal[n] - *v * (mass_damping * body.mass[n]);
        if has_loads {
            f += external[n];
        }
        f
    };
    // A constrained node's balance, part one: -(f + m g + m v0 / dt).
    let constrained = |n: usize| {
        let mask = body.constrained_axes[n];
        mask != 0 && !is_held(mask)
    };
    for (n, v) in s.velocities.iter().enumerate() {
        if constrained(n) {
            balance[n] = -(force(n, v) + (gravity + *v / dt) * body.mass[n]);
        }
    }
    s.positions
        .par_chunks_mut(NODE_CHUNK)
        .zip(s.velocities.par_chunks_mut(NODE_CHUNK))
        .enumerate()
        .for_each(|(chunk, (xs, vs))| {
            for (i, (x, v)) in xs.iter_mut().zip(vs.iter_mut()).enumerate() {
                let n = chunk * NODE_CHUNK + i;
                if is_held(body.constrained_axes[n]) {
                    // Carried by its rigid body at the velocity the world set.
                    *x += *v * dt;
                    continue;
                }
                let f = force(n, v);
                *v += (f / body.mass[n] + gravity) * dt;
                *x += *v * dt;
            }
        });
    apply_constraints(body, s, t0, dt);
    for (n, v) in s.velocities.iter().enumerate() {
        if constrained(n) {
            balance[n] += *v * (body.mass[n] / dt);
        }
    }
}

/// Prescribed axes take their scripted position at `t0 + dt` and the
/// matching average velocity over the step.
pub(crate) fn apply_constraints<const D: usize>(
    body: &DeformableModel<D>,
    s: &mut DeformableState<D>,
    t0: f64,
    dt: f64,
) where
    Dim<D>: Spatial<D>,
{
    prescribe(body, s, t0 + dt, Some((t0, dt)));
}

/// Prescribed axes take their scripted position at time t (velocities untouched).
pub(crate) fn prescribe_positions<const D: usize>(
    body: &DeformableModel<D>,
    s: &mut DeformableState<D>,
    t: f64,
) where
    Dim<D>: Spatial<D>,
{
    prescribe(body, s, t, None);
}

/// Positions at `t` (offsets from the rest position); with `step = (t0, dt)`
/// also the average velocity over `[t0, t0 + dt]`.
fn prescribe<const D: usize>(
    body: &DeformableModel<D>,
    s: &mut DeformableState<D>,
    t: f64,
    step: Option<(f64, f64)>,
) where
    Dim<D>: Spatial<D>,
{
    for c in &body.constraints {
        let offset = c.motion.offset(t);
        let velocity = step.map(|(t0, dt)| (offset - c.motion.offset(t0)) / dt);
        for &n in &c.nodes {
            let n = n as usize;
            let rest = body.mesh.positions[n];
            for k in 0..D {
                if c.axes[k] {
                    s.positions[n][k] = rest[k] + offset[k];
                    if let Some(v) = velocity {
                        s.velocities[n][k] = v[k];
                    }
                }
            }
        }
    }
}
