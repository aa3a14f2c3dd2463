//! From a parsed scene to a Model, its initial State and the run settings,
//! with every engine error mapped back to the JSON path it came from.

use std::collections::BTreeMap;

use super::error::{at, engine_at, Located, LocatedResult};
use super::material::{BuiltMaterial, MaterialRef};
use super::render::RenderOptions;
use super::run::FrameSchedule;
use super::settings::{IntegratorSpec, SoftContactSpec};
use super::work::{preflight, Work};
use super::{SceneError, SceneFile};
use crate::contact::ContactMaterial;
use crate::contact::MAX_ITERATIONS;
use crate::dim::{Dim, Spatial, Vector};
use crate::integrator::{
    explicit::prescribe_positions, stable_time_step, LinearSolver, NewtonSettings,
};
use crate::ipc::SoftContact;
use crate::world::{Model, State};

/// The integrator a scene asks for, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IntegratorChoice {
    /// CFL sub-stepping with `cfl`, never above `max_dt` (seconds).
    Explicit { cfl: f64, max_dt: f64 },
    /// Backward Euler with step `dt`.
    Implicit { dt: f64, newton: NewtonSettings },
    /// Static load increments of at most `dt`, the loads ramping to their
    /// full value over `ramp` seconds.
    Static {
        dt: f64,
        ramp: f64,
        newton: NewtonSettings,
    },
}

/// Everything a run needs, built from a scene file.
#[derive(Debug, Clone)]
pub struct BuiltScene<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    pub model: Model<D>,
    pub state: State<D>,
    pub integrator: IntegratorChoice,
    pub schedule: FrameSchedule,
    pub render: RenderOptions,
    /// The estimated work of the run.
    pub work: Work,
}

/// Newton's settings of the `kind` integrator, checked.
fn newton_settings(
    kind: &str,
    tolerance: f64,
    max_iterations: usize,
    linear_solver: LinearSolver,
) -> LocatedResult<NewtonSettings> {
    if !(tolerance.is_finite() && tolerance > 0.0) {
        return Err(at(
            format!("settings.integrator.{kind}.tolerance"),
            format!("tolerance {tolerance} must be a positive number"),
        ));
    }
    if !(1..=MAX_ITERATIONS).contains(&max_iterations) {
        return Err(at(
            format!("settings.integrator.{kind}.max_iterations"),
            format!("max_iterations {max_iterations} must be from 1 to {MAX_ITERATIONS}"),
        ));
    }
    Ok(NewtonSettings {
        tolerance,
        max_iterations,
        linear_solver,
    })
}

impl SceneFile {
    /// Builds the scene in D dimensions (`settings.dimension` must be D).
    pub fn build<const D: usize>(&self) -> Result<BuiltScene<D>, SceneError>
    where
        Dim<D>: Spatial<D>,
    {
        self.build_located::<D>()
            .map_err(|Located { path, message }| {
                super::located_error(&self.path, &self.text, &path, message)
            })
    }

    fn build_located<const D: usize>(&self) -> LocatedResult<BuiltScene<D>>
    where
        Dim<D>: Spatial<D>,
    {
        let scene = &self.scene;
        let settings = &scene.settings;
        if settings.dimension as usize != D {
            return Err(at(
                "settings.dimension",
                format!("dimension {} built as a {D}D scene", settings.dimension),
            ));
        }
        preflight(scene, &self.limits)?;
        let positive = |name: &str, v: f64| -> LocatedResult<f64> {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(at(
                    format!("settings.{name}"),
                    format!("{name} {v} must be a positive number"),
                ))
            }
        };
        let schedule = FrameSchedule::new(
            positive("duration", settings.duration)?,
            positive("frame_rate", settings.frame_rate)?,
        );
        let dt = settings.dt.map(|dt| positive("dt", dt)).transpose()?;
        let gravity = match &settings.gravity {
            Some(g) => g.to::<D>("settings.gravity")?,
            None => {
                let mut g = Vector::<D>::zeros();
                g[1] = -9.81;
                g
            }
        };

