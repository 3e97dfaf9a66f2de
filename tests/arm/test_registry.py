"""Tests of the robot registry (ftarm.arm.registry and the robots/*.toml files).

Every entry must load, and its fields must agree with the URDF it names (read here with
ElementTree, independently of Pinocchio) and with the rules of robots/README.md.
"""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from ftarm.arm.arm import load_arm
from ftarm.arm.registry import (
    RobotSpec,
    example_robot_data_dir,
    get_spec,
    registry,
    robot_names,
    robots_dir,
)
from ftarm.arm.tasks import resolve_task
from ftarm.exceptions import InvalidInputError, RobotNotFoundError

REQUIRED = (
    "panda",
    "xarm7",
    "talos_left_arm",
    "baxter_left_arm",
    "tiago_arm",
    "tiago_torso_arm",
    "z1",
    "ur5",
    "ur10",
    "kinova",
    "so101",
    "planar_3r",
    "planar_3r_isotropic",
    "planar_4r",
    "spatial_4r",
)

# Rows per named task, written out from robots/README.md.
TASK_M = {"position": 3, "orientation": 3, "pose": 6, "planar": 2, "planar-pose": 3}

NAMES = robot_names()


def _urdf_joints(path: Path) -> dict[str, str]:
    """Joint name -> URDF type, read with ElementTree."""
    root = ET.parse(path).getroot()
    return {j.get("name", ""): j.get("type", "") for j in root.findall("joint")}


def test_registry_is_not_empty_and_has_the_required_arms() -> None:
    missing = [r for r in REQUIRED if r not in NAMES]
    assert not missing, f"registry lacks {missing}"


def test_names_sorted_unique() -> None:
    assert list(NAMES) == sorted(NAMES)
    assert len(set(NAMES)) == len(NAMES)
    assert tuple(registry()) == NAMES


def test_names_equal_toml_stems() -> None:
    stems = sorted(p.stem for p in robots_dir().glob("*.toml"))
    assert stems, f"no TOML files in {robots_dir()}"
    assert list(NAMES) == stems


def test_robots_dir_is_the_checkout_folder() -> None:
    folder = robots_dir()
    assert folder.is_dir()
    assert (folder / "panda.toml").is_file()
    assert (folder / "README.md").is_file()


@pytest.mark.parametrize("name", NAMES)
def test_name_is_lowercase_identifier(name: str) -> None:
    assert name == name.lower()
    assert all(c.isascii() and (c.isalnum() or c == "_") for c in name)


@pytest.mark.parametrize("name", NAMES)
def test_entry_fields(name: str) -> None:
    spec = get_spec(name)
    assert isinstance(spec, RobotSpec)
    assert spec.name == name
    assert spec.source in ("example-robot-data", "ftarm")
    assert spec.urdf.is_absolute()
    assert spec.urdf.is_file(), f"{name}: URDF {spec.urdf} does not exist"
    assert spec.description.strip()
    assert spec.origin.strip()
    assert spec.length > 0 and np.isfinite(spec.length)
    assert len(spec.joints) == len(set(spec.joints)) > 0
    if spec.source == "ftarm":
        assert robots_dir() in spec.urdf.parents
    else:
        assert example_robot_data_dir() in spec.urdf.parents


@pytest.mark.parametrize("name", NAMES)
def test_entry_joints_and_locked_match_the_urdf(name: str) -> None:
    spec = get_spec(name)
    types = _urdf_joints(spec.urdf)
    movable = {j for j, t in types.items() if t in ("revolute", "continuous", "prismatic")}
    for j in spec.joints:
        assert j in movable, f"{name}: arm joint {j!r} is not a movable URDF joint"
    assert not set(spec.fixed) & set(spec.joints)
    # README: [fixed] lists every non-fixed URDF joint that is not an arm joint
    assert set(spec.fixed) == movable - set(spec.joints)


@pytest.mark.parametrize("name", NAMES)
def test_entry_loads(name: str) -> None:
    spec = get_spec(name)
    arm = load_arm(name)
    assert arm.name == name
    assert arm.tip == spec.tip
    assert arm.joint_names == spec.joints
    assert arm.n == len(spec.joints)
    assert arm.task.name == spec.task
    assert arm.length == spec.length
    assert arm.kin.model.nv == arm.n
    assert arm.kin.model.existFrame(spec.tip)
    J = arm.jacobian(arm.pose("ready"))
    assert J.shape == (arm.m, arm.n)
    assert np.all(np.isfinite(J))


@pytest.mark.parametrize("name", NAMES)
def test_default_task_resolves(name: str) -> None:
    spec = get_spec(name)
    assert spec.task in TASK_M
    t = resolve_task(spec.task, spec.length)
    assert t.m == TASK_M[spec.task]
    assert load_arm(name).m == TASK_M[spec.task]


