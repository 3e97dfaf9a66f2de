"""Arms as data: what built an arm, rebuilt the same in another process.

A sweep sent to a Dask cluster runs on machines that have ftarm installed but not the user's
files (their URDF, the project's checkout). :class:`PortableArm` carries what it takes to
build the same arm there: the URDF text (xacro already expanded), or the whole robot's
Pinocchio model when there is no URDF (MJCF files, models given in memory), and the tip, the
arm joints, the values of the fixed joints, the task space and the defaults.

On the client it is checked once to rebuild a reduced model equal to the arm's own
(``pin.Model.__eq__``) with the same limits; in a worker it is built once per process and
cached by its digest, and probe Jacobians computed on the client must come out bit for bit
the same, so a worker whose Pinocchio or numba differs fails loudly instead of answering
differently.

Meshes do not travel. For a registry arm on its own URDF, a worker takes the URDF's path, its
meshes, SRDF and default cell from its own installed registry, so the collision checks of
the constrained search are the same there. For another URDF, the workers resolve mesh URIs
in the client's folders, which then must exist at the same paths (a shared file system).
"""

from __future__ import annotations

import hashlib
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ftarm.arm.arm import Arm, ArmDefaults, ArmModel
from ftarm.arm.model import attach_tool, build_arm_model
from ftarm.arm.tasks import TaskSpace
from ftarm.description.packages import PackageSearch
from ftarm.exceptions import ModelError


