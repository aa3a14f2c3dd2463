"""Type stubs of the native module ``piola._piola`` (the ``World`` class)."""

from os import PathLike
from typing import Any, Callable

import numpy as np
import numpy.typing as npt

__version__: str

F64Array = npt.NDArray[np.float64]
Body = int | str

class World:
    """A simulated world: deformable bodies, rigid bodies and contact.

    Arrays returned are fresh float64 copies; ``set_*`` copy arrays in.
    Engine errors raise ValueError with the engine's message.
    """

    def __init__(self, model: Any) -> None:
        """The world of a piola.Model, as model.build() makes it."""
    @staticmethod
    def from_scene(path: str | PathLike[str], limits: bool = True) -> World:
        """Loads a JSON scene file; relative paths resolve against its directory.

        A scene whose estimated work (memory, steps, frames; ``run(out=...)``
        also free disk) exceeds the limits is refused unless ``limits=False``."""
    @staticmethod
    def from_dict(scene: dict[str, Any], limits: bool = True) -> World:
        """Builds a scene dict (scene-file schema); relative paths resolve against the current directory; ``limits`` as in ``from_scene``."""
    @staticmethod
    def _from_model(scene_json: str) -> World: ...
    @property
    def dimension(self) -> int:
        """2 or 3."""
    @property
    def time(self) -> float:
        """Simulated time (s)."""
    @time.setter
    def time(self, time: float) -> None:
        """Moves the clock of scripted motions, loads and activations; the state is left as it is."""
    def reset(self) -> None:
        """Back to the state the world was built with, at time 0, as if new (contact memory and pending forces dropped)."""
    @property
    def duration(self) -> float:
        """The scene's settings.duration (s), the default of run()."""
    @property
    def default_dt(self) -> float:
        """Default step (s): the implicit dt, or the explicit CFL step (at most dt)."""
    @property
    def frame_rate(self) -> float:
        """Output frames per second of run(out=...): the scene's settings.frame_rate."""
    @property
    def bodies(self) -> list[str]:
        """Deformable body names in index order."""
    @property
    def rigid_bodies(self) -> list[str]:
        """Rigid body names in index order."""
    def step(self, dt: float | None = None) -> None:
        """One world step; a failed step leaves the state unchanged and raises ValueError."""
    def run(
        self,
        duration: float | None = None,
        dt: float | None = None,
        callback: Callable[[World], object] | None = None,
        out: str | PathLike[str] | None = None,
        frames: int | None = None,
        render: bool = False,
        overwrite: bool = False,
    ) -> int:
        """Equal steps no longer than dt covering duration; callback(world) after each. Returns the step count.

        With ``out``: the outputs of ``piola run`` in that directory (scene.pvd +
        frames/*.vtu, stats.csv, rigid.csv, frames.bin, energy.svg; with ``render``
        preview.png and preview.gif), stepped frame by frame as ``piola run`` does
        (frame k ends min(k / frame_rate, duration) after the start); ``frames``
        stops after that many frames. A directory holding another run's outputs
        is refused unless ``overwrite``; one another run is writing is refused."""
    def positions(self, body: Body) -> F64Array:
        """Node positions, shape (n, D)."""
    def velocities(self, body: Body) -> F64Array:
        """Node velocities, shape (n, D)."""
    def positions_view(self, body: Body) -> F64Array:
        """Read-only live view of the node positions, shape (n, D): the
        engine's memory, no copy; it shows the state after every step and
        keeps the world alive. ``numpy.array(view)`` takes a snapshot."""
    def velocities_view(self, body: Body) -> F64Array:
        """Read-only live view of the node velocities, shape (n, D)."""
    def activations_view(self, body: Body) -> F64Array:
        """Read-only live view of the activation per element, shape (m,)."""
    def rest_positions(self, body: Body) -> F64Array:
        """Rest positions of the placed mesh, shape (n, D)."""
    def elements(self, body: Body) -> npt.NDArray[np.int64]:
        """Element node indices, shape (m, D + 1)."""
    def masses(self, body: Body) -> F64Array:
        """Lumped node masses, shape (n,)."""
    def activations(self, body: Body) -> F64Array:
        """Muscle activation per element, shape (m,)."""
    def set_positions(self, body: Body, positions: npt.ArrayLike) -> None:
        """Overwrites node positions, shape (n, D)."""
    def set_velocities(self, body: Body, velocities: npt.ArrayLike) -> None:
        """Overwrites node velocities, shape (n, D)."""
    def set_activations(self, body: Body, activations: npt.ArrayLike) -> None:
        """Overwrites activations, shape (m,), levels in [0, 1]."""
    def rigid_mass(self, body: Body) -> float:
        """Mass of a rigid body; infinite for static and kinematic bodies."""
    def rigid_position(self, body: Body) -> F64Array:
        """Centre of mass, shape (D,)."""
    def rigid_orientation(self, body: Body) -> F64Array:
        """[angle] in 2D, unit quaternion [w, x, y, z] in 3D."""
    def rigid_velocity(self, body: Body) -> F64Array:
        """Centre-of-mass velocity, shape (D,)."""
    def rigid_angular_momentum(self, body: Body) -> F64Array:
        """Angular momentum about the centre of mass: (1,) in 2D, (3,) in 3D."""
    def set_rigid_pose(
        self, body: Body, position: npt.ArrayLike, orientation: npt.ArrayLike | None = None
    ) -> None:
        """Sets the position (D,) and optionally the orientation ((1,) angle in 2D, (4,) quaternion w, x, y, z in 3D) of a rigid body."""
    def set_rigid_velocity(
        self, body: Body, velocity: npt.ArrayLike, angular_momentum: npt.ArrayLike | None = None
    ) -> None:
        """Sets the velocity (D,) and optionally the angular momentum ((1,) in 2D, (3,) in 3D) of a rigid body."""
    def apply_force(self, body: Body, force: npt.ArrayLike, point: npt.ArrayLike | None = None) -> None:
        """Adds a force (D,) on a rigid body to the next step (applied, then cleared): through the centre of mass, or at the world point (D,) with its torque."""
    def apply_torque(self, body: Body, torque: npt.ArrayLike) -> None:
        """Adds a torque (world axes; (1,) in 2D, (3,) in 3D) on a rigid body to the next step."""
    def apply_node_forces(self, body: Body, forces: npt.ArrayLike) -> None:
        """Adds forces (n, D), one per node, on a deformable body to the next step (applied, then cleared)."""
    def kinetic_energy(self) -> float:
        """Kinetic energy of nodes and dynamic rigid bodies."""
    def elastic_energy(self) -> float:
        """Passive strain energy of the deformable bodies (at activation 0)."""
    def active_energy(self) -> float:
        """The muscle fibers' active energy: the work of the activation, below 0 as active fibers shorten."""
    def gravitational_energy(self) -> float:
        """-sum m g . x over nodes and dynamic rigid bodies."""
    def linear_momentum(self) -> F64Array:
        """Total linear momentum, shape (D,)."""
    def angular_momentum(self) -> F64Array:
        """Total angular momentum about the origin: (1,) in 2D, (3,) in 3D."""
    def contacts(self) -> list[dict[str, Any]]:
        """Contacts of the last step: kind, a, node (node contacts), b, point, normal, gap, impulse."""
    def cell_field(self, body: int | str, name: str) -> F64Array:
        """A per-element array at the current state: J, von_mises, activation (m,); principal_stresses (m, 3); cauchy_stress, second_piola_stress, green_strain, small_strain, deformation_gradient (m, 3, 3)."""
    def sets(self, body: int | str) -> dict[str, dict[str, Any]]:
        """Named sets of the body's mesh file: dimension, nodes, facets (f, D), elements."""
    def reactions(self) -> list[dict[str, Any]]:
        """Reactions of the constraints at the end of the last step: body, constraint, force (D,), moment ((1,) or (3,)); empty for explicit runs."""
    def probes(self) -> dict[str, F64Array]:
        """The scene's probes now, by name: each field's components as in probes.csv (empty without probes)."""
    def surface_intersections(self) -> int:
        """Pairs of contacting surface faces that intersect now (0: nothing passes through anything)."""
    def newton_reports(self) -> list[dict[str, Any]]:
        """Newton solves of the last step: iterations, relative_residual, converged, factorisations, cg_iterations, contact_pairs, barrier_stiffness, friction_updates."""
    def max_penetration(self) -> float:
        """Deepest penetration at the start of the last step (m)."""
    def save_state(self) -> bytes:
        """The whole State and the contact warm start as bytes (a piola run
        checkpoint), every float exact."""
    def restore_state(self, state: bytes) -> None:
        """Restores save_state() bytes of a world of the same shape; the steps
        that follow repeat the saved world's to the bit, in contact too."""
