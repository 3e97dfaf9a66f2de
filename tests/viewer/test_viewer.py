"""Tests of the 3-D scenes (``ftarm.viewer``) and of ``ftarm show``.

Scenes are built in an offline visualiser (the commands are recorded, no server) and checked
command by command; pages are checked for their embedded meshes and for the absence of any
network fetch; the live server is checked to listen on the loopback address only. The
browser tests render the exported pages in headless Chromium and look at the screenshots:
the arm is drawn, the highlight colour is there, the legend is there. Chromium missing fails
the browser tests in CI (``CI`` set) and skips them elsewhere.
"""

from __future__ import annotations

import math
import os
import re
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import psutil
import pytest
from click.testing import CliRunner
from PIL import Image

from ftarm import viewer
from ftarm.arm.arm import load_arm
from ftarm.cli.show import show_cmd
from ftarm.exceptions import JointNotFoundError, OutputError
from ftarm.measures.locked import fault_tolerance

PANDA_JOINTS = [f"panda_joint{i}" for i in range(1, 8)]


# -- fixtures -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def panda_page(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The page of the done criterion: ``ftarm show panda --lock panda_joint4 --html ...``."""
    folder = tmp_path_factory.mktemp("panda")
    page = folder / "out.html"
    result = CliRunner().invoke(show_cmd, ["panda", "--lock", "panda_joint4", "--html", str(page)])
    assert result.exit_code == 0, result.output
    assert f"wrote {page}" in result.output
    return page