@dataclass(frozen=True)
class PortableArm:
    """What it takes to rebuild an :class:`~ftarm.arm.arm.Arm` in another process.

    Build one with :meth:`of`; :meth:`build` gives the arm back.

    Attributes:
        name: The arm's name.
        xml: The URDF text of the whole robot, or ``None`` when there is none.
        full: The whole robot's ``pin.Model`` when there is no URDF text, else ``None``.
        format: Where the model came from (``"urdf"``, ``"xacro"``, ``"mjcf"``,
            ``"pinocchio"``).
        tip: Tip frame.
        joints: Arm joints, root to tip.
        fixed: ``(joint, value)`` of every fixed one-coordinate or continuous joint
            [rad or m].
        length: The length [m] that bounded prismatic joints without limits.
        task: The task space.
        defaults: Named poses and defaults.
        probe: Task Jacobians at three fixed poses, computed on the client, ``(3, m, n)``.
        registry: The registry name when the arm is a registry arm on its own URDF: the
            worker then takes the URDF's path, meshes, SRDF and default cell from its own
            installed registry (what the collision checks need), else ``None``.
        package_dirs: The client's mesh folders, used for an arm outside the registry (its
            meshes must then be at the same paths on the workers).
        collision: The collision ``pin.GeometryModel`` given with an in-memory model (it
            travels with it, meshes included), else ``None``.
        packages: ``(NAME, DIR)`` of the ROS packages the client named or found
            (:class:`ftarm.description.packages.PackageSearch`), for the same meshes.
        package_roots: The folders of ROS packages the client was given.
        tool: The tool on the tip (``Arm.with_tool``), re-attached after the rebuild, or
            ``None``.
    """

    name: str
    xml: str | None = field(repr=False)
    full: Any = field(repr=False)
    format: str
    tip: str
    joints: tuple[str, ...]
    fixed: tuple[tuple[str, float], ...]
    length: float
    task: TaskSpace
    defaults: ArmDefaults = field(repr=False)
    probe: NDArray[np.float64] = field(repr=False)
    registry: str | None = None
    package_dirs: tuple[str, ...] = ()
    collision: Any = field(default=None, repr=False)
    packages: tuple[tuple[str, str], ...] = ()
    package_roots: tuple[str, ...] = ()
    tool: tuple[float, ...] | None = None

    @classmethod
    def of(cls, arm: Arm) -> PortableArm:
        """The portable form of ``arm``, checked to rebuild the same reduced model.

        Raises:
            ModelError: if rebuilding does not give the same model and limits.
        """
        kin = arm.kin
        full = kin.full_model
        fixed = []
        for name, value in kin.fixed.items():
            if full.joints[full.getJointId(name)].nq <= 2:  # floating, planar: neutral
                fixed.append((name, float(value)))
        from ftarm.arm.registry import own_entry

        spec = own_entry(arm)
        d = arm.defaults
        search = kin.packages
        portable = cls(
            name=arm.name,
            xml=kin.xml,
            full=None if kin.xml is not None else full,
            format=kin.format,
            tip=kin.description_tip,
            joints=tuple(arm.joint_names),
            fixed=tuple(sorted(fixed)),
            length=float(d.length),
            task=arm.task,
            defaults=ArmDefaults(
                {k: tuple(v) for k, v in d.poses.items()}, d.description, d.task, d.length
            ),
            probe=_probe(arm),
            registry=None if spec is None else spec.name,
            package_dirs=tuple(str(p) for p in kin.package_dirs),
            collision=kin.collision,
            packages=tuple((n, str(p)) for n, p in search.packages) if search else (),
            package_roots=tuple(str(p) for p in search.package_dirs) if search else (),
            tool=kin.tool,
        )
        back = portable._rebuild()
        same = (
            back.model == kin.model
            and np.array_equal(back.lower, kin.lower)
            and np.array_equal(back.upper, kin.upper)
        )
        if not same:
            raise ModelError(
                f"{arm.name} cannot be sent to other processes: rebuilding it from its "
                "description gives another model"
            )
        return portable

    @property
    def digest(self) -> str:
        """SHA-256 prefix of everything that defines the arm and its probe: the key of the
        build cache."""
        h = hashlib.sha256((self.xml or "").encode())
        if self.full is not None:
            h.update(str(self.full).encode())
        h.update(repr((self.name, self.tip, self.joints, self.fixed, self.length)).encode())
        h.update(repr((self.registry, self.package_dirs)).encode())
        if self.collision is not None:
            h.update(str(self.collision).encode())
        h.update(repr((self.packages, self.package_roots, self.tool)).encode())
        h.update(repr((self.task.name, self.task.rows, self.task.length)).encode())
        h.update(np.ascontiguousarray(self.probe).tobytes())
        return h.hexdigest()[:16]

    def build(self) -> Arm:
        """The arm, built once per process (cached by :attr:`digest`).

        Raises:
            ModelError: if this process computes other Jacobians than the client did (another
                Pinocchio, numba or CPU).
        """
        key = self.digest
        with _LOCK:
            kin = _BUILT.get(key)
            if kin is None:
                kin = self._rebuild()
                here = _probe(Arm(kin, self.task, self.defaults))
                if not np.array_equal(here, self.probe):
                    err = float(np.max(np.abs(here - self.probe)))
                    raise ModelError(
                        f"{self.name} gives other Jacobians in this process than where it was "
                        f"loaded (largest difference {err:.3g}); install the same versions of "
                        "ftarm, pin and numba everywhere"
                    )
                _BUILT[key] = kin
        return Arm(kin, self.task, self.defaults)

    def _rebuild(self) -> ArmModel:
        if self.xml is not None:
            try:
                full = pin.buildModelFromXML(self.xml)
            except Exception as exc:  # Pinocchio's own RuntimeError/ValueError
                raise ModelError(f"Pinocchio cannot rebuild {self.name}: {exc}") from None
        else:
            full = self.full
        urdf, dirs = None, tuple(Path(p) for p in self.package_dirs)
        spec = None
        if self.registry is not None:
            from ftarm.arm.registry import get_spec

            spec = get_spec(self.registry)
            urdf, dirs = spec.urdf, spec.package_dirs
        kin = build_arm_model(
            full,
            name=self.name,
            tip=self.tip,
            joints=self.joints,
            fixed=dict(self.fixed),
            length=self.length,
            label=self.name,
            urdf=urdf,
            package_dirs=dirs,
            xml=self.xml,
            format=self.format,
            collision=self.collision,
            entry=spec,
            packages=PackageSearch(
                tuple((n, Path(p)) for n, p in self.packages),
                tuple(Path(p) for p in self.package_roots),
            ),
        )
        return kin if self.tool is None else attach_tool(kin, self.tool)


def _probe(arm: Arm) -> NDArray[np.float64]:
    """Task Jacobians at three fixed poses, by the compiled kernels the chunks use: a
    fingerprint of the model and the kernels."""
    lo, hi = arm.kin.lower, arm.kin.upper
    Q = np.stack((0.5 * (lo + hi), 0.25 * lo + 0.75 * hi, 0.75 * lo + 0.25 * hi))
    return np.asarray(arm.jacobians(Q, method="compiled"), dtype=float)


_BUILT: dict[str, ArmModel] = {}
_LOCK = threading.Lock()


def build_cache_size() -> int:
    """How many distinct arms this process has built (for tests and diagnostics)."""
    return len(_BUILT)


def as_arm(arm: Arm | PortableArm) -> Arm:
    """The arm itself: ``arm``, or ``arm`` built in this process if it is portable."""
    return arm.build() if isinstance(arm, PortableArm) else arm


def ship(arm: Arm, in_process: bool) -> Arm | PortableArm:
    """What to hand a sweep's chunks: the arm itself in this process, else its portable form."""
    return arm if in_process else PortableArm.of(arm)
