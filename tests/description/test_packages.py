"""Tests of ROS packages without ROS: ``package://`` and ``$(find)`` from one resolver.

Each test builds a small tree of packages in a temporary folder: a xacro arm whose body is
included with ``$(find arm_support)`` and whose link has a ``package://`` mesh.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from cli_helpers import assert_one_line_error, run

from ftarm import load_arm
from ftarm.cli import error_message
from ftarm.description.packages import PackageResolver, PackageSearch
from ftarm.exceptions import ModelError, PackageNotFoundError

TOP = """<?xml version="1.0"?>
<robot name="arm2" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(find arm_support)/urdf/body.xacro"/>
  <xacro:body/>
</robot>
"""

BODY = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="body">
    <link name="base"><visual><geometry>
      <mesh filename="package://arm_support/meshes/base.stl"/></geometry></visual></link>
    <link name="l1"/><link name="tip"/>
    <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
      <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
      <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
    <joint name="j2" type="revolute"><parent link="l1"/><child link="tip"/>
      <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
      <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  </xacro:macro>
</robot>
"""


def _stl() -> bytes:
    """A one-triangle binary STL."""
    header = b"\0" * 80 + (1).to_bytes(4, "little")
    triangle = b"\0" * 12 + b"".join(
        v.to_bytes(4, "little") for v in (0, 0, 0, 0x3F800000, 0, 0, 0, 0x3F800000, 0)
    )
    return header + triangle + b"\0\0"


def _package(folder: Path, name: str | None = None) -> Path:
    """The ``arm_support`` package in ``folder``; ``name`` writes a package.xml."""
    (folder / "urdf").mkdir(parents=True)
    (folder / "meshes").mkdir()
    (folder / "urdf" / "body.xacro").write_text(BODY)
    (folder / "meshes" / "base.stl").write_bytes(_stl())
    if name is not None:
        (folder / "package.xml").write_text(f"<package><name>{name}</name></package>")
    return folder


def _top(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "arm.urdf.xacro").write_text(TOP)
    return folder / "arm.urdf.xacro"


@pytest.fixture(autouse=True)
def _no_ros(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)


def _loads(path: Path, **kwargs: object) -> tuple[str, ...]:
    arm = load_arm(path, **kwargs)  # type: ignore[arg-type]
    assert arm.joint_names == ("j1", "j2")
    assert arm.kin.visual_geometry().ngeoms == 1  # the package:// mesh resolved
    return arm.notes


def test_named_package(tmp_path: Path) -> None:
    pkg = _package(tmp_path / "elsewhere" / "whatever")
    assert _loads(_top(tmp_path / "desc"), packages={"arm_support": pkg}) == ()


def test_package_dir_by_manifest_and_by_folder_name(tmp_path: Path) -> None:
    _package(tmp_path / "ws" / "src" / "renamed", name="arm_support")
    top = _top(tmp_path / "desc")
    assert _loads(top, package_dirs=[tmp_path / "ws" / "src"]) == ()
    assert _loads(top, package_dirs=[tmp_path / "ws"]) == ()  # a grandchild
    _package(tmp_path / "root" / "arm_support")
    assert _loads(top, package_dirs=[tmp_path / "root"]) == ()


def test_ros_package_path_and_ament_prefix_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    top = _top(tmp_path / "desc")
    _package(tmp_path / "ros" / "arm_support")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ros"))
    assert _loads(top) == ()
    monkeypatch.delenv("ROS_PACKAGE_PATH")
    _package(tmp_path / "install" / "share" / "arm_support")
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"/nonexistent{os.pathsep}{tmp_path / 'install'}")
    assert _loads(top) == ()


def test_ancestor_and_sibling_named_after_the_package(tmp_path: Path) -> None:
    pkg = _package(tmp_path / "arm_support")
    assert _loads(_top(pkg / "robots")) == ()  # the description inside its package
    _package(tmp_path / "ws" / "arm_support")
    assert _loads(_top(tmp_path / "ws" / "arm_description" / "urdf")) == ()


def test_search_order_named_first(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    first = _package(tmp_path / "a" / "arm_support")
    second = _package(tmp_path / "b" / "arm_support")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "b"))
    search = PackageSearch.of({"arm_support": first}, [tmp_path / "b"])
    assert PackageResolver(search).find("arm_support") == first
    assert PackageResolver(PackageSearch.of(None, [tmp_path / "a"])).find("arm_support") == first
    assert PackageResolver(PackageSearch.of()).find("arm_support") == second


