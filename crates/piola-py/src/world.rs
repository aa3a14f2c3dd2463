//! `piola.World`: a Model, its State and the world stepper behind a Python
//! class. Engine errors become `ValueError` with the engine's message.

use std::path::{Path, PathBuf};

use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use piola::contact::ContactBody;
use piola::deformable::{element_outputs, ElementOutput};
use piola::io::point_field::{NodalTensors, PointField};
use piola::io::probe::probe_values;
use piola::io::series::{CellField, FrameMeasures};
use piola::recorder::checkpoint::{self, Checkpoint};
use piola::recorder::{write_pictures, Recorder};
use piola::scene::{equal_steps, FrameSchedule, Limits, SceneFile};

use crate::arrays::{assign_vector, assign_vectors, flatten, float_array, matrix, value_error};
use crate::dims::{angular_of, orientation_of, set_angular, set_orientation};
use crate::engine::Engine;
use crate::views::{element_view, node_view, ViewedBuffers};

enum AnyEngine {
    D2(Box<Engine<2>>),
    D3(Box<Engine<3>>),
}

/// Runs `$body` with `$e` bound to the engine of either dimension.
macro_rules! dispatch {
    ($engine:expr, $e:ident => $body:expr) => {
        match $engine {
            AnyEngine::D2($e) => $body,
            AnyEngine::D3($e) => $body,
        }
    };
}

/// The part every `*_view` method shares: borrow the world, record where
/// its buffers are (see `views`), look up the deformable body `$s`, and
/// hand `$world` (the owner the view keeps alive) to the view built by
/// `$view`.
macro_rules! deformable_view {
    ($slf:expr, $body:expr, |$s:ident, $world:ident| $view:expr) => {{
        let mut w = $slf.borrow_mut();
        let w = &mut *w;
        dispatch!(&w.engine, e => {
            w.views.record(&e.run.state);
            let $s = &e.run.state.deformables[e.body($body)?];
            let $world = $slf.clone().into_any();
            Ok($view)
        })
    }};
}

/// A simulated world: deformable bodies (finite elements), rigid bodies and
/// contact, stepped by the coupled world step of the engine.
///
/// Build one with `World.from_scene(path)`, `World.from_dict(scene)` or
/// `piola.Model(...).build()`. Arrays returned are fresh float64 copies of
/// the engine state, except the `*_view` methods' read-only live views;
/// `set_*` methods copy the given arrays in.
#[pyclass(module = "piola._piola", name = "World", unsendable)]
pub struct World {
    engine: AnyEngine,
    /// Where the buffers NumPy views alias are (see `views`).
    views: ViewedBuffers,
    /// Whether `run(out=...)` checks the free disk (off with `limits=False`).
    disk_limit: bool,
    /// The scene text and the path it was read as: what a pickle rebuilds
    /// the world from.
    source: (String, PathBuf),
}

/// Builds a world from scene text, parsed as if read from `origin`;
/// `limits` false lifts the work limits (`piola run --no-limits`).
fn build(text: &str, origin: &Path, limits: bool) -> PyResult<World> {
    let mut file = SceneFile::parse(text, origin).map_err(|e| value_error(e.to_string()))?;
    if !limits {
        file.limits = Limits::none();
    }
    from_file(&file)
}

/// `json.dumps(value)`; `what` names the value when it is not JSON.
fn json_text(py: Python<'_>, value: &Bound<'_, PyAny>, what: &str) -> PyResult<String> {
    py.import("json")?
        .call_method1("dumps", (value,))
        .map_err(|e| value_error(format!("{what} is not JSON: {e}")))?
        .extract()
}

fn from_file(file: &SceneFile) -> PyResult<World> {
    let engine = match file.dimension() {
        2 => {
            let built = file.build::<2>().map_err(|e| value_error(e.to_string()))?;
            AnyEngine::D2(Box::new(Engine::new(built).map_err(value_error)?))
        }
        _ => {
            let built = file.build::<3>().map_err(|e| value_error(e.to_string()))?;
            AnyEngine::D3(Box::new(Engine::new(built).map_err(value_error)?))
        }
    };
    Ok(World {
        engine,
        views: ViewedBuffers::default(),
        disk_limit: file.limits != Limits::none(),
        source: (file.text.clone(), file.path.clone()),
    })
}

