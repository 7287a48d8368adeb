"""A stand-in for ``ros2 run`` and ``ros2 pkg`` where ros2cli is not installed (the ROS 2
wheels from PyPI have none): ``scripts/setup.sh`` puts it on the venv's PATH as ``ros2`` only
then, so the commands the docs give (``ros2 run mm_bringup demo``) run on both paths.

It finds executables as ros2cli does: a package is a prefix of ``AMENT_PREFIX_PATH`` holding
``share/ament_index/resource_index/packages/<pkg>``, its executables the executable files in
``<prefix>/lib/<pkg>``. ``run`` replaces itself with the executable (signals reach the node
directly). Every other verb names what is missing in one line and exits 2.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path

USAGE = ("usage: ros2 run <package> <executable> [args ...] | ros2 pkg executables [<package>]"
         " | ros2 pkg list")


def prefixes(env: dict[str, str] | None = None) -> list[Path]:
    """The ament prefixes, first first."""
    value = (os.environ if env is None else env).get("AMENT_PREFIX_PATH", "")
    return [Path(p) for p in value.split(os.pathsep) if p]


def packages(env: dict[str, str] | None = None) -> dict[str, Path]:
    """Every package of the ament index and its prefix (the first prefix that has it)."""
    found: dict[str, Path] = {}
    for prefix in prefixes(env):
        index = prefix / "share" / "ament_index" / "resource_index" / "packages"
        if index.is_dir():
            for marker in sorted(index.iterdir()):
                found.setdefault(marker.name, prefix)
    return found


def executables(package: str, prefix: Path) -> list[str]:
    lib = prefix / "lib" / package
    if not lib.is_dir():
        return []
    return sorted(p.name for p in lib.iterdir() if p.is_file() and os.access(p, os.X_OK))


def main(argv: Sequence[str] | None = None, env: dict[str, str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if args[:1] == ["run"] and len(args) >= 3:
        package, exe, rest = args[1], args[2], args[3:]
        prefix = packages(env).get(package)
        if prefix is None:
            print(f"Package '{package}' not found", file=sys.stderr)
            return 1
        if exe not in executables(package, prefix):
            print(f"No executable found ('{exe}' is none of {package}'s: "
                  f"{', '.join(executables(package, prefix)) or 'none'})", file=sys.stderr)
            return 1
        path = str(prefix / "lib" / package / exe)
        os.execv(path, [path, *rest])
    if args[:2] == ["pkg", "executables"] and len(args) <= 3:
        found = packages(env)
        chosen = args[2:] or sorted(found)
        if args[2:] and args[2] not in found:
            print(f"Package '{args[2]}' not found", file=sys.stderr)
            return 1
        for package in chosen:
            for exe in executables(package, found[package]):
                print(f"{package} {exe}")
        return 0
    if args == ["pkg", "list"]:
        print("\n".join(sorted(packages(env))))
        return 0
    print(f"ros2: this workspace's stand-in (ros2cli is not installed here) runs only "
          f"`run` and `pkg executables|list`; install ros2cli (an apt-installed Jazzy has "
          f"it) for `{' '.join(args[:2]) or 'the rest'}`. {USAGE}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