def test_renamed_folder_is_found_with_a_note(tmp_path: Path) -> None:
    _package(tmp_path / "collection" / "arm")  # holds arm_support's files
    notes = _loads(_top(tmp_path / "collection" / "arm" / "urdf"))
    assert len(notes) == 1
    assert "'arm_support'" in notes[0] and "urdf/body.xacro" in notes[0]
    assert str((tmp_path / "collection" / "arm").resolve()) in notes[0]


def test_renamed_folder_on_the_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _package(tmp_path / "collection" / "arm")
    top = _top(tmp_path / "collection" / "arm" / "urdf")
    status, _, err = run(capsys, "audit", "--urdf", str(top), "--task", "position")
    assert status == 0, err
    notes = [line for line in err.splitlines() if line.startswith("ftarm: note:")]
    assert len(notes) == 1 and "arm_support" in notes[0]


def test_two_candidates_name_the_package_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _package(tmp_path / "collection" / "arm_a")
    _package(tmp_path / "collection" / "arm_b")
    top = _top(tmp_path / "collection" / "desc")
    with pytest.raises(PackageNotFoundError) as info:
        load_arm(top)
    message = error_message(info.value)
    assert "--package arm_support=" in message and "--package-dir" in message
    assert "ROS_PACKAGE_PATH" in message and "AMENT_PREFIX_PATH" in message
    assert "2 folders hold urdf/body.xacro" in message
    status, _, err = run(capsys, "audit", "--urdf", str(top), "--task", "position")
    assert status == 2
    assert_one_line_error(err)
    assert "--package arm_support=" in err and "`" not in err
    folder = tmp_path / "collection" / "arm_b"
    given = ("--package", f"arm_support={folder}")
    status, _, err = run(capsys, "audit", "--urdf", str(top), "--task", "position", *given)
    assert status == 0, err


def test_no_candidate(tmp_path: Path) -> None:
    with pytest.raises(
        PackageNotFoundError, match=r"no folder near the description holds urdf/body\.xacro"
    ):
        load_arm(_top(tmp_path / "desc"))


def test_bad_settings(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ModelError, match="`packages` gives arm_support="):
        PackageSearch.of({"arm_support": tmp_path / "missing"})
    with pytest.raises(ModelError, match="`package_dirs` has"):
        PackageSearch.of(None, [tmp_path / "missing"])
    status, _, err = run(capsys, "audit", "--urdf", "x.urdf", "--package", "nodir")
    assert status == 2 and "NAME=DIR" in err


def test_symlinked_package_inside_the_roots(tmp_path: Path) -> None:
    """colcon --symlink-install: the install tree's package is a link into the sources."""
    source = _package(tmp_path / "ws" / "src" / "arm_support")
    share = tmp_path / "ws" / "install" / "share"
    share.mkdir(parents=True)
    (share / "arm_support").symlink_to(source, target_is_directory=True)
    top = _top(tmp_path / "desc")
    assert _loads(top, package_dirs=[share]) == ()


def test_mesh_package_of_a_plain_urdf(tmp_path: Path) -> None:
    """A URDF (no xacro) whose meshes are in a renamed package: found, with a note."""
    _package(tmp_path / "collection" / "arm")
    urdf = BODY.replace('<xacro:macro name="body">', "").replace("</xacro:macro>", "")
    path = tmp_path / "collection" / "desc" / "arm.urdf"
    path.parent.mkdir()
    path.write_text(urdf.replace("<robot ", '<robot name="arm2" '))
    notes = _loads(path)
    assert len(notes) == 1 and "meshes/base.stl" in notes[0]


INCLUDES = """<?xml version="1.0"?>
<robot name="arm2" xmlns:xacro="http://www.ros.org/wiki/xacro">
  {body}
  <link name="base"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="tip"/>
    <origin xyz="0 0 ${{reach}}"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
</robot>
"""

