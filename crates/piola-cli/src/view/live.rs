//! `piola view SCENE.json`: the scene simulated while the page watches.
//!
//! A simulation thread owns the scene's [`Run`] and steps it a frame
//! (1 / frame_rate of simulated time) at a time, no faster than real time,
//! while running, or one frame when asked; each frame's State joins an
//! in-memory history the page plays and scrubs like a recording (the
//! oldest frames are dropped past [`HISTORY_BYTES`]). The page's commands
//! (pause, resume, step, reset, drag, release) arrive through [`Source::control`].
//!
//! A drag is a spring from a grabbed point to a target, applied before
//! every step as a force through [`Run::apply_rigid_force`] and
//! [`Run::apply_node_forces`], the calls Python's `World.apply_force` and
//! `World.apply_node_forces` make: on a rigid body, at the grabbed point,
//! `m (w^2 (target - p) - 2 w v_p)` (critically damped, m the body's mass);
//! on a deformable node, `M w^2 (target - p)` (M the body's mass; no
//! damping term, which, applied explicitly to one node's small mass,
//! would be unstable), with `w = 2 pi 2 Hz`.

use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use piola::contact::ContactPoint;
use piola::dim::{Dim, Spatial, Vector};
use piola::scene::{equal_steps, BuiltScene, Run};
use piola::world::{Model, State};
use serde::Deserialize;
use serde_json::{json, Value};

use super::drawing::{contact_rows, range_sample, Drawing};
use super::{lock, Source};

/// The history keeps the newest frames whose States fit in this many bytes.
const HISTORY_BYTES: usize = 1 << 30;
/// Angular frequency of the drag spring (rad/s): 2 Hz.
const DRAG_OMEGA: f64 = 2.0 * std::f64::consts::PI * 2.0;
/// How long a `step` or `reset` request waits for the simulation thread.
const COMMAND_TIMEOUT: Duration = Duration::from_secs(120);

#[derive(Debug, Clone, Copy)]
enum Grab<const D: usize> {
    /// A point of a rigid body, in its object space.
    Rigid {
        body: usize,
        local: Vector<D>,
    },
    Node {
        body: usize,
        node: usize,
    },
}

#[derive(Debug, Clone, Copy)]
struct Drag<const D: usize> {
    grab: Grab<D>,
    target: Vector<D>,
}

/// `POST /api/live/drag`: `{"rigid": i, "point": [x, y, z]}` grabs rigid
/// body i at a world point, `{"body": i, "node": n}` a deformable node;
/// `target` (world) is where the spring pulls. A request without a grab
/// moves the target of the current drag.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DragRequest {
    rigid: Option<usize>,
    point: Option<[f64; 3]>,
    body: Option<usize>,
    node: Option<usize>,
    target: [f64; 3],
}

struct Frame<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    state: State<D>,
    /// The impulse contacts of the frame's last step.
    contacts: Vec<ContactPoint<D>>,
    /// The frame's `stats.csv` row ([`STATS_HEADER`]).
    stats: [f64; 5],
}

/// The columns of the live `stats.csv`, a subset of a run's.
const STATS_HEADER: &str =
    "time,kinetic_energy,elastic_energy,gravitational_energy,max_penetration";

fn stats_row<const D: usize>(model: &Model<D>, state: &State<D>, max_penetration: f64) -> [f64; 5]
where
    Dim<D>: Spatial<D>,
{
    [
        state.time,
        model.kinetic_energy(state),
        model.elastic_energy(state),
        model.gravitational_energy(state),
        max_penetration,
    ]
}

struct Shared<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    history: VecDeque<Frame<D>>,
    /// Frame index of `history[0]`.
    first: usize,
    running: bool,
    /// Frames asked for by `step` and not yet simulated.
    pending: usize,
    /// The simulation thread is integrating a frame.
    busy: bool,
    reset: bool,
    drag: Option<Drag<D>>,
    /// Why the simulation stopped, if a step failed.
    error: Option<String>,
}

