"""Run every benchmark figure, print it with its baseline ratio, write ``benchmarks/results.json``.

Usage::

    python -m benchmarks                 # all figures (about 3 minutes on 2 cores)
    python -m benchmarks --quick         # shorter runs, same figures (smoke check)
    python -m benchmarks --only full_stack_100,plant_step

Each figure runs in a child process (``--figure NAME``) so its peak RSS is its
own; the parent adds the RotorPy ratios and the target verdicts.  Figures are
wall-clock measurements on whatever else the machine is doing: the JSON keeps
CPU time beside wall time for the lockstep so load shows up as a gap.
"""
from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
from pathlib import Path

from benchmarks.measure import peak_rss_mb, ratio

OUT = Path(__file__).with_name("results.json")
#: the fidelity setting of the headline lockstep figures: AeroQuad's oversampling
DEFAULT_SPINS = 5


def _fig_rotorpy(quick: bool) -> dict:
    from benchmarks import reference_rotorpy as R
    why = R.available()
    if why:
        return {"unavailable": why}
    d = 2.0 if quick else R.DURATION_S
    return {"rtf_100hz": R.fly(100, d), "rtf_1khz": R.fly(1000, d / 5 if quick else d)}


#: the headline flight's length: issue 16's target is stated for 120 sim-s of whole-process,
#: headless flight (the scenario's 10 s of boot, take-off and steps, then its altitude hold)
HEADLINE_S = 120.0
#: the scenario's own length: the boot calibrations and the take-off are a fifth of it
SHORT_S = 10.0


def _stack(rate: int, quick: bool) -> dict:
    from benchmarks import figures_stack as F
    F.warm_up()
    d = 3.0 if quick else SHORT_S
    from benchmarks.figures_profile import stack_profile
    runs = [F.fly_full_stack(rate, DEFAULT_SPINS, 3.0 if quick else HEADLINE_S) for _ in range(1 if quick else 3)]
    best = max(runs, key=lambda r: r["rtf"])
    short = [F.fly_full_stack(rate, DEFAULT_SPINS, d) for _ in range(1 if quick else 3)]
    return {"headline": best, "runs_rtf": [r["rtf"] for r in runs],
            "short_flight": max(short, key=lambda r: r["rtf"]), "short_runs_rtf": [r["rtf"] for r in short],
            "reference_paths": F.fly_full_stack(rate, DEFAULT_SPINS, d, reference=True),
            "oversample_1": F.fly_full_stack(rate, 1, d),
            "no_mavlink": F.fly_full_stack(rate, DEFAULT_SPINS, d, mavlink=False),
            "profile": stack_profile(rate, DEFAULT_SPINS, d)}


def _fig(name: str, quick: bool) -> dict:
    if name == "rotorpy":
        return _fig_rotorpy(quick)
    if name == "full_stack_100":
        return _stack(100, quick)
    if name == "full_stack_400":
        return _stack(400, quick)
    if name == "plant_step":
        from benchmarks.figures_plant import plant_step
        return plant_step(5_000 if quick else 50_000, 300 if quick else 2_000)
    if name == "many_vehicles":
        from benchmarks.figures_plant import many_vehicles
        return many_vehicles(200 if quick else 1000, 200 if quick else 1000)
    if name == "identify":
        from benchmarks.figures_tools import identify_log
        return identify_log()
    if name == "mavlink":
        from benchmarks.figures_stack import mavlink_rates
        return mavlink_rates(50 if quick else 300, 2_000 if quick else 20_000)
    if name == "live_view":
        from benchmarks.figures_view import live_view_cost
        return live_view_cost(3.0 if quick else 20.0, 1 if quick else 5)
    if name == "startup":
        from benchmarks.figures_tools import startup
        return startup(1 if quick else 3)
    if name == "parse":
        from benchmarks.figures_parse import parse_cost
        return parse_cost(2_000 if quick else 20_000, 2_000 if quick else 20_000)
    if name == "monte_carlo":
        from benchmarks.figures_sweep import monte_carlo
        return monte_carlo(6 if quick else 40)
    raise SystemExit(f"benchmarks: unknown figure {name!r}")


FIGURES = ("rotorpy", "full_stack_100", "full_stack_400", "plant_step", "identify", "many_vehicles",
           "mavlink", "startup", "live_view", "parse", "monte_carlo")


