"""Building a world from NumPy arrays: ``piola.Model``.

A Model collects deformable bodies (meshes from arrays), rigid bodies
(primitives, triangle meshes, polygons), joints and contact switches, and
:meth:`Model.build` turns them into a :class:`piola.World`. A Model is a
scene dict (:meth:`Model.to_dict`, the JSON scene schema of
docs/scene-format.md) built by the engine's scene loader, so a Model and the
same scene read from a JSON file give bitwise-identical worlds.
"""

from __future__ import annotations

import json
from typing import Any, Sequence

import numpy as np

from ._piola import World
from .materials import material_model


def _vector(value: Any, dimension: int, what: str) -> list[float]:
    v = np.asarray(value, dtype=np.float64)
    if v.shape != (dimension,):
        raise ValueError(f"{what}: shape {v.shape}, expected ({dimension},)")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{what}: {v.tolist()} is not finite")
    return v.tolist()


def _points(value: Any, dimension: int, what: str) -> np.ndarray:
    """(n, dimension) finite float64 coordinates."""
    x = np.asarray(value, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != dimension:
        raise ValueError(f"{what}: shape {x.shape}, expected (n, {dimension})")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{what}: every coordinate must be finite")
    return x


def _pin_indices(pins: Any, n: int) -> list[int]:
    """The node indices of ``pins``: indices, or a boolean mask of the n nodes."""
    array = np.asarray(pins)
    if array.dtype == np.bool_:
        if array.shape != (n,):
            raise ValueError(f"pins: a boolean mask of shape {array.shape}, expected ({n},)")
        return np.flatnonzero(array).tolist()
    if array.size == 0:
        return []
    if array.ndim != 1 or not np.issubdtype(array.dtype, np.integer):
        raise ValueError(
            f"pins: node indices (integers, shape (k,)) or a boolean mask of shape ({n},), "
            f"got dtype {array.dtype} and shape {array.shape}"
        )
    return array.tolist()


def _indices(value: Any, width: int, count: int, what: str, of: str) -> np.ndarray:
    """(m, width) integer indices into ``count`` items (``of``: node, vertex)."""
    e = np.asarray(value)
    if e.ndim != 2 or e.shape[1] != width:
        raise ValueError(f"{what}: shape {e.shape}, expected (m, {width})")
    if e.size and not np.issubdtype(e.dtype, np.integer):
        raise ValueError(f"{what}: dtype {e.dtype}, expected integer {of} indices")
    if e.size and (e.min() < 0 or e.max() >= count):
        raise ValueError(
            f"{what}: {of} indices must lie in [0, {count}), found {e.min()}..{e.max()}"
        )
    return e.astype(np.int64)


def _angular(value: Any, dimension: int, what: str) -> float | list[float]:
    """An angular quantity as the scene states it: one number (about z) in
    2D, a vector in 3D."""
    if dimension == 2:
        v = np.asarray(value, dtype=np.float64).ravel()
        if v.shape != (1,):
            raise ValueError(f"{what}: one number in 2D, got shape {v.shape}")
        return float(v[0])
    return _vector(value, 3, what)


class Model:
    """A world under construction.

    ``dimension`` is 2 (triangles) or 3 (tetrahedra). ``integrator`` is
    ``"implicit"`` (backward Euler, needs ``dt``), ``"explicit"``
    (symplectic Euler with CFL sub-steps; ``dt`` an optional upper bound,
    needed by rigid bodies alone) or ``"static"`` (equilibrium of the
    deformable bodies, the loads ramped to their full value over
    ``duration``, each step a load increment of ``dt``, by default one per
    frame; no rigid bodies). ``duration`` and ``frame_rate`` are the
    scene settings (``World.run`` defaults to ``duration``; ``frame_rate``
    spaces the frames of ``run(out=...)``). ``gravity`` defaults to
    9.81 m/s² down y.
    """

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
    ) -> None:
        if dimension not in (2, 3):
            raise ValueError(f"dimension {dimension} must be 2 or 3")
        if integrator in ("implicit", "static"):
            spec: dict[str, Any] = {}
            if tolerance is not None:
                spec["tolerance"] = float(tolerance)
            if max_iterations is not None:
                spec["max_iterations"] = int(max_iterations)
            if cfl is not None:
                raise ValueError("cfl belongs to the explicit integrator")
        elif integrator == "explicit":
            spec = {} if cfl is None else {"cfl": float(cfl)}
            if tolerance is not None or max_iterations is not None:
                raise ValueError(
                    "tolerance and max_iterations belong to the implicit and static integrators"
                )
        else:
            raise ValueError(
                f"integrator '{integrator}' must be 'implicit', 'explicit' or 'static'"
            )
        self.dimension = dimension
        self.settings: dict[str, Any] = {
            "dimension": dimension,
            "duration": float(duration),
            "frame_rate": float(frame_rate),
            "integrator": {integrator: spec},
        }
        if dt is not None:
            self.settings["dt"] = float(dt)
        if gravity is not None:
            self.settings["gravity"] = _vector(gravity, dimension, "gravity")
        self.bodies: list[dict[str, Any]] = []
        self.rigid_bodies: list[dict[str, Any]] = []
        self.joints: list[dict[str, Any]] = []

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
        """Adds a deformable body; returns its index.

        ``vertices``: (n, D) float64 rest positions (m). ``elements``: (m, D+1)
        integer node indices per triangle / tetrahedron, positively oriented.
        ``material``: a class of ``piola.materials`` or a dict;
        ``density`` in kg/m³ (kg/m² in 2D). ``pins``: the nodes held at
        their rest positions, as node indices or as a boolean mask of shape
        (n,) (``vertices[:, 0] == 0``). ``velocity``: initial velocity of every node.
        ``damping``: the scene's damping object, e.g.
        ``{"stiffness_proportional": 0.01}``. ``plane_mode`` (2D):
        ``"plane_strain"`` (default) or ``"plane_stress"``.
        """
        d = self.dimension
        x = _points(vertices, d, "vertices")
        e = _indices(elements, d + 1, len(x), "elements", "node")
        body: dict[str, Any] = {
            "material": {"density": float(density), "model": material_model(material)},
            "mesh": {"inline": {"nodes": x.tolist(), "elements": e.tolist()}},
        }
        if plane_mode is not None:
            body["material"]["plane_mode"] = plane_mode
        if name is not None:
            body["name"] = str(name)
        pinned = _pin_indices(pins, len(x))
        for p in pinned:
            if not 0 <= p < len(x):
                raise ValueError(f"pins: node {p} is not in [0, {len(x)})")
        if pinned:
            # One constraint: its reaction is that of every pin together.
            body["constraints"] = [{"region": {"nodes": sorted({int(p) for p in pinned})}}]
        if velocity is not None:
            body["velocity"] = _vector(velocity, d, "velocity")
        if damping is not None:
            body["damping"] = dict(damping)
        self.bodies.append(body)
        return len(self.bodies) - 1

    def _add_rigid(
        self,
        name: str,
        shape: dict[str, Any],
        density: float | None,
        position: Sequence[float] | None,
        kind: str,
        orientation: Any,
        velocity: Sequence[float] | None,
        angular_momentum: Any,
        restitution: float,
        friction: float,
    ) -> int:
        """Appends a scene rigid body; returns its rigid-body index."""
        d = self.dimension
        if kind not in ("dynamic", "static"):
            raise ValueError(f"kind '{kind}' must be 'dynamic' or 'static'")
        spec: dict[str, Any] = {"name": str(name), "shape": shape}
        if kind == "static":
            spec["kind"] = "static"
        if density is not None:
            spec["density"] = float(density)
        if position is not None:
            spec["position"] = _vector(position, d, "position")
        if orientation is not None:
            q = np.asarray(orientation, dtype=np.float64).ravel()
            if q.shape != ((1,) if d == 2 else (4,)):
                raise ValueError(
                    f"orientation: [angle] in 2D, [w, x, y, z] in 3D; got shape {q.shape}"
                )
            # Radians and the quaternion go into the scene as given: the
            # engine takes them without a conversion that would round.
            spec["orientation"] = {"radians": float(q[0])} if d == 2 else {"quaternion": q.tolist()}
        if velocity is not None:
            spec["velocity"] = _vector(velocity, d, "velocity")
        if angular_momentum is not None:
            spec["angular_momentum"] = _angular(angular_momentum, d, "angular_momentum")
        spec["contact_material"] = {"restitution": float(restitution), "friction": float(friction)}
        self.rigid_bodies.append(spec)
        return len(self.rigid_bodies) - 1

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
        """Adds a sphere (a disk in 2D) centred at ``position``; returns its
        rigid-body index. ``kind="static"`` makes it immovable (no density)."""
        shape = {"ball": {"radius": float(radius)}}
        return self._add_rigid(
            name, shape, density, position, kind, None, velocity, None, restitution, friction
        )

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
        """Adds a box ``[-half_extents, half_extents]`` about its centre
        ``position``; ``orientation`` is ``[angle]`` (rad) in 2D, a unit
        quaternion ``[w, x, y, z]`` in 3D; ``angular_momentum`` is about the
        centre in world axes. ``kind="static"`` makes it immovable."""
        size = (2.0 * np.asarray(_vector(half_extents, self.dimension, "half_extents"))).tolist()
        return self._add_rigid(
            name,
            {"box": {"size": size}},
            density,
            position,
            kind,
            orientation,
            velocity,
            angular_momentum,
            restitution,
            friction,
        )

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
        """Adds a rigid body bounded by a closed triangle surface (3D).

        ``vertices``: (n, 3) corners in object coordinates, whose origin
        ``position`` places (default: the origin, so world coordinates stay);
        ``faces``: (m, 3) integer vertex indices, counter-clockwise seen from
        outside. The mass, centre of mass and inertia are the solid's; the
        body turns about its centre of mass and collides through a signed
        distance grid of spacing ``resolution`` (m). The scene's inline
        ``mesh`` shape (docs/scene-format.md)."""
        if self.dimension != 3:
            raise ValueError("add_rigid_mesh is 3D; a 2D outline is add_rigid_polygon")
        x = _points(vertices, 3, "vertices")
        f = _indices(faces, 3, len(x), "faces", "vertex")
        shape = {"mesh": {"vertices": x.tolist(), "faces": f.tolist(), "resolution": float(resolution)}}
        return self._add_rigid(
            name,
            shape,
            density,
            position,
            kind,
            orientation,
            velocity,
            angular_momentum,
            restitution,
            friction,
        )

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
        """Adds a rigid body bounded by a simple polygon (2D), possibly
        non-convex: ``vertices`` (n, 2) its corners counter-clockwise in
        object coordinates, placed by ``position`` (default: the origin).
        It turns about its centre of mass and collides through a signed
        distance grid of spacing ``resolution`` (m). The scene's ``polygon``
        shape."""
        if self.dimension != 2:
            raise ValueError("add_rigid_polygon is 2D; a 3D body of any shape is add_rigid_mesh")
        x = _points(vertices, 2, "vertices")
        shape = {"polygon": {"vertices": x.tolist(), "resolution": float(resolution)}}
        return self._add_rigid(
            name,
            shape,
            density,
            position,
            kind,
            orientation,
            velocity,
            angular_momentum,
            restitution,
            friction,
        )

    def add_ground(
        self,
        name: str = "ground",
        *,
        height: float = 0.0,
        normal: Sequence[float] | None = None,
        restitution: float = 0.0,
        friction: float = 0.5,
    ) -> int:
        """Adds a static half-space ``x . n <= height`` with ``n`` the unit
        ``normal`` (default +y): the scene's ``plane`` through ``height n``."""
        d = self.dimension
        n = np.zeros(d)
        n[1] = 1.0
        if normal is not None:
            n = np.asarray(_vector(normal, d, "normal"))
        length = float(np.linalg.norm(n))
        if not (np.isfinite(length) and length > 0.0):
            raise ValueError("ground normal must be finite and non-zero")
        return self._add_rigid(
            name,
            {"plane": {"normal": n.tolist()}},
            None,
            (float(height) * n / length).tolist(),
            "static",
            None,
            None,
            None,
            restitution,
            friction,
        )

    def _rigid_name(self, body: int | str, what: str) -> str:
        if isinstance(body, str):
            return body
        i = int(body)
        if not 0 <= i < len(self.rigid_bodies):
            raise ValueError(f"{what}: no rigid body {i} (the model has {len(self.rigid_bodies)})")
        return self.rigid_bodies[i]["name"]

    def add_joint(
        self,
        kind: str,
        body_a: int | str,
        body_b: int | str,
        anchor: Sequence[float],
        *,
        axis: Sequence[float] | None = None,
    ) -> int:
        """Joins two rigid bodies (indices or names) at ``anchor``, the joint
        point in world coordinates at t = 0; returns the joint's index.

        ``kind``: ``"ball"`` (the anchor points stay together), ``"weld"``
        (all relative motion locked) or ``"hinge"`` (rotation about ``axis``
        only in 3D; in 2D a hinge is a ball joint and takes no axis). To pin
        a body to the world, join it to a static one. Jointed bodies do not
        collide with each other."""
        if kind not in ("ball", "weld", "hinge"):
            raise ValueError(f"joint kind '{kind}' must be 'ball', 'weld' or 'hinge'")
        options: dict[str, Any] = {}
        if axis is not None:
            if kind != "hinge":
                raise ValueError(f"axis belongs to a hinge, not a {kind} joint")
            options["axis"] = _vector(axis, 3, "axis")
        self.joints.append(
            {
                "kind": {kind: options},
                "body_a": self._rigid_name(body_a, "body_a"),
                "body_b": self._rigid_name(body_b, "body_b"),
                "anchor": _vector(anchor, self.dimension, "anchor"),
            }
        )
        return len(self.joints) - 1

    def enable_contact(self, body: int, *, restitution: float = 0.0, friction: float = 0.5) -> None:
        """Lets the surface nodes of deformable ``body`` collide with the rigid bodies."""
        i = int(body)
        if not 0 <= i < len(self.bodies):
            raise ValueError(f"enable_contact: no deformable body {i} (the model has {len(self.bodies)})")
        self.bodies[i]["contact"] = {"restitution": float(restitution), "friction": float(friction)}

    def enable_soft_contact(
        self,
        *,
        dhat: float | None = None,
        stiffness: float | None = None,
        friction_velocity: float | None = None,
        friction_iterations: int | None = None,
    ) -> None:
        """Settings of barrier contact (IPC), the implicit solve's contact
        for the bodies given a contact material (``enable_contact``): their
        surfaces never cross, themselves included. It is on whenever a body
        has contact; this call sets the scene's ``soft_contact``: ``dhat``
        (the barrier's reach, m), ``stiffness`` (fixed instead of adaptive),
        ``friction_velocity`` (eps_v, m/s) and ``friction_iterations`` (1
        to 100)."""
        spec = self.settings["integrator"]
        if "implicit" not in spec:
            raise ValueError("soft contact belongs to the implicit integrator")
        soft: dict[str, Any] = {}
        for key, value in (
            ("dhat", dhat),
            ("stiffness", stiffness),
            ("friction_velocity", friction_velocity),
        ):
            if value is not None:
                soft[key] = float(value)
        if friction_iterations is not None:
            soft["friction_iterations"] = int(friction_iterations)
        spec["implicit"]["soft_contact"] = soft

    def to_dict(self) -> dict[str, Any]:
        """The model as a scene dict (the JSON scene schema): what
        ``World.from_dict`` and, written to a file, ``piola run`` read."""
        scene: dict[str, Any] = {"settings": dict(self.settings), "bodies": list(self.bodies)}
        if self.rigid_bodies:
            scene["rigid_bodies"] = list(self.rigid_bodies)
        if self.joints:
            scene["joints"] = list(self.joints)
        return scene

    def build(self) -> World:
        """The World of this model (ValueError with the engine's message if
        something is wrong; scene errors name ``<model>`` and the JSON path)."""
        return World._from_model(json.dumps(self.to_dict()))