        let mut materials = BTreeMap::new();
        for (name, spec) in &scene.materials {
            materials.insert(name.as_str(), spec.build(D, &format!("materials.{name}"))?);
        }
        if scene.bodies.is_empty() && scene.rigid_bodies.is_empty() {
            return Err(at("bodies", "the scene has no bodies"));
        }
        let mut contact_materials = BTreeMap::new();
        for (name, spec) in &scene.contact_materials {
            contact_materials.insert(
                name.as_str(),
                spec.build(&format!("contact_materials.{name}"))?,
            );
        }
        let mut model = Model::new(gravity);
        if let Some(solver) = &settings.solver {
            model.solver = solver.build("settings.solver")?;
        }
        let mut velocities = Vec::with_capacity(scene.bodies.len());
        let mut names: BTreeMap<String, usize> = BTreeMap::new();
        for (i, body) in scene.bodies.iter().enumerate() {
            let path = format!("bodies[{i}]");
            let name = body.name.clone().unwrap_or_else(|| format!("body {i}"));
            if name.is_empty() {
                return Err(at(format!("{path}.name"), "name is empty"));
            }
            if let Some(first) = names.insert(name.clone(), i) {
                return Err(at(
                    format!("{path}.name"),
                    format!("name '{name}' is already used by bodies[{first}]"),
                ));
            }
            let material: BuiltMaterial = match &body.material {
                MaterialRef::Named(m) => *materials.get(m.as_str()).ok_or_else(|| {
                    let known: Vec<&str> = materials.keys().copied().collect();
                    at(
                        format!("{path}.material"),
                        format!(
                            "no material named '{m}' (defined: {})",
                            if known.is_empty() {
                                "none".to_string()
                            } else {
                                known.join(", ")
                            }
                        ),
                    )
                })?,
                MaterialRef::Inline(spec) => spec.build(D, &format!("{path}.material"))?,
            };
            let built = body.build::<D>(i, name, material, &self.directory())?;
            velocities.push(built.velocity);
            // What the engine still rejects (inverted or degenerate elements,
            // orphan nodes) is a property of the placed mesh.
            let index = model
                .add_deformable(built.desc)
                .map_err(|e| engine_at(format!("{path}.mesh"), e))?;
            if let Some(contact) = &body.contact {
                let path = format!("{path}.contact");
                let material = contact.resolve(&contact_materials, &path)?;
                model
                    .enable_contact(index, material)
                    .map_err(|e| engine_at(path, e))?;
            }
        }
        let mut rigid_names: BTreeMap<String, usize> = BTreeMap::new();
        for (i, body) in scene.rigid_bodies.iter().enumerate() {
            let path = format!("rigid_bodies[{i}]");
            let name = body.name.clone().unwrap_or_else(|| format!("rigid {i}"));
            if name.is_empty() {
                return Err(at(format!("{path}.name"), "name is empty"));
            }
            if let Some(first) = rigid_names.insert(name.clone(), i) {
                return Err(at(
                    format!("{path}.name"),
                    format!("name '{name}' is already used by rigid_bodies[{first}]"),
                ));
            }
            let material = match &body.contact_material {
                Some(m) => m.resolve(&contact_materials, &format!("{path}.contact_material"))?,
                None => ContactMaterial::default(),
            };
            body.add_to::<D>(i, &name, material, &self.directory(), &mut model)?;
        }
        // Deformable bodies bound the world step (explicit: their CFL step;
        // implicit: dt, required below); rigid bodies alone do not.
        if model.deformables.is_empty() && dt.is_none() {
            return Err(at(
                "settings.dt",
                "a scene of rigid bodies alone needs a time step dt (the longest step of the world)",
            ));
        }
        let at_rest = model.initial_state();
        for (j, joint) in scene.joints.iter().enumerate() {
            joint.add_to::<D>(j, &rigid_names, &at_rest, &mut model)?;
        }
        for (a, attachment) in scene.attachments.iter().enumerate() {
            attachment.add_to::<D>(a, &names, &rigid_names, &mut model)?;
        }

