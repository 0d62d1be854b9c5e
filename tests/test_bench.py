"""``hdmpjax bench`` at tiny sizes: every DMP row is produced, with its accuracy (speed itself is
measured by the script, never asserted here)."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_bench_writes_rollout_fit_and_reference_rows_with_their_errors(tmp_path):
    out = tmp_path / "bench.json"
    cmd = [sys.executable, "experiments/benchmark.py", "--batches", "1", "4", "--out", str(out)]
    subprocess.run(cmd, cwd=ROOT, check=True, timeout=600, capture_output=True, text=True)
    results = json.loads(out.read_text())["results"]
    kinds = {(r["bench"], r.get("forcing"), r.get("integrator")) for r in results}
    assert kinds == {
        ("numpy_reference", None, None),
        ("dmp_rollout", "rbf50", "euler"),
        ("dmp_rollout", "rbf50", "rk4"),
        ("dmp_rollout", "mlp3x32", "euler"),
        ("dmp_fit", None, None),
    }
    for r in results:
        assert r["run_s"] > 0 and (r.get("rollouts_per_s") or r.get("fits_per_s")) > 0
    rk4 = next(r for r in results if r.get("integrator") == "rk4")
    euler = next(r for r in results if r.get("integrator") == "euler" and r["forcing"] == "rbf50")
    assert rk4["error_m"]["demo_step"] < 1e-4 and rk4["error_m"]["1ms"] < 1e-4  # any step
    assert euler["error_m"]["demo_step"] < 1e-6 < 1e-4 < euler["error_m"]["1ms"]  # its own only
