"""Tests of ftarm.executor and ftarm.arm.portable: chunk plans, portable arms, and every sweep on a
local Dask cluster of two workers compared with the embedded run, bit for bit."""

from __future__ import annotations

import dataclasses
import pickle
import sys
import time
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftarm import atlas
from ftarm.arm.arm import SobolPoints, load_arm
from ftarm.arm.portable import PortableArm, as_arm
from ftarm.arm.registry import robot_names
from ftarm.audit.audit import WorkspaceTask, audit_workspace, workspace_chunk
from ftarm.exceptions import ChunkError, ExecutorError, InvalidInputError, ModelError
from ftarm.executor import (
    DaskExecutor,
    EmbeddedExecutor,
    Executor,
    open_executor,
    plan_chunks,
)

# --------------------------------------------------------------------------------------------
# Plans and Sobol chunks
# --------------------------------------------------------------------------------------------


@given(total=st.integers(0, 5000), size=st.integers(1, 700))
def test_plan_covers_every_item_once_in_order(total: int, size: int) -> None:
    plan = plan_chunks(total, size)
    assert [c.index for c in plan] == list(range(len(plan)))
    covered = [i for c in plan for i in range(c.start, c.stop)]
    assert covered == list(range(total))
    assert all(1 <= c.size <= size for c in plan)
    assert all(c.size == size for c in plan[:-1])


def test_plan_rejects_bad_sizes() -> None:
    with pytest.raises(InvalidInputError):
        plan_chunks(10, 0)
    with pytest.raises(InvalidInputError):
        plan_chunks(-1, 5)


@settings(max_examples=40, deadline=None)
@given(start=st.integers(0, 5000), count=st.integers(1, 300), seed=st.integers(0, 2**31))
def test_sobol_from_any_start_is_the_same_sequence(start: int, count: int, seed: int) -> None:
    lower, upper = -np.ones(3), 2 * np.ones(3)
    whole = SobolPoints(3, seed).draw(start + count, lower, upper)
    part = SobolPoints(3, seed, start).draw(count, lower, upper)
    np.testing.assert_array_equal(part, whole[start:])


def test_sobol_jump_far_into_the_sequence() -> None:
    lower, upper = np.zeros(7), np.ones(7)
    sequential = SobolPoints(7, 3)
    sequential.draw(1_000_003, lower, upper)
    np.testing.assert_array_equal(
        SobolPoints(7, 3, 1_000_003).draw(50, lower, upper), sequential.draw(50, lower, upper)
    )


def test_embedded_audit_poses_are_the_plain_sobol_sequence() -> None:
    arm = load_arm("panda")
    seen: list[np.ndarray] = []
    audit_workspace(arm, 1000, seed=4, chunk=300, sink=lambda Q, part: seen.append(Q))
    np.testing.assert_array_equal(np.concatenate(seen), arm.sample(1000, seed=4))


# --------------------------------------------------------------------------------------------
# Portable arms
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", robot_names())
def test_every_registry_arm_travels_as_urdf_text(name: str) -> None:
    arm = load_arm(name)
    shipped = pickle.loads(pickle.dumps(PortableArm.of(arm)))
    back = shipped.build()
    assert back.kin.model == arm.kin.model
    assert back.joint_names == arm.joint_names and back.tip == arm.tip
    assert back.poses == arm.poses
    assert back.kin.urdf == arm.kin.urdf  # the worker's own registry files (meshes, SRDF, cell)
    assert shipped.registry == name
    np.testing.assert_array_equal(back.lower, arm.lower)
    np.testing.assert_array_equal(back.upper, arm.upper)
    Q = arm.sample(64, seed=1)
    np.testing.assert_array_equal(back.jacobians(Q), arm.jacobians(Q))


def test_portable_arm_keeps_the_task_and_the_user_urdf(tmp_path) -> None:
    src = load_arm("ur5").kin.urdf.read_text()
    path = tmp_path / "mine.urdf"
    path.write_text(src)
    arm = load_arm(path, task="position", length=0.3)
    shipped = PortableArm.of(arm)
    path.unlink()  # the worker never needs the file
    back = as_arm(pickle.loads(pickle.dumps(shipped)))
    assert back.name == "mine" and back.task == arm.task
    Q = arm.sample(32)
    np.testing.assert_array_equal(back.jacobians(Q), arm.jacobians(Q))


