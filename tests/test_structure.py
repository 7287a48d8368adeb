"""The layout: packages depend one way (the order docs/design.md writes down), their manifests
name what they import, and every core that says it is rclpy-free imports with rclpy hidden."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"

#: The modules of each package that talk to ROS (rclpy); everything else in a package is its
#: rclpy-free core. smc_ros is the node plumbing: all of it needs rclpy but its byte-level
#: codec (``wire``), which the simulator's and the tools' cores share.
NODE_MODULES = {
    "smc_ros": {"controller_node", "markers", "node_params", "outputs", "qos", "run",
                "topics"},
    "smc_platform_controller": {"node", "stability_topics"},
    "smc_arm_controller": {"node", "base_topics", "task_topics"},
    "mm_sim_bridge": {"sim_node", "sim_inputs", "sim_services", "state_publisher"},
    "mm_bag": {"record", "play"},
    "mm_bringup": {"demo", "live", "probe"},
}


def layers() -> list[list[str]]:
    """The dependency order from docs/design.md's package section, lowest first."""
    text = (ROOT / "docs" / "design.md").read_text()
    m = re.search(r"^Dependency order, lowest first: (.+)$", text, re.M)
    assert m, "docs/design.md: no 'Dependency order, lowest first: ...' line"
    return [[p.strip(" `") for p in layer.split(",")] for layer in m.group(1).split("→")]


def python_packages() -> list[str]:
    return sorted(p.parent.name for p in SRC.glob("*/setup.py"))


def modules(pkg: str) -> list[Path]:
    return sorted((SRC / pkg / pkg).rglob("*.py"))


def top_level_imports(path: Path) -> set[str]:
    """The top-level modules a module imports (module level and inside functions alike;
    relative imports left out)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return found


def imported_packages(path: Path, suite: set[str]) -> set[str]:
    """Suite packages a module imports."""
    return top_level_imports(path) & suite


def started_packages(path: Path, suite: set[str]) -> set[str]:
    """Suite packages whose executables a module starts (a package name as a string)."""
    return {n.value for n in ast.walk(ast.parse(path.read_text(), str(path)))
            if isinstance(n, ast.Constant) and n.value in suite}


def exec_depends(pkg: str) -> set[str]:
    root = ET.parse(SRC / pkg / "package.xml").getroot()
    return {e.text for tag in ("exec_depend", "depend") for e in root.iter(tag)}


def test_the_readme_order_names_every_package_once():
    named = [p for layer in layers() for p in layer]
    all_packages = sorted(p.parent.name for p in SRC.glob("*/package.xml"))
    assert sorted(named) == all_packages
    assert len(named) == len(set(named))


def test_no_package_imports_one_above_or_beside_it():
    level = {p: i for i, layer in enumerate(layers()) for p in layer}
    suite = set(level)
    wrong = []
    for pkg in python_packages():
        for path in modules(pkg):
            for dep in imported_packages(path, suite) - {pkg}:
                if level[dep] >= level[pkg]:
                    wrong.append(f"{path.relative_to(SRC)} imports {dep} "
                                 f"(layer {level[dep]} >= {level[pkg]})")
    assert not wrong, "\n".join(wrong)


def test_every_imported_suite_package_is_an_exec_depend():
    suite = {p for layer in layers() for p in layer}
    missing = []
    for pkg in python_packages():
        deps = exec_depends(pkg)
        used = set().union(*(imported_packages(p, suite) for p in modules(pkg))) - {pkg}
        started = set().union(*(started_packages(p, suite) for p in modules(pkg))) - {pkg}
        missing += [f"{pkg}: imports {d} without <exec_depend>" for d in sorted(used - deps)]
        missing += [f"{pkg}: starts {d}'s executables without <exec_depend>"
                    for d in sorted(started - deps)]
        extra = sorted((deps & suite) - used - started)
        missing += [f"{pkg}: <exec_depend>{d}</exec_depend> but never imports it" for d in extra]
    assert not missing, "\n".join(missing)


#: Third-party Python modules the packages import, by the rosdep key a manifest names them
#: with.
ROSDEP_KEYS = {"numpy": "python3-numpy", "yaml": "python3-yaml",
               "matplotlib": "python3-matplotlib"}
#: ROS packages imported under their own names (their rosdep key).
ROS_PACKAGES = {"rclpy", "ament_index_python", "rcl_interfaces", "rosgraph_msgs", "std_srvs",
                "tf2_msgs", "geometry_msgs", "nav_msgs", "sensor_msgs", "std_msgs",
                "trajectory_msgs", "visualization_msgs", "pinocchio"}
#: Imported, installed from PyPI (``requirements/``): no rosdep key a manifest could name
#: (an unknown key fails a user's ``rosdep install``).
PIP_ONLY = {"pybullet", "mcap", "mcap_ros2", "ray", "foxglove"}


def external_imports(pkg: str) -> set[str]:
    """The top-level modules a package imports that are neither the standard library's nor
    the suite's."""
    found = set().union(*(top_level_imports(path) for path in modules(pkg)))
    suite = {p for layer in layers() for p in layer}
    return found - set(sys.stdlib_module_names) - suite - {pkg}