        let contact_bodies: Vec<usize> = (0..model.deformables.len())
            .filter(|&i| model.deformable_contact[i].is_some())
            .collect();
        let integrator = match &settings.integrator {
            IntegratorSpec::Explicit(e) => {
                if contact_bodies.len() > 1 {
                    return Err(at(
                        "settings.integrator",
                        format!(
                            "{} deformable bodies have a contact material, and the explicit integrator cannot keep soft surfaces from passing through each other: use the implicit integrator, whose barrier contact does",
                            contact_bodies.len()
                        ),
                    ));
                }
                let cfl = e.cfl;
                // Symplectic Euler is unstable beyond the CFL limit itself.
                if !(cfl > 0.0 && cfl <= 1.0) {
                    return Err(at(
                        "settings.integrator.explicit.cfl",
                        format!("cfl {cfl} must be in (0, 1]: a fraction of the stable step"),
                    ));
                }
                let stable = stable_time_step(&model, cfl);
                if let Some(dt) = dt {
                    if dt > stable {
                        return Err(at(
                            "settings.dt",
                            format!(
                                "dt {dt} exceeds the stable explicit step {stable:.3e} s (cfl {cfl}); leave dt out to use it"
                            ),
                        ));
                    }
                }
                IntegratorChoice::Explicit {
                    cfl,
                    max_dt: dt.unwrap_or(f64::INFINITY),
                }
            }
            IntegratorSpec::Implicit(i) => {
                let newton =
                    newton_settings("implicit", i.tolerance, i.max_iterations, i.linear_solver)?;
                let spec = match &i.soft_contact {
                    Some(spec) => Some(spec.clone()),
                    None => (!contact_bodies.is_empty()).then(SoftContactSpec::default),
                };
                if let Some(spec) = spec {
                    model.soft_contact = Some(soft_contact(&model, &contact_bodies, &spec)?);
                    check_barrier_restitution(&model, &contact_bodies)?;
                }
                IntegratorChoice::Implicit {
                    dt: dt.ok_or_else(|| {
                        at(
                            "settings.dt",
                            "the implicit integrator needs a time step dt",
                        )
                    })?,
                    newton,
                }
            }
            IntegratorSpec::Static(st) => {
                let newton =
                    newton_settings("static", st.tolerance, st.max_iterations, st.linear_solver)?;
                if !scene.rigid_bodies.is_empty() {
                    return Err(at(
                        "rigid_bodies[0]",
                        "a static solve covers deformable bodies alone; use the implicit integrator for rigid bodies",
                    ));
                }
                if model.deformables.is_empty() {
                    return Err(at("bodies", "a static solve needs a deformable body"));
                }
                if contact_bodies.len() > 1 {
                    return Err(at(
                        "settings.integrator",
                        format!(
                            "{} deformable bodies have a contact material, and a static solve has no contact between them: use the implicit integrator",
                            contact_bodies.len()
                        ),
                    ));
                }
                IntegratorChoice::Static {
                    dt: dt.unwrap_or(1.0 / settings.frame_rate),
                    ramp: settings.duration,
                    newton,
                }
            }
        };
        if let Some(outputs) = &scene.outputs {
            model.cell_fields = outputs.cell_fields();
            model.vtu_encoding = outputs.vtu_encoding;
            model.point_fields = outputs.point_fields();
        }
        let mut probe_names: BTreeMap<&str, usize> = BTreeMap::new();
        for (i, probe) in scene.probes.iter().enumerate() {
            if let Some(first) = probe_names.insert(&probe.name, i) {
                return Err(at(
                    format!("probes[{i}].name"),
                    format!("name '{}' is already used by probes[{first}]", probe.name),
                ));
            }
            let built = probe.build::<D>(i, &names, &model)?;
            model.probes.push(built);
        }
        let render = match &scene.render {
            Some(r) => r.build(D)?,
            None => RenderOptions::default(),
        };

