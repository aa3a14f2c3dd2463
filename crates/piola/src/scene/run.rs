//! Running a built scene frame by frame with the world stepper and the
//! integrator it asks for.

use super::build::{BuiltScene, IntegratorChoice};
use super::work::Work;
use crate::contact::{ContactCarry, ContactPoint};
use crate::dim::{Dim, Spatial, Vector};
use crate::error::{PiolaError, Result};
use crate::integrator::stable_time_step;
use crate::io::series::FrameMeasures;
use crate::rigid::{RigidBodyState, RigidSpace};
use crate::simulation::{DeformableIntegrator, Simulation};
use crate::world::{Model, State};

type Angular<const D: usize> = <Dim<D> as RigidSpace<D>>::Angular;

/// Output frames: frame 0 is the initial state, frame k (1..=count) ends at
/// `min(k / rate, duration)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameSchedule {
    pub duration: f64,
    pub frame_rate: f64,
}

/// Ratios within this relative distance of an integer count as that
/// integer, so that e.g. 1 s at 30 frames/s is 30 frames, not 31.
const COUNT_ROUNDING: f64 = 1e-9;

impl FrameSchedule {
    pub fn new(duration: f64, frame_rate: f64) -> Self {
        Self {
            duration,
            frame_rate,
        }
    }

    /// Number of frames after the initial one.
    pub fn frame_count(&self) -> usize {
        whole_steps(self.duration * self.frame_rate)
    }

    /// Simulated time at the end of frame k.
    pub fn frame_end(&self, k: usize) -> f64 {
        (k as f64 / self.frame_rate).min(self.duration)
    }

    /// Length of frame k (k >= 1): a function of k alone, so a resumed run
    /// takes exactly the steps of an uninterrupted one.
    pub fn frame_length(&self, k: usize) -> f64 {
        self.frame_end(k) - self.frame_end(k - 1)
    }
}

/// `ceil(x)`, except that x within `COUNT_ROUNDING` above an integer is that integer.
fn whole_steps(x: f64) -> usize {
    whole_count(x) as usize
}

/// [`whole_steps`] as a float, which does not saturate (for estimates).
pub(crate) fn whole_count(x: f64) -> f64 {
    (x * (1.0 - COUNT_ROUNDING)).ceil().max(1.0)
}

/// The fewest equal steps no longer than `max_step` that cover `length`:
/// their count and their length (a ratio within `COUNT_ROUNDING` of an
/// integer counts as that integer, so 1 s in steps of 0.01 s is 100 steps).
pub fn equal_steps(length: f64, max_step: f64) -> (usize, f64) {
    let count = whole_steps(length / max_step);
    (count, length / count as f64)
}

/// A built scene being run: model, state, frame schedule and the world
/// stepper ([`crate::Simulation`]: rigid bodies, contact, deformables).
pub struct Run<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    pub model: Model<D>,
    pub state: State<D>,
    pub schedule: FrameSchedule,
    /// The work estimate of the scene it was built from.
    pub work: Work,
    /// Frames completed (0 = at the initial state).
    pub frame: usize,
    /// Time steps taken since t = 0.
    pub steps: usize,
    /// Deepest contact penetration seen during the last frame (m).
    pub max_penetration: f64,
    world: Simulation<D>,
    step: StepPolicy,
    integrator: IntegratorChoice,
}

/// The world stepper and step policy of `integrator`.
fn stepper<const D: usize>(
    model: &Model<D>,
    integrator: &IntegratorChoice,
) -> Result<(Simulation<D>, StepPolicy)>
where
    Dim<D>: Spatial<D>,
{
    Ok(match *integrator {
        IntegratorChoice::Explicit { cfl, max_dt } => {
            let mut world = Simulation::explicit(model);
            if let DeformableIntegrator::Explicit(integrator) = &mut world.integrator {
                integrator.cfl = cfl;
            }
            (world, StepPolicy::Stable { max_dt })
        }
        IntegratorChoice::Implicit { dt, newton } => {
            (Simulation::implicit(model, newton)?, StepPolicy::Fixed(dt))
        }
        IntegratorChoice::Static { dt, ramp, newton } => (
            Simulation::statics(model, newton, ramp)?,
            StepPolicy::Fixed(dt),
        ),
    })
}

/// How long the world steps are.
#[derive(Debug, Clone, Copy, PartialEq)]
enum StepPolicy {
    /// Explicit deformables: the CFL-stable step, never above `max_dt`.
    Stable { max_dt: f64 },
    /// Implicit or static deformables: this step (a static one is a load increment).
    Fixed(f64),
}

