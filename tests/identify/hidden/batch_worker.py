"""One case of the statistical batch, run in a worker process: fly, identify, score.

Module-level so ``concurrent.futures.ProcessPoolExecutor`` can pickle it. The worker
sees what the in-process tests see: the CSV goes to the identifier through its public
entry point, the answer key stays here.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))


def _coverage(result: dict, key: dict) -> list[bool]:
    """Per scored scalar parameter of a correctly named effect: truth inside its ci95."""
    from scoring import VECTORS
    out = []
    named = {v["effect"]: v for v in result.get("verdict", [])}
    for eff, truth in key["expected"].items():
        v = named.get(eff)
        if v is None or not isinstance(v.get("ci95"), dict):
            continue
        for k in key["scored"].get(eff, list(truth)):
            ci = v["ci95"].get(k)
            if k == "motor" or not ci or k not in truth or eff in VECTORS and k not in VECTORS[eff]:
                continue
            out.append(bool(ci[0] <= truth[k] <= ci[1]))
    return out


def run_case(effect: str | None, seed: int, scale: float, out_dir: str) -> dict:
    """Fly (effect, seed) at ``scale``, identify the CSV, score it; the batch row."""
    from generator import BASELINE_VEHICLE, fly
    from scoring import score
    from fcsim.identify.pipeline import identify
    from fcsim.pacing import WallPacer
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    try:
        csv, key = fly(effect, seed, d, scale)
    except RuntimeError as exc:                 # a crash of the manoeuvre: a generator failure
        return {"effect": effect, "seed": seed, "error": f"generator: {exc}"}
    wall = WallPacer(speedup=None)
    result = identify([str(csv)], vehicle_path=str(BASELINE_VEHICLE), progress=False)
    ident_s = wall.wall_elapsed_s()
    csv.unlink()                                # ~3 MB a log; the row keeps what matters
    sc = score(result, key)
    cov = _coverage(result, key) if sc.named_ok else []
    return {"effect": effect, "seed": seed, "named": sc.named, "named_ok": sc.named_ok,
            "params_ok": sc.params_ok, "param_errors": sc.param_errors, "gain": sc.gain,
            "gain_ok": sc.gain_ok, "ok": sc.ok, "notes": sc.notes, "ci_covered": cov,
            "sim_per_wall": key["sim_per_wall"], "identify_s": ident_s,
            "expected": key["expected"], "confound_flagged": sc.confound_flagged,
            "sparse_agrees": result.get("sparse_check", {}).get("agrees_with_verdict"),
            "duration_s": key["duration_s"] if math.isfinite(key["duration_s"]) else None}