/// `World.run` with outputs: frame 0 (the current state), then frame by
/// frame as `piola run` steps a scene: frame k ends at `min(k / frame_rate,
/// duration)` after the start and is integrated in the fewest equal steps
/// no longer than `dt`. The step count and the deepest penetration of the
/// frame's steps go into `stats.csv` as the CLI writes them. After a failed
/// step or callback the finished frames' outputs and `energy.svg` are
/// complete.
fn run_recorded(
    slf: &Bound<'_, World>,
    schedule: FrameSchedule,
    frames: usize,
    dt: f64,
    callback: Option<&Bound<'_, PyAny>>,
    out: &Path,
    overwrite: bool,
) -> PyResult<usize> {
    let mut recorder = {
        let w = slf.borrow();
        dispatch!(&w.engine, e => {
            if w.disk_limit {
                e.run.work.check_disk(out, frames as f64).map_err(value_error)?;
            }
            let mut recorder = Recorder::create(out, &e.run.model, overwrite).map_err(value_error)?;
            recorder.record(&e.run.model, &e.run.state, &e.run.measures()).map_err(value_error)?;
            recorder
        })
    };
    let mut steps = 0;
    let mut record_frames = || -> PyResult<()> {
        for k in 1..=frames {
            let (count, h) = equal_steps(schedule.frame_length(k), dt);
            let mut deepest = 0.0f64;
            for _ in 0..count {
                let penetration = {
                    let mut w = slf.borrow_mut();
                    let result =
                        dispatch!(&mut w.engine, e => e.step(h).map(|()| e.max_penetration()));
                    w.check_views();
                    result
                }
                .map_err(|e| {
                    // The frame before may still be in flight: wait for it.
                    let unwritten = recorder.flush().err().map(|w| format!("; {w}"));
                    value_error(format!(
                        "frame {k}: {e}{} (outputs up to frame {} in {} are complete)",
                        unwritten.unwrap_or_default(),
                        recorder.frame_count() - 1,
                        out.display()
                    ))
                })?;
                deepest = deepest.max(penetration);
                steps += 1;
                if let Some(cb) = callback {
                    cb.call1((slf,))?;
                }
            }
            let w = slf.borrow();
            dispatch!(&w.engine, e => recorder.record(&e.run.model, &e.run.state, &FrameMeasures {
                steps,
                max_penetration: deepest,
                reactions: e.run.world().reactions(),
            }))
            .map_err(value_error)?;
        }
        Ok(())
    };
    let result = record_frames();
    // The energy plot of the frames written, also when a frame failed.
    let plotted = recorder.finish().map_err(value_error);
    result.and(plotted).map(|()| steps)
}

impl World {
    /// Aborts if a call moved a buffer that views alias (see `views`).
    fn check_views(&self) {
        dispatch!(&self.engine, e => self.views.check(&e.run.state));
    }
}

#[pymethods]
impl World {
    /// Loads a scene file (the JSON format of docs/scene-format.md);
    /// relative paths in it resolve against the file's directory. A scene
    /// whose estimated work exceeds the limits (memory, steps, frames) is
    /// refused unless `limits=False`.
    #[staticmethod]
    #[pyo3(signature = (path, limits=true))]
    fn from_scene(path: PathBuf, limits: bool) -> PyResult<World> {
        let mut file = SceneFile::load(&path).map_err(|e| value_error(e.to_string()))?;
        if !limits {
            file.limits = Limits::none();
        }
        from_file(&file)
    }

    /// Builds a scene given as a dict of the scene-file schema (serialised
    /// with `json`); relative paths in it resolve against the current
    /// directory; `limits` as in `from_scene`.
    #[staticmethod]
    #[pyo3(signature = (scene, limits=true))]
    fn from_dict(py: Python<'_>, scene: &Bound<'_, PyDict>, limits: bool) -> PyResult<World> {
        build(
            &json_text(py, scene.as_any(), "the scene dict")?,
            Path::new("<dict>"),
            limits,
        )
    }

    /// `World(model)`: the world of a `piola.Model` (or any object whose
    /// `to_dict()` is a scene dict), as `model.build()` makes it.
    #[new]
    fn new(py: Python<'_>, model: &Bound<'_, PyAny>) -> PyResult<World> {
        if !model.hasattr("to_dict")? {
            return Err(value_error(
                "World(model) takes a piola.Model (use World.from_scene or World.from_dict for scenes)",
            ));
        }
        let scene = model.call_method0("to_dict")?;
        build(
            &json_text(py, &scene, "the model's scene")?,
            Path::new("<model>"),
            true,
        )
    }

    /// Used by `piola.Model.build`: the model's scene as JSON.
    #[staticmethod]
    fn _from_model(scene_json: &str) -> PyResult<World> {
        build(scene_json, Path::new("<model>"), true)
    }

    /// 2 or 3.
    #[getter]
    fn dimension(&self) -> usize {
        match self.engine {
            AnyEngine::D2(_) => 2,
            AnyEngine::D3(_) => 3,
        }
    }

    /// Simulated time (s). Setting it moves the clock of the scripted
    /// motions, loads and activations; the state is left as it is.
    #[getter]
    fn time(&self) -> f64 {
        dispatch!(&self.engine, e => e.run.state.time)
    }