def test_an_arm_built_from_a_pinocchio_model_travels_with_its_model() -> None:
    import pinocchio as pin

    from ftarm.arm.arm import Arm
    from ftarm.arm.registry import get_spec

    model = pin.buildModelFromUrdf(str(get_spec("panda").urdf))
    arm = Arm.from_pinocchio(model, "panda_hand_tcp", task="position")
    shipped = PortableArm.of(arm)
    assert shipped.xml is None and shipped.full is not None
    back = pickle.loads(pickle.dumps(shipped)).build()
    Q = arm.sample(32)
    np.testing.assert_array_equal(back.jacobians(Q), arm.jacobians(Q))


def test_a_process_that_computes_other_jacobians_refuses_the_arm() -> None:
    shipped = PortableArm.of(load_arm("planar_4r"))
    elsewhere = dataclasses.replace(shipped, probe=shipped.probe * (1 + 1e-12) + 1e-12)
    assert elsewhere.digest != shipped.digest
    with pytest.raises(ModelError, match="other Jacobians"):
        elsewhere.build()


# --------------------------------------------------------------------------------------------
# The embedded executor
# --------------------------------------------------------------------------------------------


def _square(offset: int, x: int) -> int:
    if x == 3:
        raise ValueError("three is not allowed")
    return offset + x * x


def test_embedded_merges_in_order_and_names_a_failed_chunk() -> None:
    out: list[tuple[int, int]] = []
    ex = EmbeddedExecutor()
    ex.run(_square, 10, [0, 1, 2], lambda i, r: out.append((i, r)))
    assert out == [(0, 10), (1, 11), (2, 14)]
    assert ex.last_run is not None and ex.last_run.by_worker == {"embedded": 3}
    with pytest.raises(ChunkError, match=r"chunk 3 \(x=3\) failed: ValueError: three"):
        ex.run(_square, 0, [0, 1, 2, 3, 4], lambda i, r: None, describe=lambda x: f"x={x}")


def test_open_executor_choices() -> None:
    assert isinstance(open_executor(), EmbeddedExecutor)
    with pytest.raises(InvalidInputError, match="not both"):
        open_executor(2, "tcp://127.0.0.1:1")
    with pytest.raises(InvalidInputError):
        DaskExecutor.local(0)


def test_without_the_extra_the_error_says_how_to_install(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    with pytest.raises(ExecutorError, match=r'pip install "ftarm\[distributed\]"'):
        open_executor(workers=2)


@pytest.mark.cluster
@pytest.mark.slow
def test_unreachable_scheduler_is_one_error_within_the_timeout() -> None:
    import distributed  # noqa: F401  (imported first: a loaded machine imports it slowly)

    t0 = time.monotonic()
    with pytest.raises(ExecutorError, match="cannot reach the Dask scheduler") as err:
        DaskExecutor.connect("tcp://127.0.0.1:9", timeout=2)  # port 9: nothing listens
    assert time.monotonic() - t0 < 60  # bounded (2 s plus a loaded machine's slack)
    assert "\n" not in str(err.value)


# --------------------------------------------------------------------------------------------
# A local cluster of two workers: every sweep, bit for bit
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cluster() -> Iterator[DaskExecutor]:
    with DaskExecutor.local(2) as ex:
        ex.warm_up()
        yield ex


@pytest.mark.cluster
@pytest.mark.slow
def test_local_cluster_listens_on_loopback_only(cluster: DaskExecutor) -> None:
    assert cluster.address.startswith("tcp://127.0.0.1:")
    workers = cluster.worker_addresses()
    assert len(workers) == 2
    assert all(w.startswith("tcp://127.0.0.1:") for w in workers)


def _http_status(url: str) -> int:
    import urllib.error
    import urllib.request

    try:
        with urllib.request.urlopen(url, timeout=300) as response:  # a hang guard
            return int(response.status)
    except urllib.error.HTTPError as err:
        return int(err.code)


@pytest.mark.cluster
@pytest.mark.slow
def test_local_cluster_serves_health_and_metrics_only(cluster: DaskExecutor) -> None:
    """No dashboard, and none of the scheduler's /info or /json pages (its workers, their
    logs, the tasks), which Dask serves by default to any user of the machine."""
    server = cluster.cluster.scheduler.http_server
    base = f"http://127.0.0.1:{server.port}"
    assert _http_status(base + "/health") == 200
    assert _http_status(base + "/metrics") == 200
    for page in ("/info/main/workers.html", "/info/main/logs.html", "/json/identity.json"):
        assert _http_status(base + page) == 404, page
    assert _http_status(base + "/statics/") == 404


def _assert_same_audit(a, b) -> None:
    np.testing.assert_array_equal(a.worst_case, b.worst_case)
    np.testing.assert_array_equal(a.index, b.index)
    np.testing.assert_array_equal(a.critical, b.critical)
    assert a.to_dict() == b.to_dict()


@pytest.mark.cluster
@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "task", "failures"),
    [("panda", None, 1), ("ur5", "position", 2), ("tiago_torso_arm", None, 1)],
)
def test_workspace_audit_on_the_cluster_is_the_embedded_one(
    cluster: DaskExecutor, name: str, task: str | None, failures: int
) -> None:
    arm = load_arm(name, task=task)
    embedded = audit_workspace(arm, 10_000, seed=7, failures=failures, chunk=1024)
    parts: list[int] = []
    remote = audit_workspace(
        arm,
        10_000,
        seed=7,
        failures=failures,
        chunk=1024,
        executor=cluster,
        progress=parts.append,
        sink=lambda Q, part: None,
    )
    _assert_same_audit(embedded, remote)
    assert sorted(parts) == sorted(c.size for c in plan_chunks(10_000, 1024))
    stats = cluster.last_run
    assert stats is not None and stats.chunks == 10
    assert set(stats.by_worker) <= set(cluster.worker_addresses())  # none ran in this process
    assert sum(stats.by_worker.values()) == 10


