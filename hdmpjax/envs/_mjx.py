"""``mujoco.mjx``, imported without its note that the optional Warp backend is not installed.

``mujoco.mjx.warp`` prints ``Failed to import warp: No module named 'warp'`` (and the same for
``mujoco_warp``) to stdout on import when the ``warp`` package is absent. Those two lines are
dropped; anything else printed during the import (a broken Warp install, say) passes through.
"""

from __future__ import annotations

import contextlib
import io
import re
import sys

_WARP_ABSENT = re.compile(r"Failed to import (warp|mujoco_warp): No module named '?warp'?")


def _import_mjx():
    captured = io.StringIO()
    try:
        with contextlib.redirect_stdout(captured):
            from mujoco import mjx
    finally:
        for line in captured.getvalue().splitlines(keepends=True):
            if not _WARP_ABSENT.fullmatch(line.rstrip("\n")):
                sys.stdout.write(line)
    return mjx


mjx = _import_mjx()