    #[setter]
    fn set_time(&mut self, time: f64) -> PyResult<()> {
        if !time.is_finite() {
            return Err(value_error(format!("time {time} must be finite")));
        }
        dispatch!(&mut self.engine, e => e.run.state.time = time);
        Ok(())
    }

    /// Back to the state the world was built with, at time 0, as if new:
    /// contact memory and pending forces are dropped. Views stay valid.
    fn reset(&mut self) -> PyResult<()> {
        let result = dispatch!(&mut self.engine, e => e.reset().map_err(value_error));
        self.check_views();
        result
    }

    /// Adds a force (D,) on a rigid body to the next step, which applies
    /// and clears it: through the centre of mass, or at the world `point`
    /// (D,) with its torque `(point - x) x force`.
    #[pyo3(signature = (body, force, point=None))]
    fn apply_force(
        &mut self,
        py: Python<'_>,
        body: &Bound<'_, PyAny>,
        force: &Bound<'_, PyAny>,
        point: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        dispatch!(&mut self.engine, e => {
            let i = e.rigid(body)?;
            let mut f = piola::dim::Vector::zeros();
            assign_vector(py, force, &mut f, "force")?;
            let p = match point {
                Some(obj) => {
                    let mut p = piola::dim::Vector::zeros();
                    assign_vector(py, obj, &mut p, "point")?;
                    Some(p)
                }
                None => None,
            };
            e.run.apply_rigid_force(i, &f, p.as_ref()).map_err(|err| value_error(err.to_string()))
        })
    }

    /// Adds a torque (world axes: (1,) in 2D, (3,) in 3D) on a rigid body
    /// to the next step, which applies and clears it.
    fn apply_torque(
        &mut self,
        py: Python<'_>,
        body: &Bound<'_, PyAny>,
        torque: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        dispatch!(&mut self.engine, e => {
            let i = e.rigid(body)?;
            let values = float_array(py, torque, "torque")?;
            e.apply_torque(i, values.as_slice()?).map_err(value_error)
        })
    }

    /// Adds forces (n, D), one per node, on a deformable body to the next
    /// step, which applies them (constant over its explicit sub-steps) and
    /// clears them. Prescribed axes ignore them.
    fn apply_node_forces(
        &mut self,
        py: Python<'_>,
        body: &Bound<'_, PyAny>,
        forces: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        dispatch!(&mut self.engine, e => {
            let i = e.body(body)?;
            let mut f = vec![piola::dim::Vector::zeros(); e.run.model.deformables[i].node_count()];
            assign_vectors(py, forces, &mut f, "forces")?;
            e.run.apply_node_forces(i, &f).map_err(|err| value_error(err.to_string()))
        })
    }

    /// The scene's `settings.duration` (s), the default of `run`.
    #[getter]
    fn duration(&self) -> f64 {
        dispatch!(&self.engine, e => e.run.schedule.duration)
    }

    /// The default step of `step` and `run` (s): the scene's `dt` with the
    /// implicit integrator, the stable CFL step (at most `dt`) with the
    /// explicit one.
    #[getter]
    fn default_dt(&self) -> f64 {
        dispatch!(&self.engine, e => e.default_dt())
    }

    /// Names of the deformable bodies, in index order.
    #[getter]
    fn bodies(&self) -> Vec<String> {
        dispatch!(&self.engine, e => e.run.model.deformables.iter().map(|b| b.name.clone()).collect())
    }

    /// Names of the rigid bodies, in index order.
    #[getter]
    fn rigid_bodies(&self) -> Vec<String> {
        dispatch!(&self.engine, e => e.run.model.rigid_bodies.iter().map(|b| b.name.clone()).collect())
    }

    /// Advances the world by one step of `dt` seconds (default
    /// `default_dt`). A failed step leaves the state unchanged and raises
    /// ValueError.
    #[pyo3(signature = (dt=None))]
    fn step(&mut self, dt: Option<f64>) -> PyResult<()> {
        let result = dispatch!(&mut self.engine, e => {
            let dt = dt.unwrap_or_else(|| e.default_dt());
            e.step(dt).map_err(value_error)
        });
        self.check_views();
        result
    }

