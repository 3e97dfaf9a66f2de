"""Tests of a map in a 3-D scene (``ftarm.viewer.workmap``, ``ftarm show --map``) and of the
colours chosen against the arm's: the page's colour bar has the limits of the map's PNG, the
best cells are solid and the rest points, and the ellipsoid left after a failure is far from
every colour of the arm."""

from __future__ import annotations

import csv
import html
import re
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import run
from figure_checks import colour_bars

from ftarm import viewer
from ftarm.arm.arm import load_arm
from ftarm.io.figures import data_scale
from ftarm.viewer.colors import MIN_DISTANCE, arm_colors, distance, rgb
from ftarm.viewer.stage import _visual_geometry
from ftarm.viewer.workmap import map_colors
from ftarm.workmap import WorkMap
from ftarm.workmap.figures import map_figure
from ftarm.workmap.grid import Grid


def _planar_map() -> WorkMap:
    """A map of planar_3r's joints over 8 x 6 x 1 cells, values in [0.106, 0.159]: each
    reachable cell's pose puts the tip in it (sampled poses binned by cell, as a map does)."""
    arm = load_arm("planar_3r")
    rng = np.random.default_rng(7)
    origin, size, shape = (-0.4, 0.1, -0.05), 0.1, (8, 6, 1)
    upper = tuple(o + size * c for o, c in zip(origin, shape, strict=True))
    grid = Grid(origin, size, shape, upper)
    cells = grid.count
    Q = arm.sample(4000, seed=7)
    where = grid.locate(np.array([arm.tip_pose(q)[1] for q in Q]))
    q = np.full((cells, arm.n), np.nan)
    for cell in range(cells):
        hits = np.flatnonzero(where == cell)
        if hits.size:
            q[cell] = Q[hits[0]]
    reachable = np.all(np.isfinite(q), axis=1) & (rng.uniform(size=cells) > 0.2)
    q[~reachable] = np.nan
    value = np.where(reachable, rng.uniform(0.106, 0.159, cells), np.nan)
    return WorkMap(
        info={"robot": "planar_3r", "task": arm.task.name, "joint_names": list(arm.joint_names)},
        grid=grid,
        objective="worst-case",
        failures=1,
        orientation=None,
        tolerance=0.0,
        threshold=0.05,
        ideal=0.5,
        subsets=((0,), (1,), (2,)),
        reachable=reachable,
        q=q,
        value=value,
        worst_case=value,
        index=value,
        critical=np.where(reachable, 1, -1),
        converged=reachable.copy(),
        samples=10,
        seed=0,
        seconds=0.0,
        constraints={},
    )


