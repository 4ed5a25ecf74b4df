"""Statistical batch of the hidden-effect tests (opt-in: ``pytest -m slow``).

N seeds per effect (``HIDDEN_BATCH_SEEDS``, default 6) plus clean logs making
up 20 % of the batch, the standard manoeuvre at ``HIDDEN_BATCH_SCALE`` (1 = full
length), run on ``HIDDEN_BATCH_WORKERS`` processes (default: all cores).  Writes
``hidden-batch.json`` (``HIDDEN_BATCH_OUT`` to choose the path; rewritten after
every case, so a long run shows its progress and an interrupted one keeps what
it did) with, per effect: detection rate, parameter error median / 90th
percentile, held-out gain median, 95 %-interval coverage, and overall: detection
rate, false-alarm rate on clean logs, runtime; then asserts the acceptance
thresholds of identification.md §5 (pairs of ``truth_models.PAIRS``,
``HIDDEN_BATCH_PAIR_SEEDS`` each, default 20 % of the batch: both named ≥ 75 %,
at least one ≥ 95 %; ``HIDDEN_BATCH_SEEDS=0`` runs the pairs alone,
``HIDDEN_BATCH_EFFECTS=a,b`` only those effects' singles):

* single-effect logs: correct name ≥ 90 %;
* clean logs: any effect named ≤ 5 % (with few clean logs: at most
  ``max(1, 5 %·n)``, the small-sample margin of §5);
* correctly named: parameters within 20 % in ≥ 90 % of cases, median ≤ 7 %;
* held-out gain ≥ 30 % in ≥ 90 % of the correctly named cases.
"""
from __future__ import annotations

import json
import math
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
import pytest

from batch_worker import run_case
from truth_models import DRAWS, PAIRS

pytestmark = pytest.mark.slow

SEEDS_PER_EFFECT = int(os.environ.get("HIDDEN_BATCH_SEEDS", "6"))
BATCH_SCALE = float(os.environ.get("HIDDEN_BATCH_SCALE", "1.0"))
WORKERS = int(os.environ.get("HIDDEN_BATCH_WORKERS", str(os.cpu_count() or 1)))
#: seeds per pair of truth_models.PAIRS (default: 20 % of the batch are pairs)
PAIR_SEEDS = int(os.environ.get("HIDDEN_BATCH_PAIR_SEEDS", str(math.ceil(SEEDS_PER_EFFECT * len(DRAWS) / 4 / len(PAIRS)))))
FIRST_SEED = 1000


def _cases() -> list[tuple[str | None, int]]:
    """Seed-major, clean logs interleaved: a partial run covers every effect evenly."""
    only = [e for e in os.environ.get("HIDDEN_BATCH_EFFECTS", "").split(",") if e]
    effects = [e for e in sorted(DRAWS) if not only or e in only]
    cases = [(e, FIRST_SEED + i) for i in range(SEEDS_PER_EFFECT) for e in effects]
    n_clean = max(2, int(math.ceil(0.25 * len(cases))))   # 20 % of the whole batch
    cases += [(pr, FIRST_SEED + 700 + i) for i in range(PAIR_SEEDS) for pr in PAIRS]
    step = len(cases) / n_clean
    for j in reversed(range(n_clean)):
        cases.insert(int(j * step), (None, FIRST_SEED + 500 + j))
    return cases


def _pct(xs, q):
    return float(np.percentile(xs, q)) if xs else None


def _summary(rows: list[dict]) -> dict:
    per_effect = {}
    for effect in sorted(DRAWS):
        rs = [r for r in rows if r["effect"] == effect]
        if not rs:
            continue
        named = [r for r in rs if r["named_ok"]]
        errs = [max(r["param_errors"].values(), default=0.0) for r in named]
        gains = [r["gain"] for r in named if r["gain"] is not None]
        cov = [c for r in named for c in r["ci_covered"]]
        per_effect[effect] = {
            "n": len(rs), "detection_rate": len(named) / len(rs),
            "param_err_median": _pct(errs, 50), "param_err_p90": _pct(errs, 90),
            "params_within_20pct": (sum(r["params_ok"] for r in named) / len(named)) if named else None,
            "gain_median": _pct(gains, 50),
            "gain_ok_rate": (sum(r["gain_ok"] for r in named) / len(named)) if named else None,
            "ci95_coverage": (sum(cov) / len(cov)) if cov else None,
            "failures": [{"seed": r["seed"], "named": r["named"], "errors": r["param_errors"],
                          "gain": r["gain"]} for r in rs if not r["ok"]]}
    singles = [r for r in rows if r["effect"] is not None and "+" not in r["effect"]]
    pairs = [r for r in rows if r["effect"] is not None and "+" in r["effect"]]
    clean = [r for r in rows if r["effect"] is None]
    named_ok = [r for r in singles if r["named_ok"]]
    all_errs = [max(r["param_errors"].values(), default=0.0) for r in named_ok]
    cov = [c for r in named_ok for c in r["ci_covered"]]
    sparse = [r["sparse_agrees"] for r in rows if r.get("sparse_agrees") is not None]
    return {
        "seeds_per_effect": SEEDS_PER_EFFECT, "scale": BATCH_SCALE, "cases": len(rows),
        "detection_rate": len(named_ok) / max(len(singles), 1),
        "false_alarm_rate": sum(bool(r["named"]) for r in clean) / max(len(clean), 1),
        "false_alarms": [{"seed": r["seed"], "named": r["named"]} for r in clean if r["named"]],
        "params_within_20pct": sum(r["params_ok"] for r in named_ok) / max(len(named_ok), 1),
        "param_err_median": _pct(all_errs, 50), "param_err_p90": _pct(all_errs, 90),
        "gain_ok_rate": sum(r["gain_ok"] for r in named_ok) / max(len(named_ok), 1),
        "ci95_coverage": (sum(cov) / len(cov)) if cov else None,
        "sparse_agreement_rate": (sum(sparse) / len(sparse)) if sparse else None,
        "sim_per_wall_median": _pct([r["sim_per_wall"] for r in rows], 50),
        "identify_s_median": _pct([r["identify_s"] for r in rows], 50),
        "identify_s_max": max((r["identify_s"] for r in rows), default=None),
        "per_effect": per_effect,
        "pairs": _pair_summary(pairs),
    }


