"""Import hygiene: which subpackages may import which, and a quiet ``import hdmpjax.envs``.

The layers, read from the source with ``ast`` (nothing is imported): ``hdmpjax.dmp`` imports
none of ``rl``, ``envs``, ``tasks``, ``training``; ``hdmpjax.envs`` none of ``tasks``,
``training``, ``rl``. Imports inside functions count too.
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "hdmpjax"
FORBIDDEN = {
    "dmp": ("rl", "envs", "tasks", "training"),
    "envs": ("tasks", "training", "rl"),
}


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in a file of the ``hdmpjax`` package."""
    package = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts[:-1])
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the file's package
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.append((node.lineno, module))
            found += [(node.lineno, f"{module}.{alias.name}") for alias in node.names]
    return found


def violations(layer: str) -> list[str]:
    banned = tuple(f"hdmpjax.{name}" for name in FORBIDDEN[layer])
    return [
        f"{path.relative_to(PACKAGE.parent)}:{line} imports {module}"
        for path in sorted((PACKAGE / layer).rglob("*.py"))
        for line, module in imported_modules(path)
        if any(module == b or module.startswith(f"{b}.") for b in banned)
    ]


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_layer_imports_no_higher_layer(layer):
    assert violations(layer) == []


def test_the_checker_sees_relative_and_function_level_imports(tmp_path, monkeypatch):
    fake = tmp_path / "hdmpjax"
    (fake / "envs").mkdir(parents=True)
    (fake / "envs" / "bad.py").write_text(
        "from ..tasks import via_point\n\ndef f():\n    import hdmpjax.rl.ddpg\n"
    )
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", fake)
    assert violations("envs") == [
        "hdmpjax/envs/bad.py:1 imports hdmpjax.tasks",
        "hdmpjax/envs/bad.py:1 imports hdmpjax.tasks.via_point",
        "hdmpjax/envs/bad.py:4 imports hdmpjax.rl.ddpg",
    ]


def test_importing_the_envs_prints_nothing_about_warp():
    result = subprocess.run(
        [sys.executable, "-c", "import hdmpjax.envs; import mujoco.mjx"],
        capture_output=True,
        text=True,
        cwd=PACKAGE.parent,
        check=True,
    )
    assert "warp" not in result.stdout.lower() + result.stderr.lower()


def test_only_the_warp_absent_lines_are_dropped():
    from hdmpjax.envs._mjx import _WARP_ABSENT

    assert _WARP_ABSENT.fullmatch("Failed to import warp: No module named 'warp'")
    assert _WARP_ABSENT.fullmatch("Failed to import mujoco_warp: No module named 'warp'")
    assert not _WARP_ABSENT.fullmatch("Failed to import warp: CUDA driver version is too old")


def test_every_package_is_installed_and_the_scene_ships_with_them():
    """``pyproject.toml`` lists its packages by hand (``mjcf/`` maps to ``hdmpjax.mjcf``): a new
    subpackage left out of the list would be missing from a plain ``pip install .``."""
    import tomllib

    project = tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {
        ".".join(p.parent.relative_to(PACKAGE.parent).parts) for p in PACKAGE.rglob("__init__.py")
    }
    assert found | {"hdmpjax.mjcf"} == set(project["packages"])
    assert project["package-dir"] == {"hdmpjax.mjcf": "mjcf"}
    from hdmpjax.envs.scene_model import scene_path

    assert scene_path().read_text().count("<include") == 1 and scene_path("ur3.xml").exists()
