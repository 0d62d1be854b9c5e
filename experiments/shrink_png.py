"""Rewrite committed figures as 64-colour palette PNGs, in place (~3.5x smaller for the
matplotlib line plots under docs/). Every device call carries the whole working tree inside
its 64 MiB, beside the wheels and MJX-Warp's parts (experiments/carry_check.sh), so the
figures a run leaves in docs/ are shrunk before they are committed. Palette PNGs are skipped.

Usage: python experiments/shrink_png.py docs/h200/*.png
"""

from __future__ import annotations

import argparse
import io
import pathlib

from PIL import Image


def shrink(path: pathlib.Path, colors: int = 64) -> tuple[int, int]:
    """Quantize ``path`` to ``colors`` colours (median cut) and write it back when that is
    smaller; returns (bytes before, bytes after)."""
    before = path.stat().st_size
    image = Image.open(path)
    if image.mode == "P":
        return before, before
    buffer = io.BytesIO()
    quantized = image.convert("RGB").quantize(colors=colors, method=Image.Quantize.MEDIANCUT)
    quantized.save(buffer, format="PNG", optimize=True)
    if len(buffer.getvalue()) >= before:
        return before, before
    path.write_bytes(buffer.getvalue())
    return before, len(buffer.getvalue())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="+", type=pathlib.Path)
    parser.add_argument("--colors", type=int, default=64)
    args = parser.parse_args()
    total = [0, 0]
    for path in args.paths:
        before, after = shrink(path, args.colors)
        total = [total[0] + before, total[1] + after]
        print(f"{path}: {before} -> {after} B")
    print(f"all: {total[0]} -> {total[1]} B")


if __name__ == "__main__":
    main()