pub struct Live<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    model: Model<D>,
    initial: State<D>,
    drawing: Drawing<D>,
    frame_rate: f64,
    shared: Arc<(Mutex<Shared<D>>, Condvar)>,
}

impl<const D: usize> Live<D>
where
    Dim<D>: Spatial<D>,
{
    /// Starts the simulation thread, paused at frame 0 unless `running`.
    pub fn start(scene: BuiltScene<D>, running: bool) -> Result<Self, String> {
        let model = scene.model.clone();
        let initial = scene.state.clone();
        let frame_rate = scene.schedule.frame_rate;
        let drawing = Drawing::new(&model)?;
        let run = Run::new(scene).map_err(|e| e.to_string())?;
        let shared = Arc::new((
            Mutex::new(Shared {
                history: VecDeque::from([Frame {
                    stats: stats_row(&model, &initial, 0.0),
                    state: initial.clone(),
                    contacts: Vec::new(),
                }]),
                first: 0,
                running,
                pending: 0,
                busy: false,
                reset: false,
                drag: None,
                error: None,
            }),
            Condvar::new(),
        ));
        let thread_shared = shared.clone();
        let thread_initial = initial.clone();
        std::thread::Builder::new()
            .name("piola-live".into())
            .spawn(move || simulate(run, thread_initial, thread_shared, 1.0 / frame_rate))
            .map_err(|e| format!("starting the simulation thread: {e}"))?;
        Ok(Self {
            model,
            initial,
            drawing,
            frame_rate,
            shared,
        })
    }

    fn lock(&self) -> MutexGuard<'_, Shared<D>> {
        lock(&self.shared.0)
    }

    fn with_frame<T>(&self, k: usize, f: impl FnOnce(&Frame<D>) -> T) -> Result<T, String> {
        let g = self.lock();
        let last = g.first + g.history.len() - 1;
        if k < g.first {
            return Err(format!(
                "frame {k} was dropped from the live history (it keeps frames {} to {last})",
                g.first
            ));
        }
        g.history
            .get(k - g.first)
            .map(f)
            .ok_or_else(|| format!("no frame {k} yet (the last is {last})"))
    }

    fn status_of(g: &Shared<D>) -> Value {
        let last = &g.history[g.history.len() - 1];
        json!({
            "frames": g.first + g.history.len(),
            "first": g.first,
            "time": last.state.time,
            // Paused but finishing a frame still counts as running.
            "running": g.running || g.busy,
            "dragging": g.drag.is_some(),
            "error": g.error,
        })
    }

    /// Waits until `done` holds of the shared state (or the timeout passes).
    fn wait(
        &self,
        mut g: MutexGuard<'_, Shared<D>>,
        done: impl Fn(&Shared<D>) -> bool,
    ) -> Result<Value, String> {
        let deadline = Instant::now() + COMMAND_TIMEOUT;
        while !done(&g) {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err("the simulation did not finish the request in time".into());
            }
            g = self
                .shared
                .1
                .wait_timeout(g, left)
                .unwrap_or_else(|p| p.into_inner())
                .0;
        }
        Ok(Self::status_of(&g))
    }

    fn drag(&self, g: &mut Shared<D>, request: DragRequest) -> Result<(), String> {
        let lower = |v: [f64; 3]| Vector::<D>::from_fn(|i, _| v[i]);
        let target = lower(request.target);
        let state = &g.history[g.history.len() - 1].state;
        let grab = match (request.rigid, request.point, request.body, request.node) {
            (Some(r), Some(p), None, None) => {
                let body = self
                    .model
                    .rigid_bodies
                    .get(r)
                    .ok_or(format!("no rigid body {r}"))?;
                if !body.model.is_dynamic() {
                    return Err(format!(
                        "rigid body '{}' is not dynamic: it cannot be dragged",
                        body.name
                    ));
                }
                Grab::Rigid {
                    body: r,
                    local: state.rigid[r].object_point(&lower(p)),
                }
            }
            (None, None, Some(b), Some(n)) => {
                let body = self
                    .model
                    .deformables
                    .get(b)
                    .ok_or(format!("no deformable body {b}"))?;
                if n >= body.node_count() {
                    return Err(format!("body '{}' has no node {n}", body.name));
                }
                Grab::Node { body: b, node: n }
            }
            (None, None, None, None) => g
                .drag
                .as_ref()
                .ok_or(
                    "a drag without a grab (rigid and point, or body and node) and none under way",
                )?
                .grab,
            _ => return Err("a drag grabs either `rigid` at `point` or `body` at `node`".into()),
        };
        if !target.iter().all(|c| c.is_finite()) {
            return Err("drag target: not finite".into());
        }
        g.drag = Some(Drag { grab, target });
        Ok(())
    }
}

