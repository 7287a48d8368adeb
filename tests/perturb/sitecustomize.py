"""Physics perturbation for the test suite (a test tool, never part of the product).

``scripts/perturbed-test.sh`` puts this folder first on ``PYTHONPATH``, so every Python
process of the run (pytest and each node it starts) imports it at start-up. When
``MM_PERTURB`` is set it wraps three PyBullet calls as soon as ``pybullet`` is imported:

- ``resetBasePositionAndOrientation``: the base's start position moved by ``MM_PERTURB`` m
  in x and y;
- ``resetJointState``: every joint's start angle moved by ``MM_PERTURB`` rad;
- ``setPhysicsEngineParameter``: ``numSolverIterations`` replaced by
  ``MM_PERTURB_ITERATIONS`` when that is set.

A closed-loop or contact-physics assertion that holds on one CPU only (its margin eaten by
last-bit differences that the friction solver amplifies) fails under such a run.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import os
import sys
from typing import Any

_DELTA = float(os.environ.get("MM_PERTURB", "0") or 0.0)
_ITERATIONS = int(os.environ.get("MM_PERTURB_ITERATIONS", "0") or 0)


def _wrap(pb: Any) -> None:
    reset_base, reset_joint = pb.resetBasePositionAndOrientation, pb.resetJointState
    engine = pb.setPhysicsEngineParameter

    def reset_base_perturbed(body: int, pos: Any, orn: Any, **kw: Any) -> Any:
        pos = [pos[0] + _DELTA, pos[1] + _DELTA, pos[2]]
        return reset_base(body, pos, orn, **kw)

    def reset_joint_perturbed(body: int, joint: int, value: float, *args: Any,
                              **kw: Any) -> Any:
        return reset_joint(body, joint, value + _DELTA, *args, **kw)

    def engine_perturbed(**kw: Any) -> Any:
        if _ITERATIONS and "numSolverIterations" in kw:
            kw["numSolverIterations"] = _ITERATIONS
        return engine(**kw)

    pb.resetBasePositionAndOrientation = reset_base_perturbed
    pb.resetJointState = reset_joint_perturbed
    pb.setPhysicsEngineParameter = engine_perturbed
    sys.stderr.write(f"[perturb] pybullet: start moved by {_DELTA:g}, solver iterations "
                     f"{_ITERATIONS or 'unchanged'}\n")


class _Finder(importlib.abc.MetaPathFinder):
    """Wraps ``pybullet`` right after it is executed, whoever imports it first."""

    def find_spec(self, name: str, path: Any, target: Any = None) -> Any:
        if name != "pybullet":
            return None
        sys.meta_path.remove(self)
        try:
            spec = importlib.machinery.PathFinder.find_spec(name, path)
        finally:
            sys.meta_path.insert(0, self)
        if spec is None or spec.loader is None:
            return spec
        loader = spec.loader
        original = loader.exec_module

        def exec_module(module: Any) -> None:
            original(module)
            _wrap(module)

        loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


if _DELTA or _ITERATIONS:
    sys.meta_path.insert(0, _Finder())