@pytest.fixture(scope="module")
def planar_pages(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Pages of the two animations, for the small planar arm (fast to render)."""
    folder = tmp_path_factory.mktemp("planar")
    arm = load_arm("planar_3r")
    q = arm.pose("ready")
    pages = {}
    viz = viewer.offline_visualizer()
    viewer.animate_all_failures(viz, arm, q)
    pages["all"] = viewer.export_html(viz, folder / "all.html")
    viz = viewer.offline_visualizer()
    viewer.animate_circle(viz, arm, q, "joint2", steps=30)
    pages["circle"] = viewer.export_html(viz, folder / "circle.html")
    return pages


def _commands(viz: object) -> list[dict]:
    return viz.window.commands()  # type: ignore[attr-defined]


def _objects(viz: object) -> dict[str, dict]:
    return {c["path"]: c for c in _commands(viz) if c["type"] == "set_object"}


def _properties(viz: object, name: str) -> dict[str, object]:
    return {
        c["path"]: c["value"]
        for c in _commands(viz)
        if c["type"] == "set_property" and c["property"] == name
    }


def _colors(command: dict) -> set[int]:
    return {m["color"] for m in command["object"].get("materials", [])}


# -- arm helpers ----------------------------------------------------------------------------


def test_full_configuration_writes_the_arm_joints_into_the_whole_urdf() -> None:
    arm = load_arm("panda")
    q = arm.pose("ready")
    full = viewer.full_configuration(arm, q)
    model = arm.kin.full_model
    for name, value in zip(arm.joint_names, q, strict=True):
        assert full[model.joints[model.getJointId(name)].idx_q] == value
    finger = model.joints[model.getJointId("panda_finger_joint1")].idx_q
    assert full[finger] == arm.kin.full_q[finger]  # locked joints keep their values


def test_full_configuration_stores_continuous_joints_as_cos_sin() -> None:
    arm = load_arm("kinova")
    q = arm.pose("middle") + 0.3
    full = viewer.full_configuration(arm, q)
    model = arm.kin.full_model
    for i, name in enumerate(arm.joint_names):
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:
            assert full[joint.idx_q : joint.idx_q + 2] == pytest.approx(
                [math.cos(q[i]), math.sin(q[i])]
            )
        else:
            assert full[joint.idx_q] == q[i]


def test_joint_index_takes_names_and_0_based_indices_and_lists_the_joints() -> None:
    arm = load_arm("panda")
    assert viewer.joint_index(arm, "panda_joint4") == 3
    assert viewer.joint_index(arm, 3) == 3
    assert viewer.joint_index(arm, np.int64(0)) == 0
    with pytest.raises(JointNotFoundError) as err:
        viewer.joint_index(arm, "panda_joint9")
    assert all(name in str(err.value) for name in PANDA_JOINTS)
    for bad in (7, -1, "4"):  # a digit string is no name: numbers are the command line's
        with pytest.raises(JointNotFoundError):
            viewer.joint_index(arm, bad)


def test_the_command_lines_numbers_are_1_based() -> None:
    arm = load_arm("panda")
    assert viewer.joint_by_number(arm, "4") == "panda_joint4"
    assert viewer.joint_by_number(arm, "panda_joint2") == "panda_joint2"
    for bad in ("0", "8", "²"):
        with pytest.raises(JointNotFoundError):
            viewer.joint_by_number(arm, bad)


def test_the_critical_joint_of_the_measures_is_the_one_drawn() -> None:
    """``critical_joint`` is 0-based; the viewer draws that joint, not its neighbour."""
    arm = load_arm("panda")
    q = np.array([0.3, -0.5, 0.2, -2.0, 0.4, 1.6, 0.5])
    ft = fault_tolerance(arm.jacobian(q))
    viz = viewer.offline_visualizer()
    info = viewer.show_locked_joint(viz, arm, q, ft.critical_joint)
    assert info.joint == arm.joint_names[int(ft.critical_joint)]
    assert info.index == int(ft.critical_joint)
    assert info.locked_sigma_min[info.index] == pytest.approx(float(ft.worst_case))


def test_failure_summary_shows_the_measures_and_the_position_ellipsoids() -> None:
    arm = load_arm("panda")
    q = arm.pose("ready")
    info = viewer.failure_summary(arm, q, "panda_joint5")
    ft = fault_tolerance(arm.jacobian(q))
    assert info.index == 4
    assert info.locked == pytest.approx(float(ft.locked_sigma_min[4]))
    assert info.share == pytest.approx(float(ft.locked_share[4]))
    assert info.worst_case == pytest.approx(float(ft.worst_case))
    assert info.critical_joint == PANDA_JOINTS[int(ft.critical_joint)]
    J3 = arm.spatial_jacobian(q)[:3]
    assert info.healthy_radii == pytest.approx(np.linalg.svd(J3, compute_uv=False))
    assert info.locked_radii == pytest.approx(
        np.linalg.svd(np.delete(J3, 4, axis=1), compute_uv=False)
    )
    # the axes are rotations and carry the radii: J3 J3^T = U diag(r^2) U^T
    for radii, axes, J in ((info.healthy_radii, info.healthy_axes, J3),):
        assert np.linalg.det(axes) == pytest.approx(1.0)
        assert axes @ np.diag(radii**2) @ axes.T == pytest.approx(J @ J.T, abs=1e-12)
    # one scale: the healthy ellipsoid's largest semi-axis is 15 % of the reach
    drawn = info.healthy_radii[0] * info.scale
    assert drawn == pytest.approx(viewer.ELLIPSOID_SHARE * viewer.reach(arm, q))
    # the arrow is the linear part of the worst direction (rows x, y, z of the pose task)
    linear = np.asarray(ft.worst_direction[4][:3])
    assert info.arrow_from == "task"
    assert info.arrow == pytest.approx(linear / np.linalg.norm(linear))
    assert info.legend_text()[1].startswith("locked: panda_joint5")


# -- scenes ----------------------------------------------------------------------------------


def test_show_locked_joint_colours_the_link_and_draws_the_tip() -> None:
    arm = load_arm("planar_3r")
    viz = viewer.offline_visualizer()
    info = viewer.show_locked_joint(viz, arm, arm.pose("ready"), "joint2")
    objects = _objects(viz)
    assert info.highlighted == ("link2_0", "link2_1")
    for name in info.highlighted:
        copy = objects[f"/meshcat/ftarm/failure/joint2/link/{name}"]
        assert _colors(copy) == {viewer.LOCKED_LINK_COLOR}
    visible = _properties(viz, "visible")
    for name in info.highlighted:  # the originals are hidden under the magenta copies
        assert visible[f"/meshcat/{viewer.ROBOT_NODE}/visuals/{name}"] is False
    # every other link is drawn as it is, in its URDF colour, never in the highlight colour
    for name in ("link1_0", "link3_0", "base_link_0"):
        original = objects[f"/meshcat/{viewer.ROBOT_NODE}/visuals/{name}"]
        assert viewer.LOCKED_LINK_COLOR not in _colors(original)
        assert f"/meshcat/{viewer.ROBOT_NODE}/visuals/{name}" not in visible
    assert _colors(objects["/meshcat/ftarm/healthy_ellipsoid"]) == {viewer.HEALTHY_COLOR}
    (locked,) = _colors(objects["/meshcat/ftarm/failure/joint2/ellipsoid"])
    assert locked == info.locked_color and locked in viewer.FAILURE_COLORS
    assert "/meshcat/ftarm/failure/joint2/ellipsoid/outline" in objects
    assert _colors(objects["/meshcat/ftarm/failure/joint2/arrow/head"]) == {viewer.ARROW_COLOR}
    ellipsoid = objects["/meshcat/ftarm/healthy_ellipsoid"]["object"]["object"]["matrix"]
    radii = np.diag(np.reshape(ellipsoid, (4, 4)))[:3]
    assert max(radii) == pytest.approx(info.healthy_radii[0] * info.scale)
    legend = _properties(viz, "ftarm_legend")["/meshcat/ftarm/legend"]
    assert len(legend) == 1 and "joint2" in legend[0]["html"]
    assert "/Cameras/default/rotated/<object>" in _properties(viz, "position")


def test_a_new_scene_replaces_the_old_one() -> None:
    arm = load_arm("planar_3r")
    viz = viewer.offline_visualizer()
    viewer.animate_all_failures(viz, arm, arm.pose("ready"))
    viewer.show_locked_joint(viz, arm, arm.pose("ready"), "joint3")
    paths = set(_objects(viz))
    assert not any("/failure/joint1/" in p for p in paths)
    assert not any(c["type"] == "set_animation" for c in _commands(viz))


def test_animate_all_failures_shows_each_joint_in_turn() -> None:
    arm = load_arm("planar_3r")
    viz = viewer.offline_visualizer()
    infos = viewer.animate_all_failures(viz, arm, arm.pose("ready"), seconds=1.0)
    assert [i.joint for i in infos] == list(arm.joint_names)
    assert len({i.scale for i in infos}) == 1  # one scale for every failure
    (anim,) = [c for c in _commands(viz) if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    for k, name in enumerate(arm.joint_names):
        (track,) = clips[f"/meshcat/ftarm/failure/{name}"]["tracks"]
        assert track["name"] == ".visible"
        shown = [key["time"] for key in track["keys"] if key["value"]]
        assert min(shown) == k * 30  # frames, 30 per second
    legend = _properties(viz, "ftarm_legend")["/meshcat/ftarm/legend"]
    assert [e["t0"] for e in legend] == [0.0, 1.0, 2.0]
    assert all(name in e["html"] for name, e in zip(arm.joint_names, legend, strict=True))


def test_track_circle_healthy_follows_the_failed_arm_cannot() -> None:
    arm = load_arm("panda")
    q = arm.pose("ready")
    info = viewer.failure_summary(arm, q, "panda_joint4")
    axes = viewer.circle_axes(info)
    assert axes @ axes.T == pytest.approx(np.eye(2), abs=1e-12)
    assert axes[1] == pytest.approx(info.arrow)  # it starts along the worst direction
    kwargs = {"radius": 0.03, "axes": axes, "frames": 40, "period": 4.0}
    healthy = viewer.track_circle(arm, q, None, **kwargs)
    locked = viewer.track_circle(arm, q, 3, **kwargs)
    assert healthy.target[0] == pytest.approx(arm.tip_pose(q)[1])
    assert np.ptp(healthy.target, axis=0).max() == pytest.approx(0.06, rel=0.05)
    assert healthy.max_position_error < 1e-3  # [m]
    assert locked.q[:, 3] == pytest.approx(q[3])  # the frozen joint never moves
    assert locked.max_position_error > 5e-3  # joint 4 locked at ready: the arm is stuck
    assert np.all(locked.q >= arm.lower - 1e-12) and np.all(locked.q <= arm.upper + 1e-12)


def test_animate_circle_draws_both_arms_and_reports_the_errors() -> None:
    arm = load_arm("planar_3r")
    viz = viewer.offline_visualizer()
    circle = viewer.animate_circle(viz, arm, arm.pose("ready"), "joint2", steps=20)
    assert circle.locked.q.shape == (21, 3)
    objects = _objects(viz)
    ghosts = [p for p in objects if p.startswith("/meshcat/ftarm/healthy/")]
    assert len(ghosts) == len(viewer._visual_geometry(arm.kin).geometryObjects)
    assert all(_colors(objects[p]) == {viewer.GHOST_COLOR} for p in ghosts)
    (anim,) = [c for c in _commands(viz) if c["type"] == "set_animation"]
    paths = {a["path"] for a in anim["animations"]}
    assert "/meshcat/ftarm/tip_locked" in paths and "/meshcat/ftarm/tip_healthy" in paths
    assert "/meshcat/ftarm/failure/joint2/link/link2_0" in paths
    text = " ".join(circle.legend_text())
    assert "tracking error" in text and "joint2" in text


# -- pages --------------------------------------------------------------------------------


def test_the_page_is_self_contained(panda_page: Path) -> None:
    text = panda_page.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>")
    assert "<title>ftarm show panda --lock panda_joint4</title>" in text
    # no external resource: no script, stylesheet or image source, no fetch of a URL
    assert not re.search(r"<script[^>]*\ssrc\s*=", text)
    assert not re.search(r"<link[^>]*\shref\s*=", text)
    assert not re.search(r"""(src|href)\s*=\s*["']https?:""", text)
    assert not re.search(r"""fetch\(\s*["'](https?:|data:)""", text)  # all decoded inline
    # the meshes are inside: the Panda's link meshes as Collada text, the magenta copy
    commands = viewer.decode_page_commands(text)
    meshes = [
        c
        for c in commands
        if c["type"] == "set_object" and c["object"]["object"].get("type") == "_meshfile_object"
    ]
    assert len(meshes) == 11 and all("COLLADA" in m["object"]["object"]["data"] for m in meshes)
    (copy,) = [
        c
        for c in commands
        if c["type"] == "set_object" and "/failure/panda_joint4/link/" in c["path"]
    ]
    assert copy["object"]["geometries"][0]["type"] == "BufferGeometry"
    assert list(panda_page.parent.iterdir()) == [panda_page]  # no temporary file left


def test_export_html_is_atomic_and_refuses_to_overwrite(tmp_path: Path, monkeypatch) -> None:
    arm = load_arm("planar_3r")
    viz = viewer.offline_visualizer()
    viewer.show_locked_joint(viz, arm, arm.pose("ready"), "joint1")
    page = tmp_path / "scene.html"
    viewer.export_html(viz, page)
    with pytest.raises(OutputError, match="exists"):
        viewer.export_html(viz, page, force=False)

    def broken(*args: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError, match="disk full"):
        viewer.export_html(viz, tmp_path / "other.html")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.html"]


# -- the command ----------------------------------------------------------------------------


def test_show_rejects_bad_combinations(tmp_path: Path) -> None:
    runner = CliRunner()
    page = str(tmp_path / "x.html")
    for args in (
        ["panda", "--html", page],
        ["panda", "--all", "--motion", "circle", "--html", page],
        ["panda", "--all", "--lock", "panda_joint1", "--html", page],
        ["panda", "--lock", "panda_joint1", "--force"],
    ):
        result = runner.invoke(show_cmd, args)
        assert result.exit_code == 2, args
    result = runner.invoke(show_cmd, ["panda", "--lock", "elbow", "--html", page])
    assert isinstance(result.exception, JointNotFoundError)
    assert "panda_joint4" in str(result.exception)
    (tmp_path / "x.html").write_text("keep")
    result = runner.invoke(show_cmd, ["panda", "--lock", "panda_joint1", "--html", page])
    assert isinstance(result.exception, OutputError)
    assert (tmp_path / "x.html").read_text() == "keep"


def test_ftarm_show_reports_an_unknown_joint_on_one_line(tmp_path: Path, capsys) -> None:
    from ftarm.cli import main

    status = main(["show", "panda", "--lock", "elbow", "--html", str(tmp_path / "x.html")])
    out, err = capsys.readouterr()
    assert status == 2 and out == ""
    assert err.startswith("ftarm: error: 'elbow' is not a joint of panda")
    assert err.count("\n") == 1 and "panda_joint7" in err
    assert not list(tmp_path.iterdir())


def test_show_all_and_circle_write_pages(tmp_path: Path) -> None:
    runner = CliRunner()
    for args in (["--all"], ["--lock", "2", "--motion", "circle", "--radius", "0.05"]):
        page = tmp_path / f"{args[0].strip('-')}.html"
        result = runner.invoke(show_cmd, ["planar_3r", *args, "--html", str(page)])
        assert result.exit_code == 0, result.output
        assert page.stat().st_size > 100_000
    assert (
        "joint3: f_sigma_m"
        in runner.invoke(
            show_cmd, ["planar_3r", "--all", "--html", str(tmp_path / "b.html")]
        ).output
    )


def test_live_mode_prints_a_loopback_url_and_stops_the_server(monkeypatch) -> None:
    import ftarm.cli.show

    seen = {}

    def interrupted() -> None:
        viz_proc = [p for p in psutil.Process().children() if "LoopbackBridge" in p.cmdline()[-1]]
        seen["servers"] = viz_proc
        raise KeyboardInterrupt

    monkeypatch.setattr(ftarm.cli.show, "_wait", interrupted)
    result = CliRunner().invoke(show_cmd, ["planar_3r", "--lock", "joint1"])
    assert result.exit_code == 130, result.output  # Ctrl-C: the status of an interrupt
    assert re.search(r"http://127\.0\.0\.1:\d+/static/", result.output)
    assert len(seen["servers"]) == 1
    seen["servers"][0].wait(600)  # gone once the command returns (600 s: a hang guard only)


def test_live_server_listens_on_the_loopback_address_only() -> None:
    viz = viewer.start_server()
    try:
        proc = psutil.Process(viz.window.server_proc.pid)
        listening = [c for c in proc.net_connections(kind="inet") if c.status == "LISTEN"]
        web_port = int(re.search(r":(\d+)/", viz.url()).group(1))
        zmq_port = int(viz.window.zmq_url.rsplit(":", 1)[1])
        assert {c.laddr.port for c in listening} == {web_port, zmq_port}
        assert {c.laddr.ip for c in listening} == {viewer.LOOPBACK}  # not 0.0.0.0 nor ::
        with urllib.request.urlopen(viz.url(), timeout=300) as response:  # a hang guard
            assert response.status == 200
    finally:
        viewer.stop_server(viz)
    assert not proc.is_running() or proc.status() == psutil.STATUS_ZOMBIE


# -- in a real browser ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def chromium() -> str:
    binary = viewer.chromium_binary()
    if binary is None:
        message = "Chromium is not installed (Debian: apt-get install chromium)"
        if os.environ.get("CI"):
            pytest.fail(f"{message}; CI must run the browser tests", pytrace=False)
        pytest.skip(message)
    return binary


#: Virtual time each try of a screenshot gives the page [ms]: a page whose frame is not drawn
#: yet (a loaded machine renders slowly) is shot again with twice the time, until it is drawn.
SHOT_BUDGETS_MS = (8_000, 16_000, 32_000, 64_000, 128_000)


def _shot_until_drawn(page: Path, png: Path, fragment: str) -> np.ndarray:
    """The screenshot of ``page``, once it shows what :func:`_screenshot_problems` looks for:
    the condition is the drawn frame, not a time (the last try is returned for the checks to
    name what is missing)."""
    image = np.zeros((0, 0, 3), dtype=int)
    for budget in SHOT_BUDGETS_MS:
        shot = viewer.screenshot(page, png, fragment=fragment, budget_ms=budget, timeout=900)
        image = np.asarray(Image.open(shot).convert("RGB")).astype(int)
        if not _screenshot_problems(image):
            break
    return image


@pytest.fixture(scope="module")
def screenshots(
    chromium: str,
    panda_page: Path,
    planar_pages: dict[str, Path],
    tmp_path_factory: pytest.TempPathFactory,
) -> dict[str, np.ndarray]:
    """One screenshot per scene type, rendered in parallel, each once its frame is drawn."""
    folder = tmp_path_factory.mktemp("shots")
    jobs = {
        "lock": (panda_page, ""),
        "all": (planar_pages["all"], "t=2.5"),
        "circle": (planar_pages["circle"], "t=1.0"),
    }
    with ThreadPoolExecutor(len(jobs)) as pool:
        futures = {
            name: pool.submit(_shot_until_drawn, page, folder / f"{name}.png", fragment)
            for name, (page, fragment) in jobs.items()
        }
        return {name: f.result() for name, f in futures.items()}


def _screenshot_problems(image: np.ndarray) -> list[str]:
    """What a screenshot of a scene lacks: its size, the background, drawn pixels, the
    magenta of the locked link (the legend's swatch is about 150 pixels, the link thousands),
    the legend's text."""
    h, w, _ = image.shape
    if (h, w) != (768, 1024):
        return [f"the screenshot is {w} x {h} pixels, not 1024 x 768"]
    problems = []
    background = np.array([round(255 * c) for c in viewer.BACKGROUND_RGB])
    if np.abs(image[h - 1, w - 1] - background).max() > 2:
        problems.append("a corner is not background")
    differs = np.abs(image - background).max(axis=-1) > 30
    if differs.mean() <= 0.02:
        problems.append(f"only {100 * differs.mean():.2f} % of the pixels are drawn")
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    magenta = (r >= 180) & (b >= 180) & (g <= 90)
    if magenta.sum() <= 1000:
        problems.append(f"only {magenta.sum()} magenta pixels")
    legend = image[int(0.7 * h) :, : int(0.6 * w)]
    if (legend.max(axis=-1) < 90).sum() <= 500:
        problems.append("no legend text")
    return problems


def _check_screenshot(image: np.ndarray) -> None:
    assert not _screenshot_problems(image), _screenshot_problems(image)


def test_a_screenshot_missing_its_locked_link_is_a_problem() -> None:
    """The condition the shots wait on can fail: a blank frame has every problem."""
    background = np.array([round(255 * c) for c in viewer.BACKGROUND_RGB])
    blank = np.broadcast_to(background, (768, 1024, 3)).astype(int)
    assert _screenshot_problems(blank) == [
        "only 0.00 % of the pixels are drawn",
        "only 0 magenta pixels",
        "no legend text",
    ]


def test_browser_shows_the_locked_panda(screenshots: dict[str, np.ndarray]) -> None:
    _check_screenshot(screenshots["lock"])


def test_browser_shows_the_animations(screenshots: dict[str, np.ndarray]) -> None:
    _check_screenshot(screenshots["all"])
    _check_screenshot(screenshots["circle"])