impl<const D: usize> Run<D>
where
    Dim<D>: Spatial<D>,
{
    pub fn new(scene: BuiltScene<D>) -> Result<Self> {
        let (world, step) = stepper(&scene.model, &scene.integrator)?;
        Ok(Self {
            model: scene.model,
            state: scene.state,
            schedule: scene.schedule,
            work: scene.work,
            frame: 0,
            steps: 0,
            max_penetration: 0.0,
            world,
            step,
            integrator: scene.integrator,
        })
    }

    /// Starts again from `state` at frame 0 with a new world stepper: no
    /// contact memory, no pending loads, as [`Self::new`] would. In place:
    /// the node arrays keep their addresses (see `State`).
    pub fn restart(&mut self, state: &State<D>) -> Result<()> {
        (self.world, self.step) = stepper(&self.model, &self.integrator)?;
        self.state.clone_from(state);
        self.frame = 0;
        self.steps = 0;
        self.max_penetration = 0.0;
        Ok(())
    }

    /// Adds `forces`, one per node of deformable body `body`, to the next
    /// step ([`Simulation::apply_node_forces`]).
    pub fn apply_node_forces(&mut self, body: usize, forces: &[Vector<D>]) -> Result<()> {
        self.world.apply_node_forces(&self.model, body, forces)
    }

    /// Adds a force on rigid body `body` to the next step (which applies
    /// and clears it): through the centre of mass, or at the world `point`
    /// with its torque `(point - x) x force`.
    pub fn apply_rigid_force(
        &mut self,
        body: usize,
        force: &Vector<D>,
        point: Option<&Vector<D>>,
    ) -> Result<()> {
        let s = self.rigid_state(body, "force")?;
        let finite = |v: &Vector<D>| v.iter().all(|c| c.is_finite());
        if !finite(force) || !point.is_none_or(finite) {
            return Err(PiolaError::InvalidInput(format!(
                "force on rigid body '{}': not finite",
                self.model.rigid_bodies[body].name
            )));
        }
        match point {
            Some(p) => self.world.loads.apply_force_at_point(body, &s, force, p),
            None => self.world.loads.apply_force(body, force),
        }
        Ok(())
    }

    /// Adds a torque (world axes) on rigid body `body` to the next step.
    pub fn apply_rigid_torque(&mut self, body: usize, torque: &Angular<D>) -> Result<()> {
        self.rigid_state(body, "torque")?;
        if !(0..Dim::<D>::ANGULAR_DIM).all(|k| Dim::<D>::angular_component(torque, k).is_finite()) {
            return Err(PiolaError::InvalidInput(format!(
                "torque on rigid body '{}': not finite",
                self.model.rigid_bodies[body].name
            )));
        }
        self.world.loads.apply_torque(body, torque);
        Ok(())
    }

    fn rigid_state(&self, body: usize, what: &str) -> Result<RigidBodyState<D>> {
        self.state.rigid.get(body).copied().ok_or_else(|| {
            PiolaError::InvalidInput(format!(
                "{what}: no rigid body {body} (the model has {})",
                self.state.rigid.len()
            ))
        })
    }

    /// Continues from a saved state at the end of `frame` after `steps`
    /// steps, with the contact carry saved with it.
    pub fn resume_at(
        &mut self,
        state: State<D>,
        carry: ContactCarry<D>,
        frame: usize,
        steps: usize,
    ) {
        self.world.set_contact_carry(carry);
        // In place: the node arrays keep their addresses (see `State`).
        self.state.clone_from(&state);
        self.frame = frame;
        self.steps = steps;
    }

    /// What the frame just integrated measured: steps so far, the deepest
    /// penetration, the reactions at the end (the recorder's input).
    pub fn measures(&self) -> FrameMeasures<'_> {
        FrameMeasures {
            steps: self.steps,
            max_penetration: self.max_penetration,
            reactions: self.world.reactions(),
        }
    }

    /// The world stepper (contacts of the last step, rigid-body loads).
    pub fn world(&self) -> &Simulation<D> {
        &self.world
    }

    /// The contacts detection finds at `state` for a step of
    /// [`Self::max_step`] ([`Simulation::detect_contacts`]; the contact
    /// memory is replaced).
    pub fn detect_contacts(&mut self, state: &State<D>) -> Vec<ContactPoint<D>> {
        let dt = self.max_step();
        self.world.detect_contacts(&self.model, state, dt)
    }

    /// The longest step the scene allows: implicit, its `dt`; explicit, the
    /// CFL-stable step of the deformables, never above `dt`.
    pub fn max_step(&self) -> f64 {
        match (self.step, &self.world.integrator) {
            (StepPolicy::Stable { max_dt }, DeformableIntegrator::Explicit(integrator)) => {
                stable_time_step(&self.model, integrator.cfl).min(max_dt)
            }
            (StepPolicy::Fixed(dt), _) => dt,
            (StepPolicy::Stable { max_dt }, _) => max_dt,
        }
    }

    /// One world step of `dt`, outside the frame schedule: the frame and
    /// step counters are left alone. A failed step leaves the state as it was.
    pub fn step(&mut self, dt: f64) -> Result<()> {
        self.world.step(&self.model, &mut self.state, dt)
    }

    /// Integrates the next frame in equal steps; returns the steps taken.
    /// Fails on a non-finite state or a failed implicit step.
    pub fn advance_frame(&mut self) -> Result<usize> {
        self.advance_frame_observed(|_| {})
    }

    /// [`Self::advance_frame`], calling `after_step` after each step (what
    /// `piola bench --scene` times and reads the Newton reports with).
    pub fn advance_frame_observed(&mut self, mut after_step: impl FnMut(&Self)) -> Result<usize> {
        let (steps, dt) = equal_steps(self.schedule.frame_length(self.frame + 1), self.max_step());
        self.max_penetration = 0.0;
        for _ in 0..steps {
            self.step(dt)?;
            self.max_penetration = self.max_penetration.max(self.world.max_penetration());
            after_step(self);
        }
        self.frame += 1;
        self.steps += steps;
        Ok(steps)
    }
}