PROPERTY = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="reach" value="0.4"/>
</robot>
"""


def _xacro(folder: Path, body: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "arm.xacro"
    path.write_text(INCLUDES.format(body=body))
    return path


@pytest.mark.parametrize(
    "body",
    [
        '<xacro:include filename="{secret}"/>',
        '<xacro:include filename="../secret/props.xacro"/>',
        '<xacro:include filename="$(find secret)/props.xacro"/>',
        '<xacro:include filename="link.xacro"/>',
        '<xacro:include filename="{secret_dir}/*.xacro"/>',
        '<xacro:property name="c" value="${{xacro.load_yaml(\'{yaml}\')}}"/>'
        '<xacro:property name="reach" value="${{c.reach}}"/>',
    ],
    ids=["absolute", "dotdot", "find-given-outside", "link-out", "glob", "yaml"],
)
def test_files_outside_the_named_folders_are_refused(tmp_path: Path, body: str) -> None:
    secret_dir = tmp_path / "secret"
    secret_dir.mkdir()
    (secret_dir / "props.xacro").write_text(PROPERTY)
    (secret_dir / "c.yaml").write_text("reach: 0.4\n")
    desc = tmp_path / "desc"
    desc.mkdir()
    (desc / "link.xacro").symlink_to(secret_dir / "props.xacro")
    text = body.format(
        secret=secret_dir / "props.xacro", secret_dir=secret_dir, yaml=secret_dir / "c.yaml"
    )
    path = _xacro(desc, text)
    packages = {"secret": secret_dir} if "find secret" in body else None
    if packages:  # a package given: inside; the same file reached otherwise is refused
        assert load_arm(path, packages=packages).n == 1
        return
    with pytest.raises(ModelError, match="outside the description's folder") as info:
        load_arm(path)
    assert "secret" in str(info.value) and "\n" not in str(info.value)


def test_files_inside_the_named_folders_are_read(tmp_path: Path) -> None:
    pkg = tmp_path / "props_pkg"
    pkg.mkdir()
    (pkg / "props.xacro").write_text(PROPERTY)
    (pkg / "c.yaml").write_text("reach: 0.4\n")
    desc = tmp_path / "desc"
    (desc / "sub").mkdir(parents=True)
    (desc / "sub" / "props.xacro").write_text(PROPERTY)
    (desc / "sub" / "linked.xacro").symlink_to(pkg / "props.xacro")  # inside a package
    bodies = [
        '<xacro:include filename="sub/props.xacro"/>',
        '<xacro:include filename="sub/*.xacro"/>',
        '<xacro:include filename="sub/linked.xacro"/>',
        '<xacro:include filename="$(find props_pkg)/props.xacro"/>',
        '<xacro:property name="c" value="${xacro.load_yaml(\'$(find props_pkg)/c.yaml\')}"/>'
        '<xacro:property name="reach" value="${c.reach}"/>',
    ]
    for body in bodies:
        path = _xacro(desc, body)
        arm = load_arm(path, packages={"props_pkg": pkg})
        assert arm.n == 1


def test_other_processes_get_the_packages(tmp_path: Path) -> None:
    """An arm sent to a worker (pickled) finds its package:// meshes there too."""
    import pickle

    from ftarm.arm.portable import PortableArm

    _package(tmp_path / "collection" / "arm")
    arm = load_arm(_top(tmp_path / "collection" / "arm" / "urdf"))
    shipped = pickle.loads(pickle.dumps(PortableArm.of(arm)))
    assert dict(shipped.packages) == {"arm_support": str(tmp_path / "collection" / "arm")}
    built = shipped.build()
    assert built.kin.visual_geometry().ngeoms == 1


def test_the_home_folder_is_never_a_package(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A description cannot make the folder above it a package to read a private file."""
    home = tmp_path / "home"
    (home / ".ssh").mkdir(parents=True)
    (home / ".ssh" / "id_rsa").write_text("PRIVATE")
    (home / "notes.txt").write_text("PRIVATE")
    monkeypatch.setenv("HOME", str(home))
    desc = home / "Downloads" / "robot"
    desc.mkdir(parents=True)
    for uri in ("package://p/.ssh/id_rsa", "package://p/notes.txt", "package://home/notes.txt"):
        urdf = BODY.replace("package://arm_support/meshes/base.stl", uri)
        urdf = urdf.replace('<xacro:macro name="body">', "").replace("</xacro:macro>", "")
        path = desc / "arm.urdf"
        path.write_text(urdf.replace("<robot ", '<robot name="arm2" '))
        arm = load_arm(path)
        assert arm.notes == ()
        with pytest.raises(ModelError, match="no package folder") as info:
            arm.kin.visual_geometry()
        assert "PRIVATE" not in str(info.value)
    resolver = PackageResolver(PackageSearch.of(near=desc))
    with pytest.raises(PackageNotFoundError):
        resolver.find("p", "notes.txt")
