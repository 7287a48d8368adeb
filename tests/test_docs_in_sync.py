"""The installed config YAML files and the README tables match the parameter specs."""

import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def test_generated_config_and_readme_tables_are_up_to_date():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "gen_docs.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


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
