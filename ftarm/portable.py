"""Arms as data: the URDF text and the arguments that built an arm, rebuilt the same anywhere.

A sweep sent to a Dask cluster runs on machines that have ftarm installed but not the user's
files (their URDF, the project's checkout). :class:`PortableArm` carries what it takes to
build the same arm there: the URDF text, the tip, the arm joints, the values of the locked
joints and the task space. On the client it is checked once to rebuild a Pinocchio model
equal to the arm's own (``pin.Model.__eq__``); on a worker it is built once per process and
cached by its digest, and a probe Jacobian computed on the client must come out bit for bit
the same, so a worker whose Pinocchio or numba differs fails loudly instead of answering
differently.

Only kinematics travels: meshes are not needed for Jacobians.
"""

from __future__ import annotations

import dataclasses
import hashlib
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ftarm.arm import Arm, ArmModel, load_arm
from ftarm.exceptions import ModelError
from ftarm.tasks import TaskSpace
from ftarm.urdf import read_urdf


@dataclass(frozen=True)
class PortableArm:
    """What it takes to rebuild an :class:`~ftarm.arm.Arm` in another process.

    Build one with :meth:`of`; :meth:`build` gives the arm back.

    Attributes:
        name: The arm's name (registry name or URDF file stem).
        urdf_xml: The URDF text the arm was built from.
        source: Where the text came from on the client (for messages only).
        tip: Tip frame.
        joints: Arm joints, root to tip.
        locked: ``(joint, value)`` of every locked one-coordinate or continuous joint
            [rad or m].
        default_length: The arm's default characteristic length [m] (it bounds prismatic
            joints without limits).
        task: The task space of the arm.
        poses: Named poses ``(name, q)`` [rad or m].
        description: One line.
        default_task: Task used when none is given.
        probe: The task Jacobians at the middle of the limits and at the limits, computed on
            the client, ``(3, m, n)`` (unitless).
    """

    name: str
    urdf_xml: str = field(repr=False)
    source: str
    tip: str
    joints: tuple[str, ...]
    locked: tuple[tuple[str, float], ...]
    default_length: float
    task: TaskSpace
    poses: tuple[tuple[str, tuple[float, ...]], ...]
    description: str
    default_task: str
    probe: NDArray[np.float64] = field(repr=False)

    @classmethod
    def of(cls, arm: Arm) -> PortableArm:
        """The portable form of ``arm``, checked to rebuild an equal Pinocchio model.

        Raises:
            ModelError: if the URDF cannot be read again, or rebuilding it does not give the
                same model (the arm was changed after it was loaded).
        """
        kin = arm.kin
        full = kin.full_model
        locked = []
        for name, value in kin.locked.items():
            joint = full.joints[full.getJointId(name)]
            if joint.nq <= 2:  # floating and planar joints stay at their neutral placement
                locked.append((name, float(value)))
        portable = cls(
            name=arm.name,
            urdf_xml=read_urdf(kin.urdf).xml,
            source=str(kin.urdf),
            tip=arm.tip,
            joints=tuple(arm.joint_names),
            locked=tuple(sorted(locked)),
            default_length=float(kin.default_length),
            task=arm.task,
            poses=tuple(sorted((k, tuple(v)) for k, v in kin.poses.items())),
            description=kin.description,
            default_task=kin.default_task,
            probe=_probe(arm),
        )
        rebuilt = portable._rebuild()
        if not (rebuilt.model == kin.model):
            raise ModelError(
                f"{arm.name} cannot be sent to other processes: rebuilding it from "
                f"{kin.urdf} gives another model (was the file changed after loading?)"
            )
        return portable

    @property
    def digest(self) -> str:
        """SHA-256 prefix of everything that defines the arm and its probe: the key of the
        build cache."""
        h = hashlib.sha256(self.urdf_xml.encode())
        h.update(repr((self.tip, self.joints, self.locked, self.default_length)).encode())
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
                arm = Arm(kin, self.task)
                here = _probe(arm)
                if not np.array_equal(here, self.probe):
                    err = float(np.max(np.abs(here - self.probe)))
                    raise ModelError(
                        f"{self.name} gives other Jacobians in this process than where it was "
                        f"loaded (largest difference {err:.3g}); install the same versions of "
                        "ftarm, pin and numba everywhere"
                    )
                _BUILT[key] = kin
        return Arm(kin, self.task)

    def _rebuild(self) -> ArmModel:
        with tempfile.TemporaryDirectory(prefix="ftarm-arm-") as folder:
            path = Path(folder) / "arm.urdf"
            path.write_text(self.urdf_xml, encoding="utf-8")
            arm = load_arm(
                path,
                tip=self.tip,
                joints=self.joints,
                task=self.default_task,
                length=self.default_length,
                locked=dict(self.locked),
            )
        return dataclasses.replace(
            arm.kin,
            name=self.name,
            urdf=Path(self.source),
            poses={k: tuple(v) for k, v in self.poses},
            description=self.description,
            default_task=self.default_task,
            default_length=self.default_length,
        )


def _probe(arm: Arm) -> NDArray[np.float64]:
    """Task Jacobians at three fixed poses: a fingerprint of the model and the kernels."""
    lo, hi = arm.kin.lower, arm.kin.upper
    Q = np.stack((0.5 * (lo + hi), 0.25 * lo + 0.75 * hi, 0.75 * lo + 0.25 * hi))
    return np.asarray(arm.jacobians(Q), dtype=float)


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
