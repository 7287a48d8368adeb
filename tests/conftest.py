"""Session-wide DDS isolation for every integration test.

Runs before any test module imports rclpy: each pytest session gets its own ROS_DOMAIN_ID
(unless one is set) and discovery stays on localhost, so parallel sessions (and other ROS
users on the machine) never see each other's topics; with pytest-xdist (``-n 3``: ``make
test``) every worker is a session of its own, on the session's domain plus its worker number,
so the DDS tests of two workers never meet either. Participants announce themselves more
often and reliable writers send heartbeats sooner than Fast DDS's defaults
(tests/fastdds_discovery.xml), so process tests do not wait 3 s for discovery or for a
stopping node's acknowledgements.

Every test that starts processes or talks over DDS (it uses the ``procs`` or ``probe``
fixture, or its module is in :data:`PROCESS_MODULES`) is marked ``process``: ``make check``
runs the rest (``-m "not process"``).
"""

from __future__ import annotations

import os
import random
from pathlib import Path

import pytest

# A domain the user set is honoured (a random one could collide with someone else's on a
# shared host); otherwise one of our own for this session. The controller of an xdist run
# picks it (its workers inherit its environment: MM_TEST_DOMAIN) and each worker adds its
# number (gw0, gw1, ...), so two workers' processes never discover each other. Domains stay
# within 0-101, where every participant's ports are valid on Linux.
WORKERS_MAX = 8
_BASE = os.environ.setdefault("MM_TEST_DOMAIN", os.environ.get("ROS_DOMAIN_ID") or str(
    random.SystemRandom().randint(1, 101 - WORKERS_MAX)))
_WORKER = os.environ.get("PYTEST_XDIST_WORKER", "")
_DOMAIN = str(int(_BASE) + (int(_WORKER[2:]) if _WORKER.startswith("gw") else 0))
os.environ["ROS_DOMAIN_ID"] = _DOMAIN
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
# Fast DDS's default periods cost the process tests seconds each: participants announce
# every 3 s (a missed first announcement delays discovery by that much) and reliable
# writers send heartbeats every 3 s (a stopping node waits that long for its readers'
# acknowledgements). The tests' profile shortens both; a profile the user set is honoured.
if not (os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE")
        or os.environ.get("FASTDDS_DEFAULT_PROFILES_FILE")):
    os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(
        Path(__file__).with_name("fastdds_discovery.xml"))
os.environ["PYTHONUNBUFFERED"] = "1"
# Every Python process of the suite (the workers, the nodes, the tools: several hundred per
# run) imports numpy, whose OpenBLAS starts a thread per core at import: 70-90 ms of CPU each
# here, and none of them multiplies matrices big enough to use a second thread. One thread;
# a setting the user made is honoured.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    return int(os.environ["ROS_DOMAIN_ID"])


@pytest.fixture
def probe():
    """An in-process rclpy node for publishing to and listening on the processes under test."""
    from harness import Probe

    p = Probe()
    try:
        yield p
    finally:
        p.close()


@pytest.fixture
def make_node():
    """``make_node(cls, **params)``: a :class:`inprocess.TestableNode` of ``cls`` with those
    start-up parameters; every one made is closed at teardown."""
    from inprocess import TestableNode

    nodes: list[TestableNode] = []

    def build(cls: type, **params) -> TestableNode:
        node = TestableNode(cls, params)
        nodes.append(node)
        return node

    yield build
    for node in nodes:
        node.close()


@pytest.fixture(scope="session")
def paper_urdf() -> str:
    """The installed URDF of the paper's robot."""
    from mm_description.robots import PAPER_ROBOT, urdf_path

    return urdf_path(PAPER_ROBOT).read_text()


@pytest.fixture(scope="session")
def iiwa_source() -> Path:
    """``kuka_iiwa/model.urdf`` in the pybullet wheel's ``pybullet_data`` (the arm alone)."""
    import pybullet_data

    return Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf"


@pytest.fixture(scope="session")
def iiwa_urdf(iiwa_source) -> str:
    return iiwa_source.read_text()


@pytest.fixture
def vendor(tmp_path, monkeypatch) -> Path:
    """The vendor-style robot (tests/vendor_robot.py) installed as a vendor's description
    package, its meshes found by ``package://vendor_mm_description/...`` through
    AMENT_PREFIX_PATH (in this process and in the processes it starts): its URDF's path."""
    import vendor_robot as vr

    path = vr.install(tmp_path)
    monkeypatch.setenv("AMENT_PREFIX_PATH",
                       f"{tmp_path}{os.pathsep}{os.environ.get('AMENT_PREFIX_PATH', '')}")
    return path


@pytest.fixture
def procs(tmp_path):
    """Start installed executables; every one still running is stopped at teardown."""
    from harness import ProcessGroup

    group = ProcessGroup(tmp_path)
    try:
        yield group
    finally:
        group.stop_all(at_once=True)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """A failed test that started processes shows what each one logged (the tail), so a
    failure seen once in a long loop can be read without running it again."""
    outcome = yield
    report = outcome.get_result()
    group = item.funcargs.get("procs") if hasattr(item, "funcargs") else None
    if report.when != "call" or not report.failed or group is None:
        return
    for proc in group.processes:
        try:
            text = proc.output()
        except OSError as exc:
            text = f"(no log: {exc})"
        report.sections.append((f"log of {proc.log_path.name}", text[-4000:]))