@pytest.mark.parametrize("name", NAMES)
def test_named_poses_have_n_values_inside_limits(name: str) -> None:
    spec = get_spec(name)
    arm = load_arm(name)
    assert "ready" in spec.poses, f"{name} has no 'ready' pose"
    poses = {**spec.poses, **arm.poses}
    for pose_name, values in poses.items():
        assert len(values) == arm.n, f"{name}.{pose_name}"
        q = np.asarray(values, dtype=float)
        arm.check_q(q)  # raises if outside the limits
        np.testing.assert_array_equal(arm.pose(pose_name), q)
    for pose_name, values in spec.poses.items():
        assert arm.poses[pose_name] == tuple(values)


@pytest.mark.parametrize("name", NAMES)
def test_zero_pose_given_when_inside_limits(name: str) -> None:
    arm = load_arm(name)
    zero_inside = bool(np.all(((arm.lower <= 0) & (arm.upper >= 0)) | arm.kin.continuous))
    if zero_inside:
        np.testing.assert_array_equal(arm.pose("zero"), np.zeros(arm.n))
    else:
        assert "zero" not in get_spec(name).poses


@pytest.mark.parametrize("name", NAMES)
def test_ready_pose_is_full_rank_for_default_task(name: str) -> None:
    arm = load_arm(name)
    J = arm.jacobian(arm.pose("ready"))
    s = np.linalg.svd(J, compute_uv=False)
    assert s[-1] > 1e-3 * s[0], f"{name}: 'ready' is (nearly) singular, sigma = {s}"


@pytest.mark.parametrize("name", NAMES)
def test_locked_values_inside_limits(name: str) -> None:
    spec = get_spec(name)
    root = ET.parse(spec.urdf).getroot()
    for joint in root.findall("joint"):
        jname = joint.get("name")
        if jname not in spec.fixed or joint.get("type") == "continuous":
            continue
        limit = joint.find("limit")
        assert limit is not None, f"{name}: {jname} has no <limit>"
        lo, hi = float(limit.get("lower", "0")), float(limit.get("upper", "0"))
        assert lo - 1e-9 <= spec.fixed[jname] <= hi + 1e-9, f"{name}: {jname}"


def test_kinova_has_no_zero_pose_and_continuous_joints() -> None:
    arm = load_arm("kinova")
    types = _urdf_joints(get_spec("kinova").urdf)
    expected = np.array([types[j] == "continuous" for j in arm.joint_names])
    assert expected.tolist() == [True, False, False, True, False, True]
    np.testing.assert_array_equal(arm.kin.continuous, expected)
    assert "zero" not in arm.poses


def test_example_robot_data_dir_found() -> None:
    folder = example_robot_data_dir()
    assert folder.is_dir()
    assert folder.name == "robots"
    assert (folder / "panda_description").is_dir()
    assert any((folder / "panda_description").rglob("*.urdf"))


def test_example_robot_data_dir_found_without_environment_variables(tmp_path: Path) -> None:
    code = (
        "import json, ftarm.arm.registry as r; d = r.example_robot_data_dir(); "
        "print(json.dumps([str(d), (d / 'panda_description').is_dir()]))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        env={},
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    folder, has_panda = json.loads(result.stdout.strip().splitlines()[-1])
    assert has_panda
    assert Path(folder) == example_robot_data_dir()


def test_get_spec_typo_suggests_panda() -> None:
    with pytest.raises(RobotNotFoundError) as exc:
        get_spec("pnda")
    msg = str(exc.value)
    assert "'pnda'" in msg
    assert "panda" in msg
    assert isinstance(exc.value, InvalidInputError)


def test_get_spec_unknown_lists_choices() -> None:
    with pytest.raises(RobotNotFoundError) as exc:
        get_spec("zzzzqqqq")
    assert "ur5" in str(exc.value)


def test_registry_is_cached_and_consistent() -> None:
    assert registry() is registry()
    for name in NAMES:
        assert get_spec(name) is registry()[name]


def test_own_entry_is_a_registry_arm_on_its_own_urdf(tmp_path: Path) -> None:
    import pinocchio as pin

    from ftarm.arm.arm import Arm
    from ftarm.arm.registry import own_entry

    spec = get_spec("ur5")
    arm = load_arm("ur5")
    assert own_entry(arm) is spec and own_entry(arm.kin) is spec
    assert own_entry(load_arm(str(spec.urdf))) is None  # the same file by path: named "ur5_robot"
    copy = tmp_path / "ur5.urdf"  # a registry name on another file
    copy.write_text(spec.urdf.read_text(encoding="utf-8"), encoding="utf-8")
    assert own_entry(load_arm(str(copy), tip=spec.tip)) is None
    held = Arm.from_pinocchio(pin.buildModelFromUrdf(str(spec.urdf)), spec.tip, name="ur5")
    assert own_entry(held) is None  # a model in memory, whatever its name
