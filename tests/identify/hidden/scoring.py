"""Score one identifier result (spec JSON) against a hidden-effect answer key.

Rules (docs/hidden-effect-tests.md): the verdict must name exactly the
expected effects (clean: none); each scored parameter within 20 % of the
truth's equivalent — for scales (``scale``, ``efficiency``, ``sx``..) 20 % of
the *deviation from 1*, for vectors (biases, wind, CoM, misalignment) 20 % of
the vector's length, for delays max(20 %, one 10 ms log sample); held-out
gain ≥ 30 % (``heldout_gain_vs_trimmed_baseline`` when the result has it: the effects' own gain,
without the thrust trim's credit).  A confounded alternative counts only if the identifier flags
the truth effect in its ``confounded_with``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

REL_TOL = 0.20
MIN_GAIN = 0.30
LOG_SAMPLE_S = 0.01
#: parameters scored together as one vector (relative to the vector's length)
VECTORS = {
    "wind": ("wn_m_s", "we_m_s"),
    "com_offset": ("dx_m", "dy_m"),
    "gyro_bias": ("bx_rad_s", "by_rad_s", "bz_rad_s"),
    "accel_bias": ("bx_m_s2", "by_m_s2"),      # b_z: see truth_models.answer_key
    "imu_misalignment": ("roll_rad", "pitch_rad", "yaw_rad"),
    "inertia_error": ("sx", "sy"),
}
NEUTRAL_ONE = ("scale", "efficiency", "sx", "sy", "sz")


@dataclass
class Score:
    """Outcome for one log."""
    named_ok: bool
    named: list[str]
    expected: list[str]
    param_errors: dict[str, float] = field(default_factory=dict)   # "effect.param" → relative error
    params_ok: bool = True
    gain: float | None = None
    gain_ok: bool = True
    confound_flagged: bool = False
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.named_ok and self.params_ok and self.gain_ok

    def describe(self) -> str:
        return (f"named {self.named} (expected {self.expected}), param rel. errors "
                f"{ {k: round(v, 3) for k, v in self.param_errors.items()} }, gain {self.gain}; "
                + "; ".join(self.notes))


def _verdict(result: dict) -> dict[str, dict]:
    return {v["effect"]: v.get("params", {}) for v in result.get("verdict", [])}


def _confounds(result: dict, name: str) -> set[str]:
    out: set[str] = set()
    for c in result.get("candidates", []):
        if c.get("effect") == name:
            out.update(c.get("confounded_with", []))
    return out


def _alongside_params(result: dict, name: str) -> dict:
    """The drag reported inside a wind entry (verdict params or candidate ``drag_alongside``)."""
    for v in result.get("verdict", []):
        if v.get("effect") == name and isinstance(v.get("params"), dict):
            if "drag_alongside" in v:
                return v["drag_alongside"]
            if "k_xy_n_s_m" in v["params"]:
                return v["params"]
    for c in result.get("candidates", []):
        if c.get("effect") == name and isinstance(c.get("drag_alongside"), dict):
            return c["drag_alongside"]
    return {}


def param_error(effect: str, key: str, truth: dict, found: dict) -> float:
    """Relative error of one scored parameter (or vector) by the rules above."""
    vec = VECTORS.get(effect)
    if vec is not None and key in vec:
        t = [truth[k] for k in vec]
        f = [float(found.get(k, 0.0)) for k in vec]
        if key in NEUTRAL_ONE:
            t, f = [x - 1.0 for x in t], [x - 1.0 for x in f]
        norm = math.sqrt(sum(x * x for x in t))
        return math.sqrt(sum((a - b) ** 2 for a, b in zip(t, f))) / max(norm, 1e-12)
    t, f = float(truth[key]), float(found.get(key, math.nan))
    if key == "motor":
        return 0.0 if int(round(f)) == int(t) else math.inf
    if key in NEUTRAL_ONE:
        t, f = t - 1.0, f - 1.0
    if key == "delay_s":
        return abs(f - t) / max(abs(t), LOG_SAMPLE_S / REL_TOL)
    return abs(f - t) / max(abs(t), 1e-12)


def score(result: dict, key: dict) -> Score:
    """Compare ``result`` (identifier JSON) with ``key`` (truth_models.answer_key)."""
    named = _verdict(result)
    expected = key["expected"]
    alongside = key.get("alongside", {})
    sc = Score(named_ok=False, named=list(named), expected=list(expected))
    optional = {n for terms in alongside.values() for n in terms}
    exact = set(expected) <= set(named) <= set(expected) | optional
    alt_ok = False
    if not exact and len(expected) == 1:
        (truth_name,) = expected
        for alt, alt_params in key.get("confound_ok", {}).get(truth_name, {}).items():
            if set(named) == {alt} and truth_name in _confounds(result, alt):
                alt_ok = True
                sc.confound_flagged = True
                sc.notes.append(f"named {alt}, flagged confounded with {truth_name}")
                for k in alt_params:
                    err = param_error(alt, k, alt_params, named[alt])
                    sc.param_errors[f"{alt}.{k}"] = err
                    sc.params_ok = sc.params_ok and err <= REL_TOL
    sc.named_ok = exact or alt_ok
    if exact:
        for eff, truth_params in expected.items():
            done_vec = False
            for k in key["scored"].get(eff, list(truth_params)):
                vec = VECTORS.get(eff)
                if vec is not None and k in vec:
                    if done_vec:
                        continue
                    done_vec = True
                    label = f"{eff}.{'|'.join(vec)}"
                else:
                    label = f"{eff}.{k}"
                err = param_error(eff, k, truth_params, named[eff])
                sc.param_errors[label] = err
                if not err <= REL_TOL:
                    sc.params_ok = False
        for eff, terms in alongside.items():
            for term, truth_params in terms.items():
                found = named.get(term) or _alongside_params(result, eff)
                for k in truth_params:
                    err = param_error(term, k, truth_params, found)
                    sc.param_errors[f"{eff}+{term}.{k}"] = err
                    if not err <= REL_TOL:
                        sc.params_ok = False
    if expected:
        # the stricter figure when given: against the baseline with its fitted thrust trim
        # (the spec's heldout_gain is against the bare baseline and credits the trim too)
        gj = result.get("gain", {})
        g = gj.get("heldout_gain_vs_trimmed_baseline", gj.get("heldout_gain"))
        sc.gain = None if g is None else float(g)
        sc.gain_ok = sc.gain is not None and sc.gain >= MIN_GAIN
    return sc