#: The fixtures by which a test starts processes or talks over DDS.
PROCESS_FIXTURES = {"procs", "probe"}
#: The modules whose tests start processes of their own (command-line tools, the demo, the
#: setup, fresh interpreters, a process pool) without those fixtures.
PROCESS_MODULES = {"test_bag", "test_bench", "test_cli_errors", "test_demo_ee", "test_flush",
                   "test_network", "test_polled_input", "test_procs", "test_run",
                   "test_simulate_cli", "test_startup_imports", "test_structure",
                   "test_study", "test_workspace"}


#: The modules that take longest (worker-seconds in a fresh ``make test``), longest first. Their
#: tests are collected before all others, and :func:`pytest_xdist_make_scheduler` hands out
#: the units in collection order: the workers start on the long ones and end on short ones,
#: so they finish together.
LONGEST_FIRST = ("test_bag", "test_stability", "test_vendor_closed_loop", "test_network",
                 "test_closed_loop", "test_sim_inprocess", "test_study", "test_bench",
                 "test_faults", "test_demo_ee", "test_safe_defaults", "test_vendor_robot",
                 "test_sim_own_robot", "test_moving_base", "test_joint_friction",
                 "test_task_space", "test_signals_sim", "test_sim_physics")


#: Modules whose tests may run on several workers at once (:class:`ModuleOrTestScheduling` hands
#: out their tests one by one): each test builds what it uses (in-process nodes, its own
#: processes on its worker's DDS domain) and touches nothing another test of the module does.
#: Every other module is one unit, run on one worker (module fixtures, network namespaces,
#: a Ray instance, fixed ports).
SPLIT = frozenset({"test_stability", "test_vendor_closed_loop", "test_closed_loop",
                   "test_sim_inprocess", "test_vendor_robot", "test_sim_own_robot",
                   "test_moving_base", "test_joint_friction", "test_task_space",
                   "test_signals_sim", "test_real_signals_control"})


def longest_first(items: list) -> None:
    """``items`` reordered in place: the :data:`LONGEST_FIRST` modules' tests first, in that
    order, then the rest as collected (each module's tests keep their order)."""
    rank = {stem: i for i, stem in enumerate(LONGEST_FIRST)}
    order = {id(item): k for k, item in enumerate(items)}
    items.sort(key=lambda i: (rank.get(i.path.stem, len(rank)), order[id(i)]))


def work_unit(nodeid: str) -> str:
    """The unit of work of a test for ``make test``'s workers: the test itself in the
    :data:`SPLIT` modules, else its module."""
    module = nodeid.split("::", 1)[0]
    return nodeid if Path(module).stem in SPLIT else module


def pytest_xdist_make_scheduler(config, log):
    """``--dist loadscope`` (``make test``) with :func:`work_unit` as the scope, the units in
    collection order (:data:`LONGEST_FIRST`; xdist would sort them by their number of tests).
    xdist's own ``loadgroup`` cannot say this here: it marks groups by rewriting a test's
    ``_nodeid``, which pytest 9 no longer reads (``nodeid`` comes from ``_id``), so every test
    went out alone and a module's fixtures were set up on two workers."""
    if config.getvalue("dist") != "loadscope":
        return None
    from xdist.scheduler import LoadScopeScheduling

    class ModuleOrTestScheduling(LoadScopeScheduling):
        def _split_scope(self, nodeid: str) -> str:
            return work_unit(nodeid)

    config.option.loadscopereorder = False
    return ModuleOrTestScheduling(config, log)


def pytest_collection_modifyitems(config, items):
    """Every test using :data:`PROCESS_FIXTURES` is marked ``process`` (what ``make check``
    leaves out). Tests marked ``netns`` (two network namespaces) need root: where they cannot
    run they are deselected, and the terminal summary says so and how to run them (never a
    silent pass)."""
    from netns import available

    longest_first(items)
    for item in items:
        if (PROCESS_FIXTURES & set(getattr(item, "fixturenames", ()))
                or item.path.stem in PROCESS_MODULES):
            item.add_marker(pytest.mark.process)
    import shutil

    config._mm_notes = []
    for marker, why, what in (
            ("netns", available(), "two-host network tests"),
            ("browser", None if shutil.which("chromium") else "no chromium (apt-get install "
             "chromium; the setup does as root)", "3D page tests in headless Chromium")):
        if why is None:
            continue
        dropped = [i for i in items if i.get_closest_marker(marker) is not None]
        if dropped:
            config.hook.pytest_deselected(items=dropped)
            items[:] = [i for i in items if i.get_closest_marker(marker) is None]
            config._mm_notes.append(f"{len(dropped)} {what} NOT RUN: {why} "
                                    f"(pytest -m {marker} runs them where they can)")


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    for note in getattr(config, "_mm_notes", []):
        terminalreporter.write_line(note, yellow=True, bold=True)
