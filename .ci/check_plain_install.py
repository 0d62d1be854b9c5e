"""A plain (not editable) install carries every module and experiment of the source tree.

Run from outside the checkout with the installed copy first on ``sys.path``: every module under
the checkout's ``hdmpjax/`` must import from the installed copy, and every experiment's
``module:attribute`` strings (config, runner, figures, demo, check, evaluate) must resolve and
its default config build. A subpackage missing from ``pyproject.toml``'s ``packages`` fails
here rather than for a user.
"""

import importlib
import sys
from pathlib import Path

source, installed = Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve()
import hdmpjax  # noqa: E402
from hdmpjax import registry  # noqa: E402

assert Path(hdmpjax.__file__).resolve().is_relative_to(installed), hdmpjax.__file__
modules = sorted(
    ".".join(p.relative_to(source).with_suffix("").parts).removesuffix(".__init__")
    for p in (source / "hdmpjax").rglob("*.py")
    if p.name != "__main__.py"  # runs the CLI when imported
)
for name in modules:
    module = importlib.import_module(name)
    assert Path(module.__file__).resolve().is_relative_to(installed), (name, module.__file__)
for experiment in registry.EXPERIMENTS.values():
    fields = (experiment.config, experiment.runner, experiment.figures, experiment.demo,
              experiment.check, experiment.evaluate)  # fmt: skip
    for path in filter(None, fields):
        registry.resolve(path)
    experiment.make_config()
print(f"plain install: {len(modules)} modules, {len(registry.EXPERIMENTS)} experiments")