@pytest.mark.cluster
def test_the_sink_sees_the_cluster_chunks_in_pose_order(cluster: DaskExecutor) -> None:
    arm = load_arm("panda")
    seen: list[tuple[np.ndarray, np.ndarray]] = []
    remote = audit_workspace(
        arm, 5000, chunk=512, executor=cluster, sink=lambda Q, p: seen.append((Q, p.worst_case))
    )
    np.testing.assert_array_equal(np.concatenate([q for q, _ in seen]), arm.sample(5000))
    np.testing.assert_array_equal(np.concatenate([w for _, w in seen]), remote.worst_case)


@pytest.mark.cluster
@pytest.mark.slow
def test_atlas_on_the_cluster_is_the_embedded_one(cluster: DaskExecutor) -> None:
    names = ["planar_4r", "ur5"]  # planar_4r: a symmetric optimum, ur5: a non-redundant task
    done: list[str] = []
    remote = atlas.atlas_rows(names, progress=done.append, executor=cluster)
    embedded = atlas.atlas_rows(names)
    assert remote == embedded  # every field, floats compared exactly
    assert sorted(done) == sorted(f"{r.robot} {r.task}" for r in embedded)
    assert cluster.last_run is not None
    assert set(cluster.last_run.by_worker) <= set(cluster.worker_addresses())


@pytest.mark.cluster
def test_a_chunk_that_raises_names_the_chunk_and_cancels_the_rest(cluster: DaskExecutor) -> None:
    arm = load_arm("panda")
    plan = plan_chunks(40 * 256, 256)
    tasks = [WorkspaceTask(c, 0, 1, 10_000) for c in plan]
    tasks[5] = WorkspaceTask(plan[5], 0, 9, 10_000)  # 9 locked joints of 7: the chunk raises
    with pytest.raises(ChunkError, match=r"^chunk 5 \(poses 1280-1535\) failed: ") as err:
        cluster.run(
            workspace_chunk,
            PortableArm.of(arm),
            tasks,
            lambda i, r: None,
            describe=WorkspaceTask.describe,
        )
    assert err.value.chunk == 5 and err.value.exit_status == 2  # an input error, remotely
    deadline = time.monotonic() + 600  # a hang guard: the cancellation is what is waited on
    while time.monotonic() < deadline:
        left = [k for k in cluster.client.processing().values() for k in k]
        if not any(str(k).startswith("ftarm-chunk") for k in left):
            break
        time.sleep(0.2)
    else:
        pytest.fail(f"chunks still processing after the error: {left}")


def test_the_executor_base_describes_itself() -> None:
    class Nothing(Executor):
        def run(self, func, shared, tasks, merge, *, describe=str, progress=None) -> None:
            return None

    assert Nothing().describe() == "in this process" and Nothing().summary() is None