impl<const D: usize> Source for Live<D>
where
    Dim<D>: Spatial<D>,
{
    fn scene(&self) -> Value {
        self.drawing
            .scene(&self.model, &self.initial, self.frame_rate, true)
    }

    fn status(&self) -> Result<Value, String> {
        Ok(Self::status_of(&self.lock()))
    }

    fn frame(&self, k: usize) -> Result<Vec<u8>, String> {
        self.with_frame(k, |f| self.drawing.frame(&f.state))
    }

    fn field(&self, k: usize, name: &str) -> Result<Option<Vec<u8>>, String> {
        let state = self.with_frame(k, |f| f.state.clone())?;
        Ok(self.drawing.field(&self.model, &state, name))
    }

    fn range(&self, name: &str) -> Result<Option<[f64; 2]>, String> {
        let states: Vec<State<D>> = {
            let g = self.lock();
            range_sample(g.history.len())
                .into_iter()
                .map(|k| g.history[k].state.clone())
                .collect()
        };
        Ok(self.drawing.range(&self.model, &states, name))
    }

    fn contacts(&self, k: usize) -> Result<Value, String> {
        let (state, contacts) = self.with_frame(k, |f| (f.state.clone(), f.contacts.clone()))?;
        Ok(json!(contact_rows(
            &self.model,
            &state,
            contacts.into_iter()
        )))
    }

    fn stats(&self) -> Result<String, String> {
        let g = self.lock();
        let mut csv = format!("{STATS_HEADER}\n");
        for f in &g.history {
            let row: Vec<String> = f.stats.iter().map(|v| v.to_string()).collect();
            csv.push_str(&row.join(","));
            csv.push('\n');
        }
        Ok(csv)
    }

    fn files(&self) -> Option<&std::path::Path> {
        None
    }

    fn control(&self, command: &str, body: &[u8]) -> Result<Value, String> {
        let mut g = self.lock();
        let result = match command {
            "pause" => {
                // Answered once the frame under way (if any) is in the history.
                g.running = false;
                return self.wait(g, |s| !s.busy);
            }
            "resume" => {
                g.running = true;
                g.error = None;
                Ok(())
            }
            "step" => {
                g.running = false;
                g.pending += 1;
                g.error = None;
                let target = g.first + g.history.len() + 1;
                self.shared.1.notify_all();
                return self.wait(g, move |s| {
                    s.first + s.history.len() >= target || s.error.is_some()
                });
            }
            "reset" => {
                g.reset = true;
                g.pending = 0;
                self.shared.1.notify_all();
                return self.wait(g, |s| !s.reset);
            }
            "drag" => {
                let request: DragRequest =
                    serde_json::from_slice(body).map_err(|e| format!("drag request: {e}"))?;
                self.drag(&mut g, request)
            }
            "release" => {
                g.drag = None;
                Ok(())
            }
            other => Err(format!(
                "no live command '{other}' (pause, resume, step, reset, drag, release)"
            )),
        };
        self.shared.1.notify_all();
        result.map(|()| Self::status_of(&g))
    }
}

