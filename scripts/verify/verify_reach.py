"""Re-check the stranded verdicts of ``ftarm reach`` with an independent search.

Run: python scripts/verify/verify_reach.py REACH.json [--starts 64] [--seed 0] [--repairs 3]
            [--workers N] [--verdicts A:B]
     (REACH.json from ``ftarm reach ROBOT ... --json``; ``-`` reads stdin)

For every stranded (target, joint, interval) of the JSON (``targets[].stranded_by``), the joint
is locked at the interval's middle and at both ends moved inward by the JSON's
``angle_resolution`` (the middle alone when the interval is narrower than two resolutions), and
the other joints look for the target by a search of their own: ``scipy.optimize.least_squares``
on the tip position error (the JSON's ``columns``: ``x, y, z`` or ``x, y``), with Pinocchio's
forward kinematics and frame Jacobian of the *whole* URDF (no ftarm kinematics), from
``--starts`` random starts drawn uniformly inside the joint limits narrowed by the JSON's
``constraints.limit_margins`` and bounded to them (MINPACK's Levenberg-Marquardt on the free
joints written as ``mid + half * sin(u)``, so that every iterate is inside those bounds; at
most 60 evaluations a start). A start is a witness when its tip error is
below 1e-6 m and, when the JSON says collisions were constraints, the pose is clear by
``constraints.clearance`` on the exact meshes: the URDF's collision meshes as BVH models (no
convex hulls), every pair of objects on different joints minus the disabled pairs of the SRDF
ftarm used (``constraints.srdf``) and the pairs no arm joint moves, and every moving object
against the obstacles of ``constraints.cell`` (planes as coal half-spaces; boxes, spheres,
cylinders, meshes), as scripts/verify/verify_clearance.py builds its scene (the cell here
comes from the JSON, not from the registry). The meshes' convex hulls bound the work: a pair
more than 2 cm beyond the clearance on the hulls is beyond it on the meshes (a hull contains
its mesh), and only the other pairs' exact distances are computed. None of ftarm's
kinematics, search or collision code runs; ftarm's registry is read only for the file
locations (URDF, package folders, the values of the fixed joints).

A solution that reaches the target but is not clear is not dropped at once: the ``--repairs``
reaching solutions closest to clear at each angle are moved in the null space of the position
task (the locked joint fixed, the others within their bounds), down the finite-difference
gradient of the clearance shortfall, a few steps each, with the tip put back on the target by
least squares after every step.

Each verdict draws its starts from a generator seeded by ``(--seed, its index)``, so
``--workers`` (processes) and ``--verdicts A:B`` (a part of the JSON's verdicts, in order)
give the same lines as one whole run. Prints one line per overturned verdict (``OVERTURNED``;
``BUG`` for a ``certified`` verdict, which is a proof), with the witness's distance on the
hulls too (below the clearance, ftarm's hull test could not accept it), a summary line, and
the progress to stderr. Exits 0 when the check finished (the lines are the
report), 2 with one line for a JSON it cannot use.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy.optimize import least_squares

# The sibling checker's pair selection: its folder is not on sys.path under PYTHONSAFEPATH.
sys.path.insert(0, str(Path(__file__).resolve().parent))

from verify_clearance import pair_with_moving, select_pairs

#: A witness's largest tip position error [m].
TIP_TOLERANCE = 1e-6

#: Largest evaluations of one least-squares run.
MAX_EVALUATIONS = 60

#: Null-space steps per repaired solution, and the step lengths tried at each [rad].
REPAIR_STEPS = 8
REPAIR_LENGTHS = (0.2, 0.08, 0.03)

#: Finite-difference step of the clearance gradient [rad], and the extra clearance aimed at [m].
FD_STEP = 1e-3
REPAIR_MARGIN = 0.003

AXES = {"x": 0, "y": 1, "z": 2}


class BadInput(Exception):
    """A reach JSON this check cannot use (one line, exit 2)."""


# --------------------------------------------------------------------------------------------
# The scene: the whole URDF, exact meshes, the SRDF, the cell (verify_clearance.py's approach)
# --------------------------------------------------------------------------------------------


def _placement(obstacle: dict[str, Any]) -> pin.SE3:
    rpy = np.asarray(obstacle.get("rpy", [0.0, 0.0, 0.0]), dtype=float)
    position = np.asarray(obstacle.get("position", [0.0, 0.0, 0.0]), dtype=float)
    return pin.SE3(pin.rpy.rpyToMatrix(rpy), position)


def _shape(obstacle: dict[str, Any]) -> Any:
    kind = obstacle.get("type")
    if kind == "plane":
        n = np.asarray(obstacle["normal"], dtype=float)
        n = n / np.linalg.norm(n)
        p = np.asarray(obstacle.get("position", [0, 0, 0]), dtype=float)
        return coal.Halfspace(n, float(n @ p))
    if kind == "box":
        return coal.Box(*[float(v) for v in obstacle["size"]])
    if kind == "sphere":
        return coal.Sphere(float(obstacle["radius"]))
    if kind == "cylinder":
        return coal.Cylinder(float(obstacle["radius"]), float(obstacle["length"]))
    if kind == "mesh":
        scale = np.broadcast_to(np.asarray(obstacle.get("scale", 1.0), dtype=float), (3,))
        return coal.MeshLoader().load(str(obstacle["file"]), np.array(scale))
    raise BadInput(f"cell obstacle {obstacle.get('name')!r} has an unknown type {kind!r}")


class Scene:
    """The arm's whole URDF model, its exact collision meshes and its cell.

    Args:
        urdf: The URDF file.
        package_dirs: Folders that resolve ``package://`` mesh URIs.
        joint_names: The arm's joints, root to tip.
        fixed: Values of the other movable joints [rad or m].
        tip: The tip frame.
        srdf: The SRDF whose disabled pairs are not tested, or ``None``.
        obstacles: The cell, as ``constraints.cell.obstacles`` of the JSON (base frame).
        collisions: Whether to build the collision scene at all.
        hulls: Replace every mesh by its convex hull (the geometry ftarm's search tests; for
            the report only: a witness is judged on the exact meshes).
    """

    def __init__(
        self,
        urdf: str,
        package_dirs: list[str],
        joint_names: list[str],
        fixed: dict[str, float],
        tip: str,
        srdf: str | None,
        obstacles: list[dict[str, Any]],
        collisions: bool,
        hulls: bool = False,
    ) -> None:
        self.args = (urdf, package_dirs, joint_names, fixed, tip, srdf, obstacles, collisions)
        model = pin.buildModelFromUrdf(urdf)
        self.model, self.data = model, model.createData()
        missing = [n for n in joint_names if not model.existJointName(n)]
        if missing or not model.existFrame(tip):
            raise BadInput(f"{urdf} has no joint {missing} or no frame {tip!r}")
        ids = [model.getJointId(n) for n in joint_names]
        if any(model.joints[j].nq != 1 for j in ids):
            raise BadInput("only arms of 1-dof joints are supported (no continuous joints)")
        self.idx_q = np.array([model.joints[j].idx_q for j in ids])
        self.idx_v = np.array([model.joints[j].idx_v for j in ids])
        self.lower = model.lowerPositionLimit[self.idx_q].copy()
        self.upper = model.upperPositionLimit[self.idx_q].copy()
        self.tip = model.getFrameId(tip)
        self.q0 = pin.neutral(model)
        for jid in range(1, model.njoints):
            name = model.names[jid]
            if name in fixed and model.joints[jid].nq == 1:
                self.q0[model.joints[jid].idx_q] = fixed[name]
        self.geom: pin.GeometryModel | None = None
        self.pair_names: list[tuple[str, str]] = []
        if collisions:
            self._build_geometry(urdf, package_dirs, set(ids), srdf, obstacles, hulls)

    def hull_scene(self) -> Scene:
        """The same scene on the convex hulls of the meshes."""
        return Scene(*self.args, hulls=True)

    def _build_geometry(
        self,
        urdf: str,
        package_dirs: list[str],
        arm_ids: set[int],
        srdf: str | None,
        obstacles: list[dict[str, Any]],
        hulls: bool,
    ) -> None:
        model = self.model
        geom = pin.buildGeomFromUrdf(
            model, urdf, pin.GeometryType.COLLISION, package_dirs=package_dirs
        )
        for g in geom.geometryObjects if hulls else ():
            if isinstance(g.geometry, coal.BVHModelBase) and g.geometry.num_vertices >= 4:
                g.geometry.buildConvexHull(True, "Qt")
                g.geometry = g.geometry.convex

        robot_objects = len(geom.geometryObjects)
        moves = select_pairs(model, geom, arm_ids, srdf)
        for k, obstacle in enumerate(obstacles):
            shape = _shape(obstacle)
            place = pin.SE3.Identity() if obstacle["type"] == "plane" else _placement(obstacle)
            name = str(obstacle.get("name", f"obstacle{k}"))
            index = geom.addGeometryObject(pin.GeometryObject(name, 0, 0, place, shape))
            pair_with_moving(geom, index, robot_objects, moves)
        frames = model.frames
        for pair in geom.collisionPairs:
            names = []
            for i in (pair.first, pair.second):
                g = geom.geometryObjects[i]
                names.append(g.name if i >= robot_objects else frames[g.parentFrame].name)
            self.pair_names.append((names[0], names[1]))
        self.geom, self.gdata = geom, pin.GeometryData(geom)

    def full(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """The whole model's configuration of arm pose ``q``."""
        qf = self.q0.copy()
        qf[self.idx_q] = q
        return qf

    def tip_position(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """The tip's position [m] in the base frame."""
        pin.framesForwardKinematics(self.model, self.data, self.full(q))
        return self.data.oMf[self.tip].translation.copy()

    def tip_jacobian(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """The tip's linear Jacobian ``(3, n)`` in the base frame's axes."""
        J = pin.computeFrameJacobian(
            self.model, self.data, self.full(q), self.tip, pin.LOCAL_WORLD_ALIGNED
        )
        return J[:3, self.idx_v]

    def distances(
        self, q: NDArray[np.float64], near: NDArray[np.bool_] | None = None
    ) -> NDArray[np.float64]:
        """Every pair's exact distance [m] (at most 0 for a pair in contact); empty without a
        collision scene. With ``near``, only those pairs are computed (the others are inf)."""
        if self.geom is None or not len(self.geom.collisionPairs):
            return np.zeros(0)
        qf = self.full(q)
        if near is None:
            pin.computeDistances(self.model, self.data, self.geom, self.gdata, qf)
            pin.computeCollisions(self.model, self.data, self.geom, self.gdata, qf, False)
            d = np.array([r.min_distance for r in self.gdata.distanceResults])
            hit = np.array([r.isCollision() for r in self.gdata.collisionResults])
            return np.where(hit, np.minimum(d, 0.0), d)
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata, qf)
        d = np.full(len(near), np.inf)
        for k in np.flatnonzero(near):
            d[k] = pin.computeDistance(self.geom, self.gdata, int(k)).min_distance
            if pin.computeCollision(self.geom, self.gdata, int(k)):
                d[k] = min(d[k], 0.0)
        return d


#: Pairs whose hull distance exceeds the clearance by this much skip the exact distance [m].
NEAR = 0.02


class ExactDistances:
    """The exact mesh distances that matter, bounded by the hulls.

    A hull contains its mesh, so a pair's hull distance is never above its mesh distance: a
    pair farther than the clearance plus :data:`NEAR` on the hulls is farther on the meshes,
    and only the other pairs' meshes are computed (the rest are reported as their hull
    distances, lower bounds that are already clear)."""

    def __init__(self, scene: Scene, clearance: float) -> None:
        self.scene, self.hulls, self.threshold = scene, scene.hull_scene(), clearance + NEAR

    def __call__(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        bound = self.hulls.distances(q)
        near = bound < self.threshold
        exact = self.scene.distances(q, near)
        return np.where(near, exact, bound)


# --------------------------------------------------------------------------------------------
# The search
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Witness:
    """A pose that reaches a target with a joint locked, clear by the clearance.

    Attributes:
        q: The pose [rad or m].
        error: Its tip position error [m].
        clearance: Its smallest exact distance [m] (``inf`` without a collision scene).
        closest: The closest pair's names (empty without one).
        repaired: Whether the null-space steps found it.
    """

    q: NDArray[np.float64]
    error: float
    clearance: float
    closest: tuple[str, ...]
    repaired: bool


class Search:
    """Least squares on the tip position with one joint locked, from random starts.

    Args:
        scene: The arm.
        rows: The tip's coordinates that a target gives (indices into x, y, z).
        margins: Each joint's limit margin [rad or m].
        clearance: Required exact distance [m], or ``None`` when collisions are not checked.
        repairs: Reaching but colliding solutions moved in the null space, per angle.
    """

    def __init__(
        self,
        scene: Scene,
        rows: list[int],
        margins: NDArray[np.float64],
        clearance: float | None,
        repairs: int,
    ) -> None:
        self.scene, self.rows, self.clearance, self.repairs = scene, rows, clearance, repairs
        self.lower = scene.lower + margins
        self.upper = scene.upper - margins
        self.solves = 0
        self._hulls: Scene | None = None
        self.distances = (
            ExactDistances(scene, clearance)
            if clearance is not None and scene.geom is not None
            else scene.distances
        )

    def _solve(
        self, target: NDArray[np.float64], joint: int, angle: float, x0: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], float]:
        """Least squares from ``x0`` (the free joints), every iterate within the bounds.

        The free joints are ``mid + half * sin(u)``: whatever ``u`` the unbounded
        Levenberg-Marquardt of MINPACK (``method="lm"``) tries, the pose stays inside the
        bounds, and it is several times faster here than the bounded ``trf``. MINPACK wants
        no fewer residuals than unknowns: zero rows pad the tip error.
        """
        free = np.arange(len(self.lower)) != joint
        lo, hi = self.lower[free], self.upper[free]
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        m, k = len(self.rows), int(np.sum(free))
        pad = max(0, k - m)
        cells = np.ix_(self.rows, np.flatnonzero(free))
        q = np.empty(len(free))
        q[joint] = angle
        residual = np.zeros(m + pad)
        jacobian = np.zeros((m + pad, k))

        def pose(u: NDArray[np.float64]) -> NDArray[np.float64]:
            q[free] = mid + half * np.sin(u)
            return q

        def fun(u: NDArray[np.float64]) -> NDArray[np.float64]:
            residual[:m] = self.scene.tip_position(pose(u))[self.rows] - target
            return residual.copy()

        def jac(u: NDArray[np.float64]) -> NDArray[np.float64]:
            jacobian[:m] = self.scene.tip_jacobian(pose(u))[cells] * (half * np.cos(u))
            return jacobian.copy()

        u0 = np.arcsin(np.clip((x0 - mid) / np.where(half > 0, half, 1.0), -1.0, 1.0))
        self.solves += 1
        fit = least_squares(
            fun,
            u0,
            jac=jac,
            method="lm",
            xtol=1e-10,
            ftol=1e-10,
            gtol=1e-12,
            max_nfev=MAX_EVALUATIONS,
        )
        q = pose(fit.x).copy()
        return q, float(np.linalg.norm(self.scene.tip_position(q)[self.rows] - target))

    def _clear(self, q: NDArray[np.float64]) -> tuple[float, tuple[str, ...]]:
        d = self.distances(q)
        if not len(d):
            return math.inf, ()
        k = int(np.argmin(d))
        return float(d[k]), self.scene.pair_names[k]

    def hull_clearance(self, q: NDArray[np.float64]) -> float | None:
        """The smallest distance of the pose on the convex hulls [m] (``None`` without a
        collision scene): below the clearance, ftarm's search could not accept the pose."""
        if self.clearance is None or self.scene.geom is None:
            return None
        if isinstance(self.distances, ExactDistances):
            self._hulls = self.distances.hulls
        if self._hulls is None:
            self._hulls = self.scene.hull_scene()
        d = self._hulls.distances(q)
        return float(d.min()) if len(d) else None

    def _shortfall(self, q: NDArray[np.float64]) -> float:
        assert self.clearance is not None
        d = self.distances(q)
        return float(np.sum(np.maximum(self.clearance + REPAIR_MARGIN - d, 0.0)))

    def _repair(
        self, target: NDArray[np.float64], joint: int, q: NDArray[np.float64]
    ) -> Witness | None:
        """Null-space steps down the clearance shortfall, the tip put back after each."""
        assert self.clearance is not None
        free = np.arange(len(q)) != joint
        for _ in range(REPAIR_STEPS):
            J = self.scene.tip_jacobian(q)[np.ix_(self.rows, free)]
            _, s, vt = np.linalg.svd(J)
            basis = vt[int(np.sum(s > 1e-9)) :].T  # (free, k) null space of the position task
            if not basis.shape[1]:
                return None
            base = self._shortfall(q)
            grad = np.empty(basis.shape[1])
            for i in range(basis.shape[1]):
                step = q.copy()
                step[free] += FD_STEP * basis[:, i]
                grad[i] = (self._shortfall(step) - base) / FD_STEP
            if not np.any(grad):
                return None
            direction = -(basis @ grad) / np.linalg.norm(basis @ grad)
            best = None
            for length in REPAIR_LENGTHS:
                x0 = q[free] + length * direction
                moved, error = self._solve(target, joint, float(q[joint]), x0)
                if error < TIP_TOLERANCE and self._shortfall(moved) < base:
                    best = moved
                    break
            if best is None:
                return None
            q = best
            clearance, pair = self._clear(q)
            if clearance >= self.clearance:
                error = float(np.linalg.norm(self.scene.tip_position(q)[self.rows] - target))
                return Witness(q, error, clearance, pair, True)
        return None

    def witness(
        self,
        target: NDArray[np.float64],
        joint: int,
        angle: float,
        starts: int,
        rng: np.random.Generator,
    ) -> tuple[Witness | None, float]:
        """A witness of the target with ``joint`` locked at ``angle``, or ``None``; and the
        smallest tip error any start reached [m]."""
        free = np.arange(len(self.lower)) != joint
        colliding: list[tuple[float, NDArray[np.float64]]] = []
        best = math.inf
        for _ in range(starts):
            x0 = rng.uniform(self.lower[free], self.upper[free])
            q, error = self._solve(target, joint, angle, x0)
            best = min(best, error)
            if error >= TIP_TOLERANCE:
                continue
            clearance, pair = self._clear(q)
            if self.clearance is None or clearance >= self.clearance:
                return Witness(q, error, clearance, pair, False), best
            colliding.append((clearance, q))
        colliding.sort(key=lambda c: -c[0])
        for _, q in colliding[: self.repairs]:
            found = self._repair(target, joint, q)
            if found is not None:
                return found, best
        return None, best


# --------------------------------------------------------------------------------------------
# The JSON
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Verdict:
    """One stranded (target, joint, interval) of the JSON."""

    target: NDArray[np.float64]
    joint: int
    name: str
    interval: tuple[float, float]
    kind: str

    def angles(self, resolution: float) -> list[float]:
        """The middle, and both ends moved inward by the resolution (when that leaves them
        apart from the middle)."""
        a, b = self.interval
        mid = 0.5 * (a + b)
        if b - a <= 2 * resolution:
            return [mid]
        return [mid, a + resolution, b - resolution]


def _scene(reach: dict[str, Any], urdf: str | None) -> tuple[Scene, bool]:
    from ftarm.arm.registry import get_spec  # file locations only: no ftarm geometry is used

    constraints = reach.get("constraints") or {}
    if constraints.get("tool"):
        raise BadInput("the arm has a tool; this check models none")
    collisions = constraints.get("collisions") is True
    if urdf is None:
        try:
            spec = get_spec(str(reach["robot"]))
        except Exception:
            raise BadInput(f"{reach['robot']!r} is not a registry arm; pass --urdf FILE") from None
        urdf_path, dirs, fixed = str(spec.urdf), [str(p) for p in spec.package_dirs], spec.fixed
    else:
        urdf_path, dirs, fixed = urdf, [str(Path(urdf).parent)], {}
    obstacles = (constraints.get("cell") or {}).get("obstacles", [])
    srdf = constraints.get("srdf")
    scene = Scene(
        urdf_path,
        dirs,
        list(reach["joint_names"]),
        dict(fixed),
        str(reach["tip"]),
        srdf,
        obstacles,
        collisions,
    )
    return scene, collisions


def _verdicts(reach: dict[str, Any]) -> list[Verdict]:
    names = list(reach["joint_names"])
    out = []
    for t in reach["targets"]:
        for s in t.get("stranded_by", []):
            if s["joint"] not in names:
                raise BadInput(f"stranded_by names {s['joint']!r}, not one of {names}")
            kinds = [v["verdict"] for v in s["verdicts"]]
            if len(kinds) != len(s["intervals"]):
                raise BadInput(f"joint {s['joint']}: one verdict per interval expected")
            for (a, b), kind in zip(s["intervals"], kinds, strict=True):
                out.append(
                    Verdict(
                        np.asarray(t["target"], dtype=float),
                        names.index(s["joint"]),
                        s["joint"],
                        (float(a), float(b)),
                        kind,
                    )
                )
    return out


def load(text: str, urdf: str | None) -> tuple[dict[str, Any], Scene, list[Verdict]]:
    """Parse a reach JSON: the JSON, the arm's scene and the stranded verdicts."""
    try:
        reach = json.loads(text)
        columns = list(reach["columns"])
        if not columns or any(c not in AXES for c in columns):
            raise BadInput(f"only position targets are checked, got columns {columns}")
        verdicts = _verdicts(reach)
        reach["angle_resolution"] = {k: float(v) for k, v in reach["angle_resolution"].items()}
        scene, _ = _scene(reach, urdf)
    except BadInput:
        raise
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise BadInput(
            f"not the JSON of 'ftarm reach --json' ({type(exc).__name__}: {exc})"
        ) from None
    return reach, scene, verdicts


def _fmt(values: NDArray[np.float64] | tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{v:.6g}" for v in values) + ")"


def _label(v: Verdict, angle: float, found: Witness, hull: float | None) -> str:
    label = "OVERTURNED"
    if v.kind == "certified":
        label = "BUG: a CERTIFIED verdict has a witness; OVERTURNED"
    clear = "not checked" if math.isinf(found.clearance) else f"{found.clearance:.6g} m"
    return (
        f"{label} target {_fmt(v.target)} joint {v.name} interval "
        f"[{v.interval[0]:.6g}, {v.interval[1]:.6g}] ({v.kind}) at angle {angle:.6g}: "
        f"witness q={_fmt(found.q)}, tip error {found.error:.3g} m, clearance {clear}"
        + (f" (closest {found.closest[0]} / {found.closest[1]})" if found.closest else "")
        + ("" if hull is None else f", {hull:.6g} m on the convex hulls")
        + (", after null-space steps" if found.repaired else "")
    )


def make_search(reach: dict[str, Any], scene: Scene, repairs: int) -> Search:
    """The search with the JSON's margins, clearance and goal columns."""
    constraints = reach.get("constraints") or {}
    n = len(reach["joint_names"])
    margins = np.asarray(constraints.get("limit_margins", [0.0] * n), dtype=float)
    if margins.shape != (n,):
        raise BadInput(f"constraints.limit_margins must hold {n} numbers")
    clearance = float(constraints["clearance"]) if constraints.get("collisions") is True else None
    return Search(scene, [AXES[c] for c in reach["columns"]], margins, clearance, repairs)


def check_one(
    search: Search, reach: dict[str, Any], v: Verdict, index: int, starts: int, seed: int
) -> tuple[int, str | None]:
    """Angles tried and the line of an overturned verdict (``None`` when it stands).

    The starts come from a generator seeded by ``(seed, index)``: the answer does not depend
    on how the verdicts are shared among workers."""
    rng = np.random.default_rng([seed, index])
    angles = v.angles(reach["angle_resolution"].get(v.name, 0.0))
    for k, angle in enumerate(angles):
        found, _ = search.witness(v.target, v.joint, angle, starts, rng)
        if found is not None:
            return k + 1, _label(v, angle, found, search.hull_clearance(found.q))
    return len(angles), None


_WORKER: dict[str, Any] = {}


def _init_worker(text: str, urdf: str | None, starts: int, seed: int, repairs: int) -> None:
    reach, scene, verdicts = load(text, urdf)
    _WORKER.update(
        reach=reach,
        verdicts=verdicts,
        search=make_search(reach, scene, repairs),
        starts=starts,
        seed=seed,
    )


def _work(index: int) -> tuple[int, str | None]:
    w = _WORKER
    return check_one(w["search"], w["reach"], w["verdicts"][index], index, w["starts"], w["seed"])


def check(
    text: str,
    urdf: str | None,
    starts: int,
    seed: int,
    repairs: int,
    workers: int,
    span: slice = slice(None),
) -> tuple[list[Verdict], Search, int, int, int]:
    """Re-check every verdict (those of ``span``, in the JSON's order); print a line per
    overturned one as it is found. A verdict's answer does not depend on the span.

    Returns:
        The verdicts checked, the search (with its scene), the overturned count, the
        certified among them (bugs) and the angles tried.
    """
    reach, scene, every = load(text, urdf)
    search = make_search(reach, scene, repairs)
    indices = list(range(len(every)))[span]
    verdicts = [every[i] for i in indices]
    overturned = bugs = tried = 0
    if workers > 1 and len(verdicts) > 1:
        import multiprocessing

        pool = multiprocessing.get_context("spawn").Pool(
            workers, _init_worker, (text, urdf, starts, seed, repairs)
        )
        with pool:
            results = pool.imap(_work, indices)
            outcomes = list(_report(verdicts, results))
    else:
        results = (check_one(search, reach, every[i], i, starts, seed) for i in indices)
        outcomes = list(_report(verdicts, results))
    for v, (angles, line) in zip(verdicts, outcomes, strict=True):
        tried += angles
        overturned += line is not None
        bugs += line is not None and v.kind == "certified"
    return verdicts, search, overturned, bugs, tried


def _report(verdicts: list[Verdict], results: Any) -> Any:
    """Print each overturned line as it comes, and the progress to stderr."""
    overturned = 0
    for i, (_, (angles, line)) in enumerate(zip(verdicts, results, strict=True)):
        if line is not None:
            overturned += 1
            print(line, flush=True)
        if (i + 1) % 10 == 0 or i + 1 == len(verdicts):
            print(f"{i + 1}/{len(verdicts)} verdicts, {overturned} overturned", file=sys.stderr)
        yield angles, line


def _span(text: str) -> slice:
    try:
        a, b = text.split(":")
        return slice(int(a) if a else None, int(b) if b else None)
    except ValueError:
        raise BadInput(f"--verdicts must be A:B (verdict indices), got {text!r}") from None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reach", help="JSON of 'ftarm reach ... --json' ('-': stdin)")
    parser.add_argument("--starts", type=int, default=64, help="Random starts per angle.")
    parser.add_argument("--seed", type=int, default=0, help="Seed of the random starts.")
    parser.add_argument(
        "--repairs",
        type=int,
        default=3,
        help="Reaching but colliding solutions moved in the null space, per angle.",
    )
    parser.add_argument("--urdf", help="The URDF, for an arm that is not in the registry.")
    parser.add_argument("--workers", type=int, default=1, help="Processes sharing the verdicts.")
    parser.add_argument(
        "--verdicts",
        default=":",
        metavar="A:B",
        help="Check only the verdicts A to B-1 of the JSON's order (to share a long check).",
    )
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    try:
        if args.starts < 1 or args.repairs < 0 or args.workers < 1:
            raise BadInput("--starts and --workers must be at least 1, --repairs at least 0")
        span = _span(args.verdicts)
        text = sys.stdin.read() if args.reach == "-" else Path(args.reach).read_text()
        verdicts, search, overturned, bugs, tried = check(
            text, args.urdf, args.starts, args.seed, args.repairs, args.workers, span
        )
    except (BadInput, OSError) as exc:
        print(f"verify_reach: error: {exc}", file=sys.stderr)
        return 2
    checked = len(verdicts)
    kinds = {k: sum(v.kind == k for v in verdicts) for k in ("search", "certified")}
    pairs = len(search.scene.pair_names)
    part = "" if args.verdicts == ":" else f"verdicts {args.verdicts} of the JSON: "
    print(
        part
        + f"{checked} stranded verdicts checked ({kinds['search']} search, {kinds['certified']} "
        f"certified), {overturned} overturned ({bugs} certified: bugs); effort: {args.starts} "
        f"random starts per angle at {tried} angles, up to {args.repairs} null-space repairs "
        f"per angle, tip error < {TIP_TOLERANCE:g} m, "
        + (
            f"clear by {search.clearance:g} m on the exact meshes ({pairs} pairs)"
            if search.clearance is not None
            else "collisions not checked"
        )
        + f"; {time.perf_counter() - t0:.0f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
