"""The architecture is enforced: import graph without cycles, layers that do not leak, core and
offline replay that run with ROS made unimportable."""

from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
import textwrap

import pytest

from references import CONFIG, ROOT

PACKAGE = ROOT / "cdpr_workspace"
ROS_MODULES = ("rclpy", "rosidl", "rpyutils", "rmw", "rcl_interfaces", "rosbag2_py", "builtin_interfaces",
               "std_msgs", "geometry_msgs", "visualization_msgs", "cdpr_workspace_msgs", "launch")


def _module_name(path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, object]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


MODULES = _modules()


def _imports(name: str) -> list[tuple[str, bool]]:
    """(imported module, at module level?) for every import statement of a module, nested ones too."""
    path = MODULES[name]
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    top_level = {id(n) for n in tree.body}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, id(node) in top_level) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.append((sub if sub in MODULES else target, id(node) in top_level))
    return found


def _is(module: str, prefixes) -> bool:
    return any(module == p or module.startswith(p + ".") or (p == "rosidl" and module.startswith("rosidl"))
               for p in prefixes)


def test_the_import_reader_sees_what_is_there():
    # the reader itself can fail: known imports of known modules, nested ones included
    assert ("cdpr_workspace.tools.render", False) in _imports("cdpr_workspace.tools.cli")
    assert ("cdpr_workspace.core.errors", True) in _imports("cdpr_workspace.core.robot")
    assert ("ament_index_python.packages", False) in _imports("cdpr_workspace.runtime.resources")
    assert ("cdpr_workspace.runtime.defaults", True) in _imports("cdpr_workspace.runtime.tracking")
    assert ("cdpr_workspace.ros.demo", False) in _imports("cdpr_workspace.tools.bags")
    assert len(MODULES) > 30


def test_no_import_cycles():
    graph = {m: {t for t, _ in _imports(m) if t in MODULES and t != m} for m in MODULES}
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(m):
        state[m] = 1
        path.append(m)
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                raise AssertionError("import cycle: " + " -> ".join(path[path.index(t):] + [t]))
            if t not in state:
                visit(t)
        path.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


@pytest.mark.parametrize("layer, forbidden, anywhere", [
    # the numerical core: no ROS, no node logic, no wire formats, no tools, not even inside a function
    ("cdpr_workspace.core", ROS_MODULES + ("cdpr_workspace.ros", "cdpr_workspace.tools", "cdpr_workspace.runtime",
                                           "cdpr_workspace.wire"), True),
    # node logic without rclpy: shared by the live node and the offline replay
    ("cdpr_workspace.runtime", ROS_MODULES + ("cdpr_workspace.ros", "cdpr_workspace.tools", "cdpr_workspace.wire"),
     True),
    # wire formats are written without rclpy; message classes only where a function converts to them
    ("cdpr_workspace.wire", ("rclpy", "cdpr_workspace.ros", "cdpr_workspace.tools"), True),
    ("cdpr_workspace.wire", ROS_MODULES, False),
    # the tools start rclpy only inside the live commands (play, demo)
    ("cdpr_workspace.tools", ROS_MODULES + ("cdpr_workspace.ros",), False),
])
def test_layers_do_not_leak(layer, forbidden, anywhere):
    bad = [(m, t) for m in MODULES if m == layer or m.startswith(layer + ".")
           for t, top in _imports(m) if (anywhere or top) and _is(t, forbidden)]
    assert not bad, f"{layer} must not import these: {bad}"


ROOMS = ["core", "runtime", "wire", "ros", "tools"]  # each imports only the ones before it (package docstring)


def test_rooms_import_only_earlier_rooms():
    def room(module):
        parts = module.split(".")
        return parts[1] if len(parts) > 1 and parts[0] == "cdpr_workspace" and parts[1] in ROOMS else None

    bad = [(m, t) for m in MODULES if room(m) for t, _ in _imports(m)
           if room(t) and ROOMS.index(room(t)) > ROOMS.index(room(m))]
    assert not bad, f"imports of a later room: {bad}"


BLOCKER = textwrap.dedent(f"""
    import importlib.abc, sys

    BLOCKED = {ROS_MODULES!r}
    loaded = sorted(m for m in sys.modules if m.split(".")[0].startswith(BLOCKED))
    assert not loaded, f"loaded before the blocker: {{loaded}}"

    class NoRos(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0].startswith(BLOCKED):
                raise ImportError(f"{{name}} is blocked: this must run without ROS")
            return None

    sys.meta_path.insert(0, NoRos())
    """)


def _run_without_ros(script: str, timeout: float = 600.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BLOCKER + textwrap.dedent(script)], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)


def test_the_blocker_blocks():
    proc = _run_without_ros("import rclpy")
    assert proc.returncode != 0 and "rclpy is blocked" in proc.stderr


def test_every_core_module_imports_and_works_without_ros():
    core = [m for m in MODULES if m.startswith("cdpr_workspace.core")]
    proc = _run_without_ros(f"""
        import importlib
        import numpy as np
        for name in {core!r}:
            importlib.import_module(name)
        from cdpr_workspace.core import build_model, load_robot, signed_distance
        model = build_model(load_robot({str(CONFIG / "planar4.yaml")!r}), subdivisions=1, planar_rays=16)
        res = signed_distance(model, model.hull.center)
        assert model.valid and res.inside and res.distance > 0
        print("ok", len({core!r}))
        """)
    assert proc.returncode == 0 and proc.stdout.startswith("ok"), proc.stderr


def test_core_tests_run_without_ros():
    """Every core test module is collected, and the fast ones pass, with ROS unimportable."""
    proc = _run_without_ros("""
        import pytest, sys
        opts = ["-q", "-p", "no:cacheprovider", "--rootdir", "test"]
        code = pytest.main(["test/core", "--collect-only"] + opts)
        if code == 0:
            code = pytest.main(["test/core/test_rotation.py", "test/core/test_sphere.py",
                                "test/core/test_surfaces.py", "test/core/test_robot.py"] + opts)
        sys.exit(code)
        """)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    summary = proc.stdout.strip().splitlines()[-1]
    assert " passed" in summary and not re.search(r"\d+ (error|failed)", summary), summary


def test_offline_replay_runs_without_ros(tmp_path):
    out = tmp_path / "replayed"
    proc = _run_without_ros(f"""
        import sys
        from cdpr_workspace.tools.cli import main
        sys.argv = ["cdpr-workspace", "replay", {str(ROOT / "test" / "data" / "leave_reenter")!r},
                    "--robot", {str(CONFIG / "ipanema1.yaml")!r}, "--out", {str(out)!r}, "--json"]
        sys.exit(main())
        """)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["poses_read"] > 0 and summary["answered"] > 0
    assert summary["time_inside_s"] > 0 and summary["time_outside_s"] > 0
    assert (out / "metadata.yaml").exists()