/// The simulation thread (module doc).
fn simulate<const D: usize>(
    mut run: Run<D>,
    initial: State<D>,
    shared: Arc<(Mutex<Shared<D>>, Condvar)>,
    frame_length: f64,
) where
    Dim<D>: Spatial<D>,
{
    let (mutex, wake) = &*shared;
    let guard = || lock(mutex);
    let frame_bytes = {
        let nodes: usize = initial.deformables.iter().map(|s| s.positions.len()).sum();
        let elements: usize = initial
            .deformables
            .iter()
            .map(|s| s.activations.len())
            .sum();
        (16 * D * nodes + 8 * elements + 128 * initial.rigid.len()).max(1)
    };
    let mut node_forces: Vec<Vec<Vector<D>>> = initial
        .deformables
        .iter()
        .map(|s| vec![Vector::<D>::zeros(); s.positions.len()])
        .collect();
    loop {
        let reset = {
            let mut g = guard();
            while !(g.reset || g.running || g.pending > 0) {
                g = wake.wait(g).unwrap_or_else(|p| p.into_inner());
            }
            g.busy = !g.reset;
            g.reset
        };
        if reset {
            let restarted = run.restart(&initial);
            let mut g = guard();
            g.history.clear();
            g.history.push_back(Frame {
                stats: stats_row(&run.model, &initial, 0.0),
                state: initial.clone(),
                contacts: Vec::new(),
            });
            g.first = 0;
            g.reset = false;
            g.drag = None;
            g.error = restarted.err().map(|e| e.to_string());
            wake.notify_all();
            continue;
        }
        let started = Instant::now();
        let (steps, dt) = equal_steps(frame_length, run.max_step());
        let mut failed = None;
        let mut max_penetration: f64 = 0.0;
        for _ in 0..steps {
            let drag = guard().drag;
            if let Some(drag) = drag {
                if let Err(e) = apply_drag(&mut run, &drag, &mut node_forces) {
                    failed = Some(e);
                    break;
                }
            }
            if let Err(e) = run.step(dt) {
                failed = Some(format!("t = {} s: {e}", run.state.time));
                break;
            }
            max_penetration = max_penetration.max(run.world().max_penetration());
        }
        let contacts = run.world().contacts().collect();
        let mut g = guard();
        g.pending = g.pending.saturating_sub(1);
        match failed {
            Some(e) => {
                g.error = Some(e);
                g.running = false;
                g.pending = 0;
            }
            None => {
                g.history.push_back(Frame {
                    stats: stats_row(&run.model, &run.state, max_penetration),
                    state: run.state.clone(),
                    contacts,
                });
                while g.history.len() > 1 && g.history.len() * frame_bytes > HISTORY_BYTES {
                    g.history.pop_front();
                    g.first += 1;
                }
            }
        }
        let running = g.running;
        g.busy = false;
        wake.notify_all();
        drop(g);
        // Running, a frame takes at least its simulated time.
        if running {
            let length = Duration::from_secs_f64(frame_length);
            if let Some(rest) = length.checked_sub(started.elapsed()) {
                std::thread::sleep(rest);
            }
        }
    }
}

/// Adds the drag spring's force (module doc) to the next step.
fn apply_drag<const D: usize>(
    run: &mut Run<D>,
    drag: &Drag<D>,
    node_forces: &mut [Vec<Vector<D>>],
) -> Result<(), String>
where
    Dim<D>: Spatial<D>,
{
    let w2 = DRAG_OMEGA * DRAG_OMEGA;
    match drag.grab {
        Grab::Rigid { body, local } => {
            let s = run.state.rigid[body];
            let model = &run.model.rigid_bodies[body].model;
            let p = s.world_point(&local);
            let v = s.point_velocity(model, &p);
            let force = (drag.target - p) * (model.mass * w2) - v * (2.0 * DRAG_OMEGA * model.mass);
            run.apply_rigid_force(body, &force, Some(&p))
        }
        Grab::Node { body, node } => {
            let mass: f64 = run.model.deformables[body].mass.iter().sum();
            let p = run.state.deformables[body].positions[node];
            let forces = &mut node_forces[body];
            forces.fill(Vector::<D>::zeros());
            forces[node] = (drag.target - p) * (mass * w2);
            run.apply_node_forces(body, forces)
        }
    }
    .map_err(|e| format!("drag: {e}"))
}
