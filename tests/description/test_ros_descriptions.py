"""Descriptions no one here wrote: rtb-data's ROS xacros load without ROS and unedited.

rtb-data ships ROS description packages under other folder names (``kuka_kr6/`` holds
``kuka_kr6_support``, ``abb_irb140_description/`` holds ``abb_irb140``), with
``$(find PKG)`` includes and ``package://PKG/...`` meshes. Each must give the arm that
Pinocchio builds from a copy expanded by the ``xacro`` package itself (its ``$(find)`` given
the package folders by hand, Pinocchio given them as ``package_dirs``): the same joints,
Jacobians and measures at seeded random poses, and the same number of meshes.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import rtbdata
from cli_helpers import assert_one_line_error, run

from ftarm import Arm, fault_tolerance, load_arm
from ftarm.exceptions import PackageNotFoundError

XACRO = Path(rtbdata.__file__).parent / "xacro"
KUKA = XACRO / "kuka_description"

#: Each description, and the folder of every package it names.
CASES = {
    "kr6": (
        KUKA / "kuka_kr6" / "urdf" / "kr6r700sixx.xacro",
        {"kuka_kr6_support": KUKA / "kuka_kr6", "kuka_resources": KUKA / "kuka_resources"},
    ),
    "irb140": (
        XACRO / "abb_irb140_description" / "urdf" / "irb140.xacro",
        {"abb_irb140": XACRO / "abb_irb140_description"},
    ),
    "iiwa14": (
        KUKA / "kuka_lbr_iiwa" / "urdf" / "lbr_iiwa_14_r820.xacro",
        {
            "kuka_lbr_iiwa_support": KUKA / "kuka_lbr_iiwa",
            "kuka_resources": KUKA / "kuka_resources",
            "kuka_description": KUKA,  # its collision meshes name the collection
        },
    ),
    "puma560": (
        XACRO / "unimation_puma560_description" / "urdf" / "puma560_robot.urdf.xacro",
        {"unimation_puma560_description": XACRO / "unimation_puma560_description"},
    ),
}


def assert_same_arm(a: Arm, b: Arm, seed: int, count: int = 16) -> None:
    """Same joints, limits, Jacobians and measures at seeded random poses."""
    assert a.joint_names == b.joint_names
    np.testing.assert_allclose(a.lower, b.lower, atol=1e-12)
    np.testing.assert_allclose(a.upper, b.upper, atol=1e-12)
    Q = np.random.default_rng(seed).uniform(a.lower, a.upper, size=(count, a.n))
    np.testing.assert_allclose(a.jacobians(Q), b.jacobians(Q), atol=1e-12)
    fa, fb = fault_tolerance(a.jacobians(Q)), fault_tolerance(b.jacobians(Q))
    np.testing.assert_allclose(fa.locked_sigma_min, fb.locked_sigma_min, atol=1e-12)


@pytest.fixture(autouse=True)
def _no_ros(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)


def expanded_by_xacro(
    path: Path, packages: dict[str, Path], folder: Path, monkeypatch: pytest.MonkeyPatch
) -> tuple[Path, Path]:
    """The description expanded by the xacro package itself, and a folder of links named
    after its packages (what Pinocchio's ``package_dirs`` expects)."""
    import xacro
    import xacro.substitution_args

    monkeypatch.setattr(xacro.substitution_args, "_eval_find", lambda name: str(packages[name]))
    urdf = folder / f"{path.stem}.urdf"
    urdf.write_text(xacro.process_file(str(path)).toxml(), encoding="utf-8")
    links = folder / "packages"
    links.mkdir()
    for name, target in packages.items():
        (links / name).symlink_to(target, target_is_directory=True)
    return urdf, links


@pytest.mark.parametrize("case", sorted(CASES))
def test_loads_like_pinocchio_from_an_expanded_copy(
    case: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path, packages = CASES[case]
    arm = load_arm(path)
    urdf, links = expanded_by_xacro(path, packages, tmp_path, monkeypatch)
    model, _, visual = pin.buildModelsFromUrdf(str(urdf), package_dirs=[str(links)])
    reference = Arm.from_pinocchio(model, arm.tip, joints=arm.joint_names, geometry=visual)
    assert_same_arm(arm, reference, seed=7)
    assert arm.kin.visual_geometry().ngeoms == visual.ngeoms > 0
    renamed = {n for n, folder in packages.items() if folder.name != n}
    assert len(arm.notes) == len(renamed)  # one note per renamed package, none otherwise
    for name in renamed:
        assert any(repr(name) in note for note in arm.notes)


def test_package_given_by_hand_takes_no_note() -> None:
    path, packages = CASES["kr6"]
    assert load_arm(path, packages=packages).notes == ()
    only_support = {"kuka_kr6_support": KUKA / "kuka_kr6"}  # kuka_resources: by folder name
    assert load_arm(path, package_dirs=[KUKA], packages=only_support).notes == ()


def test_copied_tree_without_a_package_names_the_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """kuka_kr6 copied alone: kuka_resources is nowhere near; the error says what to add."""
    copy = tmp_path / "mine" / "kr6_renamed"
    shutil.copytree(KUKA / "kuka_kr6", copy)
    top = copy / "urdf" / "kr6r700sixx.xacro"
    with pytest.raises(PackageNotFoundError, match="'kuka_resources'"):
        load_arm(top)
    status, _, err = run(capsys, "audit", "--urdf", str(top))
    assert status == 2
    assert_one_line_error(err)
    assert "--package kuka_resources=DIR" in err and "--package-dir" in err
    given = ("--package", f"kuka_resources={KUKA / 'kuka_resources'}")
    status, _, err = run(capsys, "audit", "--urdf", str(top), *given)
    assert status == 0, err
    notes = [line for line in err.splitlines() if line.startswith("ftarm: note:")]
    assert len(notes) == 1 and "kuka_kr6_support" in notes[0] and "kr6_renamed" in notes[0]


def test_copied_tree_with_two_candidates_names_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Two copies of the renamed package near the description: ftarm does not guess."""
    shutil.copytree(KUKA / "kuka_kr6", tmp_path / "kuka_kr6")
    shutil.copytree(KUKA / "kuka_kr6", tmp_path / "kuka_kr6_old")
    shutil.copytree(KUKA / "kuka_resources", tmp_path / "kuka_resources")
    top = tmp_path / "kuka_kr6" / "urdf" / "kr6r700sixx.xacro"
    status, _, err = run(capsys, "audit", "--urdf", str(top))
    assert status == 2
    assert_one_line_error(err)
    assert "2 folders hold urdf/kr6r700sixx_macro.xacro" in err
    assert "--package kuka_kr6_support=" in err
    given = ("--package", f"kuka_kr6_support={tmp_path / 'kuka_kr6'}")
    status, _, err = run(capsys, "audit", "--urdf", str(top), *given)
    assert status == 0, err