    /// Advances the world by `duration` seconds (default: the scene's) in
    /// equal steps no longer than `dt` (default `default_dt`), calling
    /// `callback(world)` after each step. Returns the number of steps.
    ///
    /// With `out`, writes the outputs of `piola run` into that directory
    /// (`scene.pvd` + `frames/*.vtu`, `stats.csv`, `rigid.csv`,
    /// `frames.bin`, `energy.svg`; with `render` also `preview.png` and
    /// `preview.gif`), stepping frame by frame as `piola run` does: frame 0
    /// is the current state, frame k ends `min(k / frame_rate, duration)`
    /// after it, in the fewest equal steps no longer than `dt`. `frames`
    /// stops after that many frames (`piola run --frames`). A directory
    /// that holds another run's outputs is refused unless `overwrite`
    /// (`--overwrite`), and one that another run is writing is refused.
    #[pyo3(signature = (duration=None, dt=None, callback=None, out=None, frames=None, render=false, overwrite=false))]
    #[allow(clippy::too_many_arguments)]
    fn run(
        slf: &Bound<'_, Self>,
        duration: Option<f64>,
        dt: Option<f64>,
        callback: Option<Bound<'_, PyAny>>,
        out: Option<PathBuf>,
        frames: Option<usize>,
        render: bool,
        overwrite: bool,
    ) -> PyResult<usize> {
        let (duration, dt, frame_rate) = {
            let w = slf.borrow();
            dispatch!(&w.engine, e => (
                duration.unwrap_or(e.run.schedule.duration),
                dt.unwrap_or_else(|| e.default_dt()),
                e.run.schedule.frame_rate,
            ))
        };
        if !(duration.is_finite() && duration > 0.0) {
            return Err(value_error(format!(
                "duration {duration} must be a positive number of seconds"
            )));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(value_error(format!(
                "time step {dt} must be a positive finite number of seconds"
            )));
        }
        let Some(out) = out else {
            if frames.is_some() || render || overwrite {
                return Err(value_error(
                    "frames, render and overwrite belong to a run with outputs: give out, the output directory",
                ));
            }
            let (steps, h) = equal_steps(duration, dt);
            for _ in 0..steps {
                slf.borrow_mut().step(Some(h))?;
                if let Some(cb) = &callback {
                    cb.call1((slf,))?;
                }
            }
            return Ok(steps);
        };
        if frames == Some(0) {
            return Err(value_error("frames must be at least 1"));
        }
        let schedule = FrameSchedule::new(duration, frame_rate);
        let total = frames.map_or(schedule.frame_count(), |n| n.min(schedule.frame_count()));
        let steps = run_recorded(slf, schedule, total, dt, callback.as_ref(), &out, overwrite)?;
        if render {
            let w = slf.borrow();
            dispatch!(&w.engine, e => write_pictures(&out, &e.run.model, &e.render, frame_rate))
                .map_err(value_error)?;
        }
        Ok(steps)
    }

    /// Output frames per second of `run(out=...)`: the scene's
    /// `settings.frame_rate`.
    #[getter]
    fn frame_rate(&self) -> f64 {
        dispatch!(&self.engine, e => e.run.schedule.frame_rate)
    }

