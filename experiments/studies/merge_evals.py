"""Merge ``hdmpjax eval`` reports of one run on disjoint episode seeds into one report.

``python experiments/studies/merge_evals.py A.json B.json ... --out MERGED.json``: reports of the
same run, checkpoint, policy and plant, each with the same episodes per seed and its own
``--seed`` (so that a long CPU evaluation can run, and survive, in parts). Every per-seed
number is the mean over the parts (equal episodes per part, so it is the per-seed mean over all
episodes), ``*_max*`` keys the maximum, counts (``eval_episodes``, ``nonfinite_episodes``) the
sum; ``seed`` becomes the list of seeds. With ``pretrained`` in the reports the paired gain per
seed (learned minus pre-trained return) is printed. The merged file has the reports' keys, so
``experiments/plot_compare.py --final`` reads it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

SAME = ("checkpoint", "policy", "physics")
SUMMED = ("eval_episodes", "nonfinite_episodes")


def merge(parts: list[dict]) -> dict:
    """One report from ``parts`` (dicts of the same keys), key by key as the docstring says."""
    out = {}
    for key, first in parts[0].items():
        values = [p[key] for p in parts]
        if isinstance(first, dict):
            out[key] = merge(values)
        elif key in SUMMED:
            out[key] = int(sum(values))
        elif isinstance(first, bool) or isinstance(first, str) or first is None:
            out[key] = first
        elif "_max" in key:
            out[key] = np.max(np.asarray(values, float), axis=0).tolist()
        else:
            out[key] = np.mean(np.asarray(values, float), axis=0).tolist()
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reports", type=Path, nargs="+")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    parts = [json.loads(p.read_text()) for p in args.reports]
    for key in (*SAME, "eval_episodes"):
        if len({json.dumps(p.get(key)) for p in parts}) > 1:
            raise SystemExit(f"error: the reports differ in {key!r}: {[p.get(key) for p in parts]}")
    seeds = [p["seed"] for p in parts]
    if len(set(seeds)) < len(seeds):
        raise SystemExit(f"error: two reports share an episode seed: {seeds}")
    merged = merge(parts)
    merged["seed"] = seeds
    args.out.write_text(json.dumps(merged, indent=1))
    print(f"{len(parts)} reports, {merged['eval_episodes']} episodes: success "
          f"{merged['success_rate']:.3f}, return {merged['return']:.2f}, path "
          f"{merged['learned_path_length_m']:.3f} m")  # fmt: skip
    if "pretrained" in merged:
        gain = np.subtract(merged["return_per_seed"], merged["pretrained"]["return_per_seed"])
        above = int((gain > 0).sum())
        print(f"pre-trained return {merged['pretrained']['return']:.2f}; gain per seed "
              f"{np.round(gain, 2).tolist()}, {above}/{gain.size} above")  # fmt: skip
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
