"""The installed config YAML files and the parameter tables (docs/parameters.md) match the
parameter specs; the README stays a front door (at most 15 KB) and every relative link in it
and in docs/ resolves, anchors included."""

import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def test_generated_config_and_readme_tables_are_up_to_date():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "gen_docs.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_a_missing_table_marker_fails_the_check(tmp_path, monkeypatch):
    sys.path.insert(0, str(ROOT / "scripts"))
    import gen_docs

    readme = (ROOT / "README.md").read_text()
    tables = (ROOT / "docs" / "parameters.md").read_text()
    assert tables.count("<!-- params:sim -->") == 1
    (tmp_path / "README.md").write_text(readme)
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "parameters.md").write_text(tables)
    monkeypatch.setattr(gen_docs, "ROOT", tmp_path)
    (tmp_path / "src").mkdir()
    for (pkg, node), _ in {**gen_docs.node_specs(), **gen_docs.extra_specs()}.items():
        cfg = ROOT / "src" / pkg / "config" / f"{node}.yaml"
        (tmp_path / "src" / pkg / "config").mkdir(parents=True)
        (tmp_path / "src" / pkg / "config" / f"{node}.yaml").write_text(cfg.read_text())
    assert gen_docs.main(check=True) == 0
    (tmp_path / "docs" / "parameters.md").write_text(tables.replace("<!-- params:sim -->", ""))
    assert gen_docs.main(check=True) == 1


def test_installed_config_files_load_and_name_every_declared_parameter():
    from ament_index_python.packages import get_package_share_directory

    sys.path.insert(0, str(ROOT / "scripts"))
    import gen_docs

    for (pkg, node), specs in {**gen_docs.node_specs(), **gen_docs.extra_specs()}.items():
        path = Path(get_package_share_directory(pkg)) / "config" / f"{node}.yaml"
        params = yaml.safe_load(path.read_text())[node]["ros__parameters"]
        assert set(params) == {name for name, _ in specs}
        for name, spec in specs:
            assert params[name] == spec.default, name
            assert spec.validate(params[name]) is None


def test_nodes_start_with_their_installed_config(procs, probe):
    from ament_index_python.packages import get_package_share_directory

    cases = [("smc_arm_controller", "arm_controller", "/effort_controller/commands"),
             ("smc_platform_controller", "platform_controller", "/cmd_vel")]
    for pkg, node, topic in cases:
        cfg = Path(get_package_share_directory(pkg)) / "config" / f"{node}.yaml"
        proc = procs.start(pkg, node, ros_args=False, args=["--ros-args", "--params-file",
                                                            str(cfg)])
        probe.wait_for_publishers(topic, timeout=30.0)
        assert proc.alive(), proc.output()
        assert proc.stop() == 0
        assert "rejected" not in proc.output() and "FATAL" not in proc.output()


def test_every_test_the_docs_name_exists():
    """The safety table (and any page) names tests by function or file: each one exists."""
    import re

    docs = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    text = "\n".join(p.read_text() for p in docs)
    sources = [*ROOT.glob("tests/*.py"), *ROOT.glob("src/*/test/*.py")]
    defined = set()
    for src in sources:
        defined |= set(re.findall(r"^def (test_\w+)", src.read_text(), re.M))
    named = set(re.findall(r"`(test_\w+)`", text))
    assert named, "no test names found"
    assert not named - defined, sorted(named - defined)
    files = set(re.findall(r"`((?:tests|src/[\w*]+/test)/[\w*/]+\.py)`", text))
    missing = [f for f in files if not list(ROOT.glob(f))]
    assert not missing, missing


def test_every_command_the_docs_give_exists():
    """`ros2 run PKG EXE` lines name an installed executable, `make X` a Makefile target,
    `python -m M` an importable module."""
    import importlib.util
    import re

    from harness import executable

    docs = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    text = "\n".join(p.read_text() for p in docs)
    runs = set(re.findall(r"ros2 run ([a-z_]+) ([a-z_]+)", text))
    assert ("mm_bringup", "demo") in runs and ("mm_bag", "record") in runs
    for pkg, exe in sorted(runs):
        assert executable(pkg, exe).is_file(), f"ros2 run {pkg} {exe}"
    targets = set(re.findall(r"^([a-z]+):", (ROOT / "Makefile").read_text(), re.M))
    assert set(re.findall(r"`make ([a-z]+)", text)) <= targets
    for module in set(re.findall(r"python -m ([a-z_.]+)", text)):
        assert importlib.util.find_spec(module) is not None, module


#: The README is the front door: what the suite is, the two commands, a first run, a real
#: robot, your robot, the tool in the world, where the rest is.
README_MAX_BYTES = 15 * 1024


def test_the_readme_is_a_front_door():
    readme = ROOT / "README.md"
    assert readme.stat().st_size <= README_MAX_BYTES, readme.stat().st_size
    text = readme.read_text()
    for section in ("## Two commands on a fresh machine", "## A first run", "## On a real robot",
                    "## Your robot", "## The tool in the world", "## Where everything else is"):
        assert section in text, section
    assert "make demo" in text and "make test" in text


def anchor(title: str) -> str:
    """The anchor GitHub gives a Markdown heading."""
    import re

    slug = re.sub(r"[^\w\- ]", "", title.strip().lower().replace("`", ""))
    return slug.replace(" ", "-")


def test_every_relative_link_in_the_readme_and_docs_resolves():
    import re

    docs = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    broken = []
    for doc in docs:
        text = re.sub(r"```.*?```", "", doc.read_text(), flags=re.S)   # not in code blocks
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"[a-z]+:", target):   # http:, https:, mailto:
                continue
            path, _, frag = target.partition("#")
            dest = (doc.parent / path).resolve() if path else doc
            if not dest.exists():
                broken.append(f"{doc.relative_to(ROOT)}: {target} (no such file)")
                continue
            if frag and dest.suffix == ".md":
                titles = re.findall(r"^#+ (.+)$", dest.read_text(), re.M)
                if frag not in {anchor(t) for t in titles}:
                    broken.append(f"{doc.relative_to(ROOT)}: {target} (no such heading)")
    assert not broken, "\n".join(broken)