def _child(name: str, quick: bool) -> dict:
    out = subprocess.run([sys.executable, "-m", "benchmarks.run", "--figure", name] + (["--quick"] if quick else []),
                         capture_output=True, text=True)
    if out.returncode != 0:
        return {"error": (out.stderr or out.stdout).strip().splitlines()[-1:]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def _verdicts(r: dict) -> list[dict]:
    """Each issue target: wall-clock figure, CPU-time figure (what one uncontended core gives), met or not."""
    rows = []

    def add(what, value, value_cpu, target, good, unit):
        rows.append({"target": what, "value": value, "value_cpu": value_cpu, "goal": target, "unit": unit,
                     "met": None if value is None else bool(good(value)),
                     "met_cpu": None if value_cpu is None else bool(good(value_cpu)),
                     "fraction_of_goal": ratio(value, target), "fraction_of_goal_cpu": ratio(value_cpu, target)})

    for key, goal in (("full_stack_100", 200.0), ("full_stack_400", 100.0)):
        h = r.get(key, {}).get("headline", {})
        add(f"{key}: real-time factor (spins_per_frame={DEFAULT_SPINS}, MAVLink on)", h.get("rtf"), h.get("rtf_cpu"),
            goal, lambda x, g=goal: x >= g, "x")
        add(f"{key}: peak RSS", r.get(key, {}).get("peak_rss_mb"), None, 300.0, lambda x: x <= 300.0, "MB")
    ps = r.get("plant_step", {})
    add("plant step compiled (per Plant.advance(1) call)", ps.get("compiled_us_per_step_per_call"),
        ps.get("compiled_us_per_step_per_call_cpu"), 2.0, lambda x: x <= 2.0, "µs")
    add("plant step compiled (inside one call, as in the batch)", ps.get("compiled_us_per_step_in_kernel"),
        ps.get("compiled_us_per_step_in_kernel_cpu"), 2.0, lambda x: x <= 2.0, "µs")
    add("plant step plain Python (FCSIM_JIT=0)", ps.get("plain_python_us_per_step"), None, 12.0,
        lambda x: x <= 12.0, "µs")
    add("identify on a 90 s log", r.get("identify", {}).get("identify_wall_s"),
        r.get("identify", {}).get("identify_cpu_s"), 10.0, lambda x: x <= 10.0, "s")
    mv = r.get("many_vehicles", {})
    add("batch vehicle-steps/s (one thread)", mv.get("batch_plant_vehicle_steps_per_s"),
        mv.get("batch_plant_vehicle_steps_per_cpu_s"), 1e6, lambda x: x >= 1e6, "/s")
    add("batch vehicle-steps/s (numba threads, wall)", mv.get("threaded_batch_vehicle_steps_per_s"), None, 1e6,
        lambda x: x >= 1e6, "/s")
    lv = r.get("live_view", {})
    add("live browser view: lockstep slowdown (fcsim sitl --view, a page polling)",
        None if "cost_fraction" not in lv else 100.0 * lv["cost_fraction"],
        None if "cost_fraction_cpu" not in lv else 100.0 * lv["cost_fraction_cpu"], 5.0,
        lambda x: x <= 5.0, "%")
    add("live browser view: tap + server CPU over the lockstep's (accounted)",
        None if "accounted_fraction_median" not in lv else 100.0 * lv["accounted_fraction_median"],
        None, 5.0, lambda x: x <= 5.0, "%")
    add("first heartbeat after start, warm numba cache", r.get("startup", {}).get("first_heartbeat_s"), None, 1.0,
        lambda x: x <= 1.0, "s")
    add("first heartbeat after start, fresh install (empty numba cache)",
        r.get("startup", {}).get("fresh_cache_first_heartbeat_s"), None, 2.0, lambda x: x <= 2.0, "s")
    add("first heartbeat, the start after the background compile (warm)",
        r.get("startup", {}).get("second_start_after_fresh_s"), None, 1.0, lambda x: x <= 1.0, "s")
    return rows


def _ratios(r: dict) -> None:
    rp = r.get("rotorpy", {})
    r100 = rp.get("rtf_100hz", {}).get("rtf")
    r1k = rp.get("rtf_1khz", {}).get("rtf")
    for key in ("full_stack_100", "full_stack_400"):
        fs = r.get(key)
        if not fs or "headline" not in fs:
            continue
        # the ratios compare flights of one length: RotorPy and the reference paths fly the 10 s shape
        v = fs.get("short_flight", fs["headline"])["rtf"]
        fs["ratio_to_rotorpy_100hz"] = ratio(v, r100)
        fs["ratio_to_rotorpy_1khz"] = ratio(v, r1k)
        fs["ratio_to_reference_paths"] = ratio(v, fs["reference_paths"]["rtf"])


def _print(r: dict) -> None:
    def f(v, nd=1):
        return "n/a" if v is None else (f"{v:,.{nd}f}" if isinstance(v, (int, float)) else str(v))
    rp = r.get("rotorpy", {})
    print("fcsim benchmarks (" + r["machine"]["python"] + ", " + r["machine"]["cpu"] + ")")
    if "rtf_100hz" not in rp:
        print(f"  RotorPy reference: {rp.get('unavailable') or rp.get('error') or 'not run'}")
    else:
        print(f"  RotorPy 3.0 reference, hover+steps 10 s: {f(rp['rtf_100hz']['rtf'], 2)}x at 100 Hz, "
              f"{f(rp['rtf_1khz']['rtf'], 2)}x at 1 kHz")
    for key in ("full_stack_100", "full_stack_400"):
        fs = r.get(key, {})
        if "headline" not in fs:
            print(f"  {key}: {fs.get('error')}")
            continue
        h = fs["headline"]
        sh = fs.get("short_flight", {})
        print(f"  (a) {key}, {f(h['sim_s'], 0)} s flight: {f(h['rtf'])}x real time (CPU {f(h['rtf_cpu'])}x), "
              f"{f(h['us_per_frame'])} µs/frame, spins_per_frame={h['spins_per_frame']}, MAVLink {h['mavlink_tx']} msgs; "
              f"the {f(sh.get('sim_s'), 0)} s flight (boot calibrations, take-off, steps): {f(sh.get('rtf'))}x, "
              f"{f(sh.get('us_per_frame'))} µs/frame, which the ratios use: "
              f"{f(fs['ratio_to_rotorpy_100hz'])}x RotorPy@100Hz, {f(fs['ratio_to_rotorpy_1khz'])}x RotorPy@1kHz, "
              f"{f(fs['ratio_to_reference_paths'], 2)}x the numpy/filterpy path ({f(fs['reference_paths']['rtf'])}x); "
              f"--oversample 1: {f(fs['oversample_1']['rtf'])}x; no MAVLink: {f(fs['no_mavlink']['rtf'])}x; "
              f"peak RSS {f(fs.get('peak_rss_mb'))} MB")
        if "profile" in fs:
            from benchmarks.figures_profile import format_profile
            print("\n".join("      " + line for line in format_profile(fs["profile"])))
    ps = r.get("plant_step", {})
    print(f"  (b) plant step: {f(ps.get('compiled_us_per_step_per_call'), 2)} µs per call compiled "
          f"({f(ps.get('compiled_us_per_step_in_kernel'), 2)} µs inside one call), plain Python "
          f"{f(ps.get('plain_python_us_per_step'))} µs; RotorPy {f(ps.get('rotorpy_us_per_step'))} µs "
          f"= {f(ps.get('ratio_rotorpy_to_compiled'), 0)}x ours; peak RSS {f(ps.get('peak_rss_mb'))} MB")
    idf = r.get("identify", {})
    print(f"  (c) identify, 90 s log: {f(idf.get('identify_wall_s'), 2)} s ({f(idf.get('ratio_identify_to_read'))}x "
          f"reading the log, {f(idf.get('read_log_wall_s'), 2)} s); {idf.get('how')}; peak RSS {f(idf.get('peak_rss_mb'))} MB")
    mv = r.get("many_vehicles", {})
    print(f"  (d) many vehicles: {f(mv.get('batch_plant_vehicle_steps_per_s'), 0)} vehicle-steps/s one thread, "
          f"{f(mv.get('threaded_batch_vehicle_steps_per_s'), 0)} on {mv.get('threads')} threads, "
          f"{f(mv.get('batch_controlled_vehicle_steps_per_s'), 0)} with the PD controller; "
          f"{f(mv.get('ratio_batch_to_python_loop'))}x a Python loop of Plant.advance, "
          f"{f(mv.get('ratio_batch_to_rotorpy'), 0)}x RotorPy; peak RSS {f(mv.get('peak_rss_mb'))} MB")
    mk = r.get("mavlink", {})
    print(f"  (e) MAVLink: out {f(mk.get('out_msgs_per_s'), 0)} msgs/s ({f(mk.get('ratio_out_to_raw'), 2)}x raw "
          f"pymavlink encode+send), in {f(mk.get('in_msgs_per_s'), 0)} msgs/s ({f(mk.get('ratio_in_to_raw'), 2)}x raw "
          f"pymavlink parse); peak RSS {f(mk.get('peak_rss_mb'))} MB")
    mc = r.get("monte_carlo", {})
    if "wall_s" in mc:
        print(f"  (i) Monte Carlo: {mc['flights_run']} of {mc['flights_in_spec']} 60 s flights on {mc['workers']} "
              f"worker processes in {f(mc['wall_s'])} s ({f(mc['sim_s_per_wall_s'])} sim-s per wall-s); "
              f"all {mc['flights_in_spec']}: {'≈ ' if mc['estimated'] else ''}{f(mc['estimated_wall_s_for_spec'] / 60)} min")
    su = r.get("startup", {})
    print(f"  (f) start-up to first heartbeat: {f(su.get('first_heartbeat_s'), 2)} s warm, "
          f"{f(su.get('fresh_cache_first_heartbeat_s'), 2)} s fresh (empty numba cache, Python kernel; "
          f"background compile {f(su.get('background_compile_s'))} s), "
          f"{f(su.get('second_start_after_fresh_s'), 2)} s the start after, "
          f"{f(su.get('fresh_compile_in_process_first_heartbeat_s'), 2)} s fresh compiling in process "
          f"(FCSIM_JIT=1); ({f(su.get('ratio_to_imports'))}x "
          f"importing the stack, {f(su.get('python_import_stack_s'), 2)} s); peak RSS {f(su.get('peak_rss_mb'))} MB")
    lv = r.get("live_view", {})
    if "with_view" in lv:
        print(f"  (g) live view: {f(lv['without_view']['rtf'])}x real time without, {f(lv['with_view']['rtf'])}x "
              f"with fcsim sitl --view and a page polling ({lv['with_view'].get('polls')} polls, "
              f"{lv['with_view'].get('rows_received')} rows): {f(100 * lv['cost_fraction'], 1)} % slower "
              f"(CPU time {f(100 * lv['cost_fraction_cpu'], 1)} %, lockstep thread "
              f"{f(100 * lv['cost_fraction_lockstep_thread_cpu'], 1)} %); accounted (tap + server CPU "
              f"over the lockstep's) {f(100 * lv['accounted_fraction_median'], 2)} %")
    elif lv:
        print(f"  (g) live view: {lv.get('error')}")
    pc = r.get("parse", {})
    print(f"  (h) receive parse cost: garbage {f(pc.get('garbage_us_per_byte'), 3)} µs/B "
          f"(pymavlink {f(pc.get('garbage_us_per_byte_pymavlink'), 3)}, {f(pc.get('ratio_garbage'))}x), "
          f"bit-flipped {f(pc.get('flipped_us_per_frame'), 2)} µs/frame (pymavlink "
          f"{f(pc.get('flipped_us_per_frame_pymavlink'), 2)}, {f(pc.get('ratio_flipped'))}x; passed "
          f"{pc.get('flipped_passed')} vs {pc.get('flipped_passed_pymavlink')}), valid "
          f"{f(pc.get('valid_us_per_frame'), 2)} µs/frame (pymavlink {f(pc.get('valid_us_per_frame_pymavlink'), 2)}, "
          f"{f(pc.get('ratio_valid'), 2)}x); CPU time: {f(pc.get('garbage_us_per_byte_cpu'), 4)} / "
          f"{f(pc.get('flipped_us_per_frame_cpu'), 2)} / {f(pc.get('valid_us_per_frame_cpu'), 2)} µs "
          f"(pymavlink {f(pc.get('garbage_us_per_byte_pymavlink_cpu'), 4)} / "
          f"{f(pc.get('flipped_us_per_frame_pymavlink_cpu'), 2)} / {f(pc.get('valid_us_per_frame_pymavlink_cpu'), 2)})")
    print("  targets:")
    for v in r["targets"]:
        mark = "n/a " if v["met"] is None else ("MET " if v["met"] else "MISS")
        cpu = "" if v["value_cpu"] is None else (f"; CPU time {f(v['value_cpu'], 2)} {v['unit']} "
                                                 f"({'met' if v['met_cpu'] else 'missed'})")
        print(f"    [{mark}] {v['target']}: {f(v['value'], 2)} {v['unit']} (goal {f(v['goal'], 0)}, "
              f"{f(v['fraction_of_goal'], 2)} of it){cpu}")


def main(argv: list[str] | None = None) -> int:
    """Run the chosen figures in child processes, print them with their verdicts, write the JSON."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short runs (smoke check, numbers not comparable)")
    ap.add_argument("--only", default=None, help="comma-separated figures: " + ",".join(FIGURES))
    ap.add_argument("--out", default=str(OUT), help="JSON output (default benchmarks/results.json)")
    ap.add_argument("--figure", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.figure:
        res = _fig(args.figure, args.quick)
        res["peak_rss_mb"] = peak_rss_mb()
        print(json.dumps(res))
        return 0
    names = FIGURES if not args.only else tuple(n.strip() for n in args.only.split(","))
    results: dict = {"machine": {"python": platform.python_version(), "cpu": platform.processor() or platform.machine(),
                                 "quick": args.quick}}
    for name in names:
        print(f"  running {name} ...", file=sys.stderr, flush=True)
        results[name] = _child(name, args.quick)
    _ratios(results)
    results["targets"] = _verdicts(results)
    _print(results)
    Path(args.out).write_text(json.dumps(results, indent=1) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