        let mut state = model.initial_state();
        for ((body, s), v) in model
            .deformables
            .iter()
            .zip(state.deformables.iter_mut())
            .zip(&velocities)
        {
            for (n, velocity) in s.velocities.iter_mut().enumerate() {
                for k in 0..D {
                    // Prescribed axes follow their motion from the first step on.
                    if body.constrained_axes[n] & (1 << k) == 0 {
                        velocity[k] = v[k];
                    }
                }
            }
            // Motions whose offset at t = 0 is not zero start there.
            prescribe_positions(body, s, 0.0);
        }
        if model.soft_contact.is_some() {
            if let Some((place, message)) = model.separation_error(&state) {
                return Err(at(place, message));
            }
        }
        let work = Work::of(&model, &integrator, &schedule);
        work.check(&self.limits)?;
        Ok(BuiltScene {
            model,
            state,
            integrator,
            schedule,
            render,
            work,
        })
    }
}

/// The barrier contact settings of a scene, validated: `dhat` defaults to
/// [`SoftContact::DHAT_FRACTION`] of the diagonal of the contacting bodies'
/// bounding box.
fn soft_contact<const D: usize>(
    model: &Model<D>,
    bodies: &[usize],
    spec: &SoftContactSpec,
) -> LocatedResult<SoftContact>
where
    Dim<D>: Spatial<D>,
{
    let path = "settings.integrator.implicit.soft_contact";
    if bodies.is_empty() {
        return Err(at(
            path,
            "no deformable body has a contact material: give the bodies that should touch a `contact`",
        ));
    }
    let defaults = model
        .default_soft_contact()
        .expect("the bodies have contact materials");
    let settings = SoftContact {
        dhat: spec.dhat.unwrap_or(defaults.dhat),
        stiffness: spec.stiffness,
        friction_velocity: spec
            .friction_velocity
            .unwrap_or(SoftContact::FRICTION_VELOCITY),
        friction_iterations: spec
            .friction_iterations
            .unwrap_or(SoftContact::FRICTION_ITERATIONS),
    };
    settings
        .validate()
        .map_err(|e| engine_at(path.to_string(), e))?;
    Ok(settings)
}

/// Refuses a bounce on the soft `bodies` in barrier contact and on the
/// dynamic rigid bodies that join them (as affine bodies): the barrier has
/// no coefficient of restitution, with the rigid bodies' mutual contacts too.
fn check_barrier_restitution<const D: usize>(
    model: &Model<D>,
    bodies: &[usize],
) -> LocatedResult<()>
where
    Dim<D>: Spatial<D>,
{
    for &i in bodies {
        let restitution = model.deformable_contact[i].map_or(0.0, |m| m.restitution);
        if restitution > 0.0 {
            return Err(at(
                format!("bodies[{i}].contact"),
                format!(
                    "restitution {restitution}: a barrier contact between soft surfaces does not bounce by a coefficient (the bodies' own elasticity makes them rebound, and backward Euler damps it); set restitution 0 (docs/contact.md)"
                ),
            ));
        }
    }
    for surface in model.barrier_rigid_surfaces() {
        let r = surface.rigid_body;
        let body = &model.rigid_bodies[r];
        let restitution = body
            .collider
            .as_ref()
            .map_or(0.0, |c| c.material.restitution);
        if restitution > 0.0 {
            return Err(at(
                format!("rigid_bodies[{r}].contact_material"),
                format!(
                    "restitution {restitution} on rigid body '{}': it joins the barrier contact of the soft bodies, whose contacts (with other rigid bodies too) have no coefficient of restitution; set restitution 0 (docs/contact.md)",
                    body.name
                ),
            ));
        }
    }
    Ok(())
}