    /// Current node positions of a deformable body (index or name), (n, D).
    fn positions<'py>(
        &self,
        py: Python<'py>,
        body: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        dispatch!(&self.engine, e => {
            let s = &e.run.state.deformables[e.body(body)?];
            matrix(py, flatten(&s.positions), s.positions.len(), e.run.model.gravity.len())
        })
    }

    /// A per-element array of a deformable body (index or name) at the
    /// current state, as the frames write it: "J", "von_mises" and
    /// "activation" (m,), "principal_stresses" (m, 3), or the 3 x 3 tensors
    /// "cauchy_stress", "second_piola_stress", "green_strain",
    /// "small_strain", "deformation_gradient" (m, 3, 3; 2D padded).
    fn cell_field<'py>(
        &self,
        py: Python<'py>,
        body: &Bound<'py, PyAny>,
        name: &str,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        dispatch!(&self.engine, e => {
            let b = e.body(body)?;
            let (model, s) = (&e.run.model.deformables[b], &e.run.state.deformables[b]);
            let outputs = element_outputs(model, &s.positions, &s.activations);
            let m = outputs.len();
            let scalar = |f: fn(&ElementOutput<_>) -> f64| {
                PyArray1::from_vec(py, outputs.iter().map(f).collect()).reshape(vec![m])
            };
            match name {
                "J" => scalar(|o| o.volume_ratio),
                "von_mises" => scalar(|o| o.von_mises),
                "activation" => PyArray1::from_slice(py, &s.activations).reshape(vec![m]),
                _ => {
                    let field = CellField::from_name(name).ok_or_else(|| {
                        let names: Vec<&str> = CellField::ALL.iter().map(|f| f.name()).collect();
                        value_error(format!(
                            "cell_field: no field '{name}'; the fields are J, von_mises, activation, {}",
                            names.join(", ")
                        ))
                    })?;
                    let k = field.components();
                    let values: Vec<f64> = outputs
                        .iter()
                        .flat_map(|o| field.value(o).into_iter().take(k))
                        .collect();
                    let shape = if k == 9 { vec![m, 3, 3] } else { vec![m, 3] };
                    PyArray1::from_vec(py, values).reshape(shape)
                }
            }
        })
    }

    /// A per-node array of a deformable body (index or name) at the
    /// current state, as the frames' point arrays: von Mises or a cell
    /// field made nodal, named `"{field}_volume_average"` or
    /// `"{field}_l2_projection"` (e.g. "von_mises_l2_projection" (n,),
    /// "principal_stresses_volume_average" (n, 3),
    /// "cauchy_stress_l2_projection" (n, 3, 3)).
    fn point_field<'py>(
        &self,
        py: Python<'py>,
        body: &Bound<'py, PyAny>,
        name: &str,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let field = PointField::from_name(name).ok_or_else(|| {
            let names: Vec<&str> = PointField::all().map(PointField::name).collect();
            value_error(format!(
                "point_field: no field '{name}'; the fields are {}",
                names.join(", ")
            ))
        })?;
        dispatch!(&self.engine, e => {
            let b = e.body(body)?;
            let (model, s) = (&e.run.model.deformables[b], &e.run.state.deformables[b]);
            let values = NodalTensors::new(model, s).values(field);
            let (n, k) = (values.len(), field.quantity.components());
            let flat: Vec<f64> = values.iter().flat_map(|v| v[..k].to_vec()).collect();
            let shape = match k {
                1 => vec![n],
                3 => vec![n, 3],
                _ => vec![n, 3, 3],
            };
            PyArray1::from_vec(py, flat).reshape(shape)
        })
    }

    /// The named sets of a deformable body's mesh file (Gmsh physical
    /// groups): a dict by name of dicts `dimension`, `nodes` (k,),
    /// `facets` (f, D) and `elements` (e,), node and element indices.
    fn sets<'py>(&self, py: Python<'py>, body: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
        dispatch!(&self.engine, e => {
            let mesh = &e.run.model.deformables[e.body(body)?].mesh;
            let d = e.run.model.gravity.len();
            let out = PyDict::new(py);
            for set in &mesh.sets {
                let item = PyDict::new(py);
                item.set_item("dimension", set.dimension)?;
                item.set_item("nodes", PyArray1::from_slice(py, &set.nodes))?;
                item.set_item(
                    "facets",
                    PyArray1::from_slice(py, &set.facets).reshape(vec![set.facets.len() / d, d])?,
                )?;
                item.set_item("elements", PyArray1::from_slice(py, &set.elements))?;
                out.set_item(&set.name, item)?;
            }
            Ok(out)
        })
    }

    /// A read-only view of the node positions of a deformable body, (n, D):
    /// the engine's own memory, no copy, showing the current state after
    /// every step (`numpy.array(view)` keeps a snapshot). It keeps the world
    /// alive.
    fn positions_view<'py>(
        slf: &Bound<'py, Self>,
        body: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        deformable_view!(slf, body, |s, world| node_view(&s.positions, world))
    }

    /// A read-only view of the node velocities of a deformable body, (n,
    /// D), as `positions_view`.
    fn velocities_view<'py>(
        slf: &Bound<'py, Self>,
        body: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        deformable_view!(slf, body, |s, world| node_view(&s.velocities, world))
    }

    /// A read-only view of the activation per element of a deformable
    /// body, (m,), as `positions_view`.
    fn activations_view<'py>(
        slf: &Bound<'py, Self>,
        body: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        deformable_view!(slf, body, |s, world| element_view(&s.activations, world))
    }

    /// Node velocities of a deformable body, (n, D).
    fn velocities<'py>(
        &self,
        py: Python<'py>,
        body: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        dispatch!(&self.engine, e => {
            let s = &e.run.state.deformables[e.body(body)?];
            matrix(py, flatten(&s.velocities), s.velocities.len(), e.run.model.gravity.len())
        })
    }

    /// Rest positions of a deformable body (the placed mesh), (n, D).
    fn rest_positions<'py>(
        &self,
        py: Python<'py>,
        body: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        dispatch!(&self.engine, e => {
            let m = &e.run.model.deformables[e.body(body)?].mesh;
            matrix(py, flatten(&m.positions), m.positions.len(), e.run.model.gravity.len())
        })
    }

    /// Element node indices of a deformable body, (m, D + 1) int64.
    fn elements<'py>(
        &self,
        py: Python<'py>,
        body: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<i64>>> {
        dispatch!(&self.engine, e => {
            let m = &e.run.model.deformables[e.body(body)?].mesh;
            let values: Vec<i64> = m.elements.iter().map(|&n| i64::from(n)).collect();
            let rows = m.element_count();
            PyArray1::from_vec(py, values).reshape(vec![rows, e.run.model.gravity.len() + 1])
        })
    }

    /// Lumped node masses of a deformable body, (n,).
    fn masses<'py>(
        &self,
        py: Python<'py>,
        body: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        dispatch!(&self.engine, e => Ok(PyArray1::from_vec(py, e.run.model.deformables[e.body(body)?].mass.clone())))
    }

    /// Muscle activation per element of a deformable body, (m,).
    fn activations<'py>(
        &self,
        py: Python<'py>,
        body: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        dispatch!(&self.engine, e => Ok(PyArray1::from_vec(py, e.run.state.deformables[e.body(body)?].activations.clone())))
    }

    /// Overwrites the node positions of a deformable body, (n, D).
    fn set_positions(
        &mut self,
        py: Python<'_>,
        body: &Bound<'_, PyAny>,
        positions: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        dispatch!(&mut self.engine, e => {
            let i = e.body(body)?;
            assign_vectors(py, positions, &mut e.run.state.deformables[i].positions, "positions")
        })
    }

    /// Overwrites the node velocities of a deformable body, (n, D).
    fn set_velocities(
        &mut self,
        py: Python<'_>,
        body: &Bound<'_, PyAny>,
        velocities: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        dispatch!(&mut self.engine, e => {
            let i = e.body(body)?;
            assign_vectors(py, velocities, &mut e.run.state.deformables[i].velocities, "velocities")
        })
    }

    /// Overwrites the activation per element, (m,), levels in [0, 1]. A
    /// scripted activation (the scene's `activation`) overrides it at the
    /// next step.
    fn set_activations(
        &mut self,
        py: Python<'_>,
        body: &Bound<'_, PyAny>,
        activations: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        dispatch!(&mut self.engine, e => {
            let i = e.body(body)?;
            let array = float_array(py, activations, "activations")?;
            let target = &mut e.run.state.deformables[i].activations;
            if array.shape() != [target.len()] {
                return Err(value_error(format!(
                    "activations: shape {:?}, expected ({},)",
                    array.shape(),
                    target.len()
                )));
            }
            let values = array.as_slice()?;
            if let Some(bad) = values.iter().find(|a| !(0.0..=1.0).contains(*a)) {
                return Err(value_error(format!("activations: level {bad} is outside [0, 1]")));
            }
            target.copy_from_slice(values);
            Ok(())
        })
    }

    /// Mass of a rigid body (kg; kg/m in 2D): infinite for static and
    /// kinematic bodies.
    fn rigid_mass(&self, body: &Bound<'_, PyAny>) -> PyResult<f64> {
        dispatch!(&self.engine, e => Ok(e.run.model.rigid_bodies[e.rigid(body)?].model.mass))
    }

    /// Position of a rigid body's centre of mass, (D,).
    fn rigid_position<'py>(
        &self,
        py: Python<'py>,
        body: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        dispatch!(&self.engine, e => Ok(PyArray1::from_slice(py, e.run.state.rigid[e.rigid(body)?].position.as_slice())))
    }

    /// Orientation of a rigid body: `[angle]` (rad) in 2D, the unit
    /// quaternion `[w, x, y, z]` in 3D.
    fn rigid_orientation<'py>(
        &self,
        py: Python<'py>,
        body: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        dispatch!(&self.engine, e => {
            let s = &e.run.state.rigid[e.rigid(body)?];
            Ok(PyArray1::from_vec(py, orientation_of(s)))
        })
    }

    /// Velocity of a rigid body's centre of mass, (D,).
    fn rigid_velocity<'py>(
        &self,
        py: Python<'py>,
        body: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        dispatch!(&self.engine, e => Ok(PyArray1::from_slice(py, e.run.state.rigid[e.rigid(body)?].velocity.as_slice())))
    }

    /// World angular momentum of a rigid body about its centre of mass:
    /// (1,) in 2D, (3,) in 3D.
    fn rigid_angular_momentum<'py>(
        &self,
        py: Python<'py>,
        body: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        dispatch!(&self.engine, e => {
            let s = &e.run.state.rigid[e.rigid(body)?];
            Ok(PyArray1::from_vec(py, angular_of(s)))
        })
    }

    /// Sets the pose of a rigid body: position (D,) and optionally the
    /// orientation (`[angle]` in 2D, `[w, x, y, z]` in 3D, normalised).
    #[pyo3(signature = (body, position, orientation=None))]
    fn set_rigid_pose(
        &mut self,
        py: Python<'_>,
        body: &Bound<'_, PyAny>,
        position: &Bound<'_, PyAny>,
        orientation: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        dispatch!(&mut self.engine, e => {
            let i = e.rigid(body)?;
            let mut next = e.run.state.rigid[i];
            assign_vector(py, position, &mut next.position, "position")?;
            if let Some(o) = orientation {
                let values = float_array(py, o, "orientation")?;
                if !set_orientation(&mut next, values.as_slice()?) {
                    return Err(value_error("orientation: [angle] in 2D, a non-zero [w, x, y, z] in 3D"));
                }
            }
            e.run.state.rigid[i] = next;
            Ok(())
        })
    }

    /// Sets the velocity (D,) and optionally the angular momentum of a rigid body.
    #[pyo3(signature = (body, velocity, angular_momentum=None))]
    fn set_rigid_velocity(
        &mut self,
        py: Python<'_>,
        body: &Bound<'_, PyAny>,
        velocity: &Bound<'_, PyAny>,
        angular_momentum: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        dispatch!(&mut self.engine, e => {
            let i = e.rigid(body)?;
            let mut next = e.run.state.rigid[i];
            assign_vector(py, velocity, &mut next.velocity, "velocity")?;
            if let Some(o) = angular_momentum {
                let values = float_array(py, o, "angular_momentum")?;
                if !set_angular(&mut next, values.as_slice()?) {
                    return Err(value_error("angular_momentum: 1 component in 2D, 3 in 3D"));
                }
            }
            e.run.state.rigid[i] = next;
            Ok(())
        })
    }

    /// Kinetic energy of every node and dynamic rigid body (J; J/m in 2D).
    fn kinetic_energy(&self) -> f64 {
        dispatch!(&self.engine, e => e.run.model.kinetic_energy(&e.run.state))
    }

    /// Elastic (passive strain) energy of all deformable bodies.
    fn elastic_energy(&self) -> f64 {
        dispatch!(&self.engine, e => e.run.model.elastic_energy(&e.run.state))
    }

    /// The muscle fibers' active energy (negative as active fibers shorten).
    fn active_energy(&self) -> f64 {
        dispatch!(&self.engine, e => e.run.model.active_energy(&e.run.state))
    }

    /// Gravitational potential energy `-sum m g . x`.
    fn gravitational_energy(&self) -> f64 {
        dispatch!(&self.engine, e => e.run.model.gravitational_energy(&e.run.state))
    }

    /// Total linear momentum, (D,).
    fn linear_momentum<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        dispatch!(&self.engine, e => PyArray1::from_slice(py, e.run.model.linear_momentum(&e.run.state).as_slice()))
    }

    /// Total angular momentum about the origin: (1,) = (L_z) in 2D,
    /// (3,) in 3D.
    fn angular_momentum<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        dispatch!(&self.engine, e => PyArray1::from_vec(py, e.run.model.angular_momentum(&e.run.state)))
    }

    /// The contacts of the last step, one dict each: `kind` ("rigid" or
    /// "node"), `a` (rigid index, or deformable body index with `node`),
    /// `b` (the rigid body touched), `point`, `normal` (outward of b),
    /// `gap` (negative: penetration) and `impulse` (on a).
    fn contacts<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        dispatch!(&self.engine, e => {
            e.run.world().contacts().map(|c| {
                let d = PyDict::new(py);
                match c.a {
                    ContactBody::Rigid(i) => {
                        d.set_item("kind", "rigid")?;
                        d.set_item("a", i)?;
                    }
                    ContactBody::Node { body, node } => {
                        d.set_item("kind", "node")?;
                        d.set_item("a", body)?;
                        d.set_item("node", node)?;
                    }
                }
                d.set_item("b", c.b)?;
                d.set_item("point", PyArray1::from_slice(py, c.point.as_slice()))?;
                d.set_item("normal", PyArray1::from_slice(py, c.normal.as_slice()))?;
                d.set_item("gap", c.gap)?;
                d.set_item("impulse", PyArray1::from_slice(py, c.impulse.as_slice()))?;
                Ok(d)
            }).collect()
        })
    }

    /// The reaction of each constraint of each deformable body at the end
    /// of the last step, one dict each: `body` (name), `constraint` (its
    /// index in the scene's `constraints`), `force` (D,) that the constraint
    /// exerts on the body, `moment` about the scene constraint's
    /// `moment_about` point (default the origin) ((1,) in 2D, (3,) in
    /// 3D). Empty before the first step and for explicit integration.
    fn reactions<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let dimension = self.dimension();
        dispatch!(&self.engine, e => {
            let Some(reactions) = e.run.world().reactions() else {
                return Ok(Vec::new());
            };
            let mut out = Vec::new();
            for (body, sets) in e.run.model.deformables.iter().zip(reactions) {
                for (k, r) in sets.iter().enumerate() {
                    let d = PyDict::new(py);
                    d.set_item("body", &body.name)?;
                    d.set_item("constraint", k)?;
                    d.set_item("force", PyArray1::from_slice(py, &r.force[..dimension]))?;
                    let moment = if dimension == 2 { &r.moment[2..] } else { &r.moment[..] };
                    d.set_item("moment", PyArray1::from_slice(py, moment))?;
                    out.push(d);
                }
            }
            Ok(out)
        })
    }

    /// The scene's probes now, by name: each a 1-D array of its field's
    /// components in the order of `probes.csv` (x, y, z for vectors, row
    /// by row xx ... zz for tensors, padded to 3D in 2D; one value for
    /// scalars). Empty for a scene without probes.
    fn probes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        dispatch!(&self.engine, e => {
            for (probe, value) in e.run.model.probes.iter().zip(probe_values(&e.run.model, &e.run.state)) {
                out.set_item(&probe.name, PyArray1::from_vec(py, value))?;
            }
        });
        Ok(out)
    }

    /// Pairs of surface faces of the deformable bodies with contact (and,
    /// with barrier contact, of the rigid bodies and obstacles in it) that
    /// intersect now: the independent check of contact, 0 when nothing
    /// passes through anything.
    fn surface_intersections(&self) -> usize {
        dispatch!(&self.engine, e => e.run.model.surface_intersections(&e.run.state))
    }

    /// The Newton solves of the last implicit or static step, one dict per
    /// group of bodies solved together: `iterations`, `relative_residual`,
    /// `converged`, `factorisations` (or multigrid setups), `cg_iterations`
    /// (of the linear solves), `contact_pairs` (surface pairs within the
    /// barrier's reach), `barrier_stiffness` and `friction_updates`.
    /// Empty before the first step and for explicit integration.
    fn newton_reports<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        dispatch!(&self.engine, e => {
            e.run.world().newton_reports().iter().map(|r| {
                let d = PyDict::new(py);
                d.set_item("iterations", r.iterations)?;
                d.set_item("relative_residual", r.relative_residual)?;
                d.set_item("converged", r.converged)?;
                d.set_item("factorisations", r.factorisations)?;
                d.set_item("cg_iterations", r.cg_iterations)?;
                d.set_item("contact_pairs", r.contact_pairs)?;
                d.set_item("barrier_stiffness", r.barrier_stiffness)?;
                d.set_item("friction_updates", r.friction_updates)?;
                Ok(d)
            }).collect()
        })
    }

    /// Largest penetration depth found at the start of the last step (m).
    fn max_penetration(&self) -> f64 {
        dispatch!(&self.engine, e => e.max_penetration())
    }

    /// The whole State (time, nodes, activations, rigid bodies) and the
    /// contact warm start as bytes, every float exact: the bytes of a `piola
    /// run` checkpoint, so `restore_state` continues bitwise identically,
    /// in contact too.
    fn save_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let mut bytes = Vec::new();
        dispatch!(&self.engine, e => checkpoint::write(
            &mut bytes,
            &Checkpoint {
                frame: e.run.frame,
                steps: e.run.steps,
                state: e.run.state.clone(),
                contact: e.run.world().contact_carry(),
            },
            &e.run.model,
        ))
        .expect("writing to memory cannot fail");
        PyBytes::new(py, &bytes)
    }

    /// Restores the bytes of `save_state` of a world of the same shape.
    fn restore_state(&mut self, state: &[u8]) -> PyResult<()> {
        dispatch!(&mut self.engine, e => {
            let saved = checkpoint::read(&mut &state[..], &e.run.model)
                .map_err(|m| value_error(format!("state bytes: {m}")))?;
            e.run.resume_at(saved.state, saved.contact, saved.frame, saved.steps);
            Ok::<(), PyErr>(())
        })?;
        self.check_views();
        Ok(())
    }

    /// Pickling (and `copy.deepcopy`): the scene text, the path it was
    /// read as, whether the limits apply, and `save_state()`. Unpickling
    /// rebuilds the scene (its mesh files must be at the same paths) and
    /// restores the state, so the copy continues bitwise as the original.
    /// Forces applied but not yet stepped are not kept.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let py = slf.py();
        let unpickle = py.get_type::<World>().getattr("_unpickle")?;
        let state = slf.borrow().save_state(py);
        let w = slf.borrow();
        let (text, origin) = &w.source;
        let args = (text.as_str(), origin.clone(), w.disk_limit, state).into_pyobject(py)?;
        Ok((unpickle, args.into_any()))
    }

    /// The inverse of `__reduce__`.
    #[staticmethod]
    fn _unpickle(text: &str, origin: PathBuf, limits: bool, state: &[u8]) -> PyResult<World> {
        let mut world = build(text, &origin, limits)?;
        world.restore_state(state)?;
        Ok(world)
    }

    fn __repr__(&self) -> String {
        dispatch!(&self.engine, e => format!(
            "World({}D, t = {} s, {} deformable and {} rigid bodies)",
            e.run.model.gravity.len(),
            e.run.state.time,
            e.run.model.deformables.len(),
            e.run.model.rigid_bodies.len()
        ))
    }
}