def test_the_page_colour_bar_has_the_limits_of_the_png(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    work = _planar_map()
    with (tmp_path / "planar_3r_map.csv").open("w", encoding="utf-8", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(work.csv_header())
        writer.writerows(work.csv_rows())
    (bar,) = colour_bars(map_figure(work))
    page = tmp_path / "map.html"
    code, out, err = run(
        capsys,
        "show",
        "planar_3r",
        "--map",
        str(tmp_path / "planar_3r_map.csv"),
        "--html",
        str(page),
    )
    assert code == 0, err
    reach = int(work.reachable.sum())
    solid = int(np.sum(work.value[work.reachable] >= np.quantile(work.value[work.reachable], 0.9)))
    assert f"the best {solid} (value >= " in out and f"{reach - solid} as points" in out
    commands = viewer.decode_page_commands(page.read_text(encoding="utf-8"))
    (fragment,) = [
        c["value"]
        for c in commands
        if c["type"] == "set_property" and c["property"] == "ftarm_colorbar"
    ]
    vmin = float(re.search(r'data-vmin="([^"]+)"', fragment).group(1))  # type: ignore[union-attr]
    vmax = float(re.search(r'data-vmax="([^"]+)"', fragment).group(1))  # type: ignore[union-attr]
    assert (vmin, vmax) == (bar.norm.vmin, bar.norm.vmax)
    assert (vmin, vmax) == (np.nanmin(work.value), np.nanmax(work.value))
    # the arm's ideal is on the page's bar, as a marker or as a note that it is off the scale
    assert html.unescape(fragment).count("ideal") == 1
    paths = {c["path"] for c in commands if c["type"] == "set_object"}
    assert "/meshcat/ftarm/map/solid" in paths and "/meshcat/ftarm/map/points" in paths
    assert not any("/map/cells/" in p for p in paths)  # no wall of translucent cubes


def test_draw_map_colours_on_the_given_scale() -> None:
    viz = viewer.offline_visualizer()
    values = np.linspace(0.2, 0.3, 40)
    centres = np.column_stack([values, np.zeros(40), np.zeros(40)])
    scale = data_scale(values, 0.25)
    drawn = viewer.draw_map(viz, centres, values, 0.05, scale=scale, best=39)
    assert (drawn.solid, drawn.points) == (4, 36)
    assert drawn.scale is scale
    (solid,) = [c for c in viz.window.commands() if c["path"].endswith("/map/solid")]  # type: ignore[attr-defined]
    packed = solid["object"]["geometries"][0]["data"]["attributes"]["color"]["array"]
    colors = np.frombuffer(packed.data, dtype=np.float32)
    top = map_colors(np.array([0.3]), scale)[0]
    assert np.allclose(colors.reshape(-1, 3)[-1], top, atol=1e-6)  # the best is the top colour
    fragment = viewer.colour_bar_html(scale, "value")
    assert "ideal 0.25" in fragment and 'data-vmin="0.2"' in fragment


ORANGE_URDF = """<?xml version="1.0"?>
<robot name="orange4">
  <material name="kuka_orange"><color rgba="1.0 0.423 0.039 1"/></material>
  <material name="grey"><color rgba="0.3 0.3 0.3 1"/></material>
  <link name="base"><visual><geometry><box size="0.1 0.1 0.1"/></geometry>
    <material name="grey"/></visual></link>
  {links}
</robot>
"""


def _orange_arm(folder: Path) -> object:
    links = []
    parent = "base"
    for i in range(1, 5):
        axis = "0 0 1" if i % 2 else "0 1 0"
        links.append(
            f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="0 0 {0.05 if i == 1 else 0.3}"/><axis xyz="{axis}"/>'
            '<limit lower="-2.9" upper="2.9" effort="1" velocity="1"/></joint>'
            f'<link name="l{i}"><visual><origin xyz="0 0 0.15"/><geometry>'
            '<cylinder radius="0.05" length="0.3"/></geometry><material name="kuka_orange"/>'
            "</visual></link>"
        )
        parent = f"l{i}"
    path = folder / "orange4.urdf"
    path.write_text(ORANGE_URDF.format(links="\n  ".join(links)), encoding="utf-8")
    return load_arm(str(path), task="position")


@pytest.mark.parametrize("name", ["orange", "panda", "planar_3r"])
def test_the_ellipsoid_left_is_far_from_the_arms_colours(name: str, tmp_path: Path) -> None:
    arm = _orange_arm(tmp_path) if name == "orange" else load_arm(name)
    colours = arm_colors(_visual_geometry(arm.kin).geometryObjects)  # type: ignore[attr-defined]
    if name == "orange":
        assert (1.0, 0.423, 0.039) in {tuple(round(v, 3) for v in c) for c in colours}
    viz = viewer.offline_visualizer()
    q = arm.pose("middle") + 0.3  # type: ignore[attr-defined]
    info = viewer.show_locked_joint(viz, arm, q, 1)  # type: ignore[arg-type]
    ellipsoid = next(
        c
        for c in viz.window.commands()  # type: ignore[attr-defined]
        if c["type"] == "set_object" and c["path"].endswith(f"/{info.joint}/ellipsoid")
    )
    (drawn,) = {m["color"] for m in ellipsoid["object"]["materials"]}
    assert drawn == info.locked_color
    nearest = min(distance(rgb(drawn), c) for c in colours)
    assert nearest >= MIN_DISTANCE, f"{drawn:06x} is {nearest:.1f} from the arm's colours"
    if name == "orange":  # not the orange it used to be
        assert distance(rgb(drawn), rgb(0xFF7F0E)) >= MIN_DISTANCE
    swatch = next(entry for entry in info.legend() if entry[0].startswith("left after the failure"))
    assert swatch[1] == drawn  # the legend's swatch is the ellipsoid's colour
