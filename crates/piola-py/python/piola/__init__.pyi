"""Type stubs of the ``piola`` package."""

from os import PathLike
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt

from ._piola import World as World, __version__ as __version__
from .ensemble import OUTPUTS as OUTPUTS

class _Isotropic:
    youngs_modulus: float
    poisson_ratio: float
    def __init__(self, youngs_modulus: float, poisson_ratio: float) -> None: ...
    def to_dict(self) -> dict[str, Any]:
        """The scene-file ``model`` object of this material."""

class Linear(_Isotropic):
    """Linear isotropic elasticity."""

class StVenantKirchhoff(_Isotropic):
    """St. Venant-Kirchhoff."""

class Corotated(_Isotropic):
    """Corotated linear elasticity."""

class StableNeoHookean(_Isotropic):
    """Stable Neo-Hookean."""

class NeoHookean(_Isotropic):
    """Compressible Neo-Hookean with a volumetric extension below J0."""

    inversion_threshold: float | None
    def __init__(
        self, youngs_modulus: float, poisson_ratio: float, inversion_threshold: float | None = None
    ) -> None: ...

def material_model(material: Any) -> dict[str, Any]:
    """The scene ``model`` object of a material instance or dict."""

class Model:
    """A world under construction, as a scene dict; ``build()`` makes the World."""

    dimension: int
    settings: dict[str, Any]
    bodies: list[dict[str, Any]]
    rigid_bodies: list[dict[str, Any]]
    joints: list[dict[str, Any]]
    def __init__(
        self,
        dimension: int = 3,
        *,
        integrator: str = "implicit",
        dt: float | None = None,
        duration: float = 1.0,
        frame_rate: float = 30.0,
        gravity: Sequence[float] | None = None,
        tolerance: float | None = None,
        max_iterations: int | None = None,
        cfl: float | None = None,
    ) -> None: ...
    def add_deformable(
        self,
        vertices: Any,
        elements: Any,
        material: Any,
        density: float,
        name: str | None = None,
        *,
        pins: Any = (),
        velocity: Sequence[float] | None = None,
        damping: dict[str, float] | None = None,
        plane_mode: str | None = None,
    ) -> int:
        """Adds a deformable body from (n, D) vertices and (m, D+1) elements; returns its index."""
    def add_rigid_sphere(
        self,
        name: str,
        radius: float,
        density: float | None,
        position: Sequence[float],
        *,
        kind: str = "dynamic",
        velocity: Sequence[float] | None = None,
        restitution: float = 0.0,
        friction: float = 0.5,
    ) -> int:
        """Adds a sphere (disk in 2D); kind "dynamic" or "static" (no density); returns its rigid index."""
    def add_rigid_box(
        self,
        name: str,
        half_extents: Sequence[float],
        density: float | None,
        position: Sequence[float],
        *,
        kind: str = "dynamic",
        orientation: Sequence[float] | None = None,
        velocity: Sequence[float] | None = None,
        angular_momentum: Sequence[float] | None = None,
        restitution: float = 0.0,
        friction: float = 0.5,
    ) -> int:
        """Adds a box; orientation [angle] (rad) in 2D, [w, x, y, z] in 3D; returns its rigid index."""
    def add_rigid_mesh(
        self,
        name: str,
        vertices: Any,
        faces: Any,
        resolution: float,
        density: float | None = None,
        position: Sequence[float] | None = None,
        *,
        kind: str = "dynamic",
        orientation: Sequence[float] | None = None,
        velocity: Sequence[float] | None = None,
        angular_momentum: Sequence[float] | None = None,
        restitution: float = 0.0,
        friction: float = 0.5,
    ) -> int:
        """Adds a body bounded by a closed (n, 3) / (m, 3) triangle surface (3D); returns its rigid index."""
    def add_rigid_polygon(
        self,
        name: str,
        vertices: Any,
        resolution: float,
        density: float | None = None,
        position: Sequence[float] | None = None,
        *,
        kind: str = "dynamic",
        orientation: Sequence[float] | None = None,
        velocity: Sequence[float] | None = None,
        angular_momentum: float | None = None,
        restitution: float = 0.0,
        friction: float = 0.5,
    ) -> int:
        """Adds a body bounded by a simple counter-clockwise (n, 2) polygon (2D); returns its rigid index."""
    def add_ground(
        self,
        name: str = "ground",
        *,
        height: float = 0.0,
        normal: Sequence[float] | None = None,
        restitution: float = 0.0,
        friction: float = 0.5,
    ) -> int:
        """Adds the static half-space x . n <= height (n the unit normal, default +y)."""
    def add_joint(
        self,
        kind: str,
        body_a: int | str,
        body_b: int | str,
        anchor: Sequence[float],
        *,
        axis: Sequence[float] | None = None,
    ) -> int:
        """Joins two rigid bodies at anchor: "ball", "weld" or "hinge" (axis in 3D); returns its index."""
    def enable_contact(self, body: int, *, restitution: float = 0.0, friction: float = 0.5) -> None:
        """Lets deformable ``body``'s surface nodes collide with rigid bodies."""
    def enable_soft_contact(
        self,
        *,
        dhat: float | None = None,
        stiffness: float | None = None,
        friction_velocity: float | None = None,
        friction_iterations: int | None = None,
    ) -> None:
        """Settings of the implicit solve's barrier contact (IPC), the scene's soft_contact."""
    def to_dict(self) -> dict[str, Any]:
        """The model as a scene dict (what World.from_dict and piola run read)."""
    def build(self) -> World:
        """The World of this model."""

def run_variant(
    variant: Any, duration: float | None, dt: float | None, outputs: Sequence[str]
) -> dict[str, Any]:
    """Runs one scene variant and returns the requested outputs."""

def ensemble(
    variants: Sequence[Any],
    duration: float | None = None,
    dt: float | None = None,
    outputs: Sequence[str] = ("positions",),
    *,
    backend: str = "auto",
    ray_init: dict[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """Runs scene variants on Ray (when installed) or serially; results are bitwise identical."""

Mesh = tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]

def generate_mesh(mesh: dict[str, Any], dimension: int = 3) -> Mesh:
    """(vertices (n, D), elements (m, D + 1)) of a scene ``mesh`` value."""
def box_mesh(size: Sequence[float], cells: Sequence[int]) -> Mesh: ...
def rectangle_mesh(size: Sequence[float], cells: Sequence[int]) -> Mesh: ...
def sphere_mesh(radius: float, spacing: float) -> Mesh: ...
def cylinder_mesh(radius: float, height: float, spacing: float) -> Mesh: ...
def surface_mesh(file: str | PathLike[str], spacing: float) -> Mesh: ...
def read_mesh(file: str | PathLike[str], dimension: int = 3) -> Mesh: ...