def _pair_summary(pairs: list[dict]) -> dict:
    """identification.md §5: both named ≥ 75 %, at least one ≥ 95 %."""
    if not pairs:
        return {"n": 0}
    both = [set(r["expected"]) <= set(r["named"]) for r in pairs]
    one = [bool(set(r["expected"]) & set(r["named"])) for r in pairs]
    return {"n": len(pairs), "both_named_rate": sum(both) / len(pairs),
            "at_least_one_rate": sum(one) / len(pairs),
            "exact_rate": sum(r["named_ok"] for r in pairs) / len(pairs),
            "all_ok_rate": sum(r["ok"] for r in pairs) / len(pairs),
            "failures": [{"pair": r["effect"], "seed": r["seed"], "named": r["named"],
                          "errors": r["param_errors"], "gain": r["gain"]} for r in pairs if not r["ok"]]}


def test_hidden_batch_meets_acceptance(tmp_path):
    out = Path(os.environ.get("HIDDEN_BATCH_OUT", tmp_path / "hidden-batch.json"))
    rows, errors = [], []
    cases = _cases()
    with ProcessPoolExecutor(max_workers=max(1, WORKERS)) as pool:
        futs = [pool.submit(run_case, e, s, BATCH_SCALE, str(tmp_path / "logs")) for e, s in cases]
        for i, fut in enumerate(as_completed(futs), start=1):
            row = fut.result()
            if "error" in row:
                errors.append(f"{row['effect']} seed {row['seed']}: {row['error']}")
                continue
            rows.append(row)
            out.write_text(json.dumps({"summary": _summary(rows), "rows": rows}, indent=1, default=float))
            print(f"hidden batch {i}/{len(cases)}: {row['effect'] or 'clean'} {row['seed']} "
                  f"{'ok' if row['ok'] else 'FAIL'}", file=sys.stderr, flush=True)
    assert not errors, f"generator failures: {errors}"
    summary = _summary(rows)
    print(f"\nhidden-effect batch report: {out}")
    clean = [r for r in rows if r["effect"] is None]
    allowed_fa = max(1, int(0.05 * len(clean)))
    problems = []
    singles = [r for r in rows if r["effect"] is not None and "+" not in r["effect"]]
    pr = summary["pairs"]
    if pr["n"]:
        if pr["both_named_rate"] < 0.75:
            problems.append(f"pairs: both named in {pr['both_named_rate']:.2f} < 0.75")
        if pr["at_least_one_rate"] < 0.95:
            problems.append(f"pairs: at least one named in {pr['at_least_one_rate']:.2f} < 0.95")
    if not singles:
        assert not problems, f"{'; '.join(problems)}; report {out}"
        return
    if summary["detection_rate"] < 0.90:
        problems.append(f"detection rate {summary['detection_rate']:.2f} < 0.90")
    if len(summary["false_alarms"]) > allowed_fa:
        problems.append(f"{len(summary['false_alarms'])} false alarms on {len(clean)} clean logs "
                        f"(allowed {allowed_fa}): {summary['false_alarms']}")
    if summary["params_within_20pct"] < 0.90:
        problems.append(f"parameters within 20 % in {summary['params_within_20pct']:.2f} < 0.90")
    if summary["param_err_median"] is not None and summary["param_err_median"] > 0.07:
        problems.append(f"median parameter error {summary['param_err_median']:.3f} > 0.07")
    if summary["gain_ok_rate"] < 0.90:
        problems.append(f"held-out gain ≥ 30 % in {summary['gain_ok_rate']:.2f} < 0.90")
    weak = {e: v["detection_rate"] for e, v in summary["per_effect"].items() if v["detection_rate"] < 0.9}
    assert not problems, f"{'; '.join(problems)}; weak effects {weak}; report {out}"