def test_every_imported_ros_package_and_library_is_an_exec_depend():
    """What a package imports from outside the suite is in its manifest, so that
    ``rosdep install`` on an apt-installed Jazzy brings it (a node that imports a message
    package its manifest does not name starts only where something else brought it)."""
    wrong = []
    for pkg in python_packages():
        imported = external_imports(pkg)
        unknown = imported - ROSDEP_KEYS.keys() - ROS_PACKAGES - PIP_ONLY
        wrong += [f"{pkg}: imports {m}: add it to ROSDEP_KEYS, ROS_PACKAGES or PIP_ONLY"
                  for m in sorted(unknown)]
        keys = {ROSDEP_KEYS.get(m, m) for m in imported - PIP_ONLY - unknown}
        wrong += [f"{pkg}: imports {k} without <exec_depend>"
                  for k in sorted(keys - exec_depends(pkg))]
    assert not wrong, "\n".join(wrong)


def core_modules() -> list[str]:
    names = []
    for pkg in python_packages():
        nodes = NODE_MODULES.get(pkg, set())
        if nodes == "*":
            continue
        for path in modules(pkg):
            rel = path.relative_to(SRC / pkg).with_suffix("")
            if rel.name == "__init__" or rel.name in nodes:
                continue
            names.append(".".join(rel.parts))
    return names


HIDE_RCLPY = """
import importlib.abc, sys
class Hide(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "rclpy" or name.startswith("rclpy."):
            raise ImportError(f"rclpy is hidden: {name}")
        return None
sys.meta_path.insert(0, Hide())
import importlib
bad = []
for name in sys.argv[1:]:
    try:
        importlib.import_module(name)
    except ImportError as exc:
        bad.append(f"{name}: {exc}")
assert "rclpy" not in sys.modules
print("\\n".join(bad))
sys.exit(1 if bad else 0)
"""


def test_every_core_imports_with_rclpy_hidden():
    names = core_modules()
    assert "smc_ros.wire" in names and "mm_sim_bridge.world" in names
    assert "smc_arm_controller.node" not in names
    r = subprocess.run([sys.executable, "-c", HIDE_RCLPY, *names], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.parametrize("module", ["smc_arm_controller.node", "mm_bag.record"])
def test_the_hiding_works(module):
    """The check above can fail: a node module does not import with rclpy hidden."""
    r = subprocess.run([sys.executable, "-c", HIDE_RCLPY, module], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 1 and "rclpy is hidden" in r.stdout


#: The size bars of the house: a class that needs more is doing more than one job.
MAX_CLASS_LINES, MAX_FUNCTION_LINES = 200, 60


def test_no_class_over_200_lines_and_no_function_over_60():
    long = []
    for pkg in python_packages():
        for path in modules(pkg):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                limit = (MAX_CLASS_LINES if isinstance(node, ast.ClassDef) else
                         MAX_FUNCTION_LINES if isinstance(node, ast.FunctionDef
                                                          | ast.AsyncFunctionDef) else None)
                if limit and node.end_lineno - node.lineno + 1 > limit:
                    long.append(f"{path.relative_to(SRC)}:{node.lineno} {node.name}: "
                                f"{node.end_lineno - node.lineno + 1} lines (> {limit})")
    assert not long, "\n".join(long)


def test_smc_core_is_the_math_and_mm_description_and_mm_tools_are_leaves():
    """No codec (struct) or command-line (argparse) module in smc_core; the two leaves
    import no package of the project (the layering test holds them at the bottom too)."""
    suite = {p for layer in layers() for p in layer}
    for path in modules("smc_core"):
        tree = ast.parse(path.read_text(), str(path))
        names = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        names |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        assert not names & {"struct", "argparse", "rclpy"}, path
    for pkg in ("mm_description", "mm_tools"):
        used = set().union(*(imported_packages(p, suite) for p in modules(pkg))) - {pkg}
        assert not used, f"{pkg} imports {used}"


def test_ray_is_imported_by_the_studys_backend_only():
    """Ray is an optional extra of the study, never a dependency of the nodes: one module
    imports it, inside the function that runs the trials on it."""
    hits = [str(p.relative_to(SRC)) for p in SRC.rglob("*.py")
            if re.search(r"^\s*(import ray|from ray\b)", p.read_text(), re.M)]
    assert hits == ["mm_analysis/mm_analysis/backends.py"], hits
