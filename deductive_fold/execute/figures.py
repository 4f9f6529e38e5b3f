"""The paper's Figure 5: predicted against actual utility gain, per step, from executions.

    gains = step_gains([load_execution(p) for p in paths])
    gain_figure(gains, "figure5.png")

Each made step of each execution gives a point: x the step's predicted gain, as the
execution recorded it before the fold (``predicted``; closed loop, by default, made from
the state seen just before it, ``made_from`` says so), or ``against="plan-own"``: the
plan's own prediction, made at its last (re-)plan (``plan_prediction``), or
``"expected"``: the gain its fold should have made, as the robot planned it, or
``"one-step"``: the operator's effect from the observed state), y the actual gain
(executed, then seen by the camera and measured). One marker per garment kind (a
garment of a user's outline is named so), the diagonal y = x of a perfect prediction,
steps flagged as faults drawn hollow in red, and per kind and over all the Pearson r and
the mean absolute error in the legend.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import DataError

AGAINST = {"plan": ("predicted", "the step's prediction, made before the fold"),
           "plan-own": ("plan_prediction", "the plan's own prediction, at its last plan"),
           "one-step": ("one_step", "predicted one step from the observed state"),
           "expected": ("expected", "what the executed fold should have made")}
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">", "h", "*", "p")


@dataclass
class StepGain:
    kind: str
    execution: str
    step: int
    operator: str
    predicted: float
    actual: float
    flagged: bool
    fault: str = None         # an injected fault's kind (robot runs), if any

    def to_dict(self):
        return {"kind": self.kind, "execution": self.execution, "step": self.step,
                "operator": self.operator, "predicted": round(self.predicted, 6),
                "actual": round(self.actual, 6), "flagged": self.flagged, "fault": self.fault}


def step_gains(executions, against="plan", names=None):
    """StepGains of the made steps of ``executions`` (``Execution`` objects; ``names``
    label them, default their garment and seed)."""
    if against not in AGAINST:
        raise DataError(f"--against must be one of {', '.join(AGAINST)}, got {against!r}")
    part = AGAINST[against][0]
    out = []
    for k, ex in enumerate(executions):
        name = names[k] if names else f"{ex.garment.get('kind')} seed {ex.garment.get('seed')}"
        for s in ex.done:
            if part not in s:
                raise DataError(f"{name}: step {s['index']} has no {part!r} gain (only a "
                                f"robot execution records what its fold should have made)")
            fault = ((s.get("actuator") or {}).get("fault_injected") or {}).get("kind")
            out.append(StepGain(str(ex.garment.get("kind")), name, s["index"], s["operator"],
                                float(s[part]["gain"]), float(s["observed"]["gain"]),
                                bool((s.get("detection") or {}).get("flagged")), fault))
    return out


def agreement(gains):
    """{n, pearson_r, mae} of predicted against actual (r None for fewer than 2 points or
    no spread)."""
    p = np.array([g.predicted for g in gains], float)
    a = np.array([g.actual for g in gains], float)
    r = None
    if len(p) >= 2 and np.std(p) > 0 and np.std(a) > 0:
        r = float(np.corrcoef(p, a)[0, 1])
    return {"n": len(p), "pearson_r": r,
            "mae": float(np.mean(np.abs(p - a))) if len(p) else None}


def kind_label(kind):
    """A garment kind as a legend names it: a user's outline says so."""
    from ..world.garments import KINDS

    return kind if kind in KINDS else f"{kind} (user outline)"


def _r(v):
    return "-" if v is None else f"{v:.2f}"


def gain_figure(gains, path, against="plan", title=None, fmt=None, dpi=None):
    """Draw the scatter of ``gains`` (StepGains) to ``path``; returns the written path."""
    from ..plotting import DPI, plt, save_figure

    if not gains:
        raise DataError("no steps were made: nothing to draw")
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    kinds = list(dict.fromkeys(g.kind for g in gains))
    said = False
    for i, kind in enumerate(kinds):
        pts = [g for g in gains if g.kind == kind]
        st = agreement(pts)
        x = np.array([g.predicted for g in pts])
        y = np.array([g.actual for g in pts])
        flag = np.array([g.flagged for g in pts])
        m = MARKERS[i % len(MARKERS)]
        sc = ax.scatter(x[~flag], y[~flag], marker=m, s=36, alpha=0.8,
                        label=f"{kind_label(kind)} ({st['n']} steps, r {_r(st['pearson_r'])}, "
                              f"MAE {st['mae']:.2f})")
        if flag.any():
            ax.scatter(x[flag], y[flag], marker=m, s=60, facecolors="none",
                       edgecolors="red", linewidths=1.4,
                       label=None if said else "flagged as a fault (red outline)")
            said = True
            ax.scatter(x[flag], y[flag], marker=m, s=14, color=sc.get_facecolor()[0])
    allv = np.array([[g.predicted, g.actual] for g in gains])
    lo, hi = float(allv.min()), float(allv.max())
    pad = 0.06 * (hi - lo or 1.0)
    ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], color="grey", lw=1, ls="--",
            label="y = x (a perfect prediction)")
    ax.set_xlim(lo - pad, hi + pad)
    ax.set_ylim(lo - pad, hi + pad)
    ax.set_aspect("equal")
    st = agreement(gains)
    ax.set_xlabel(f"predicted utility gain ({AGAINST[against][1]})")
    ax.set_ylabel("actual utility gain (executed, then perceived)")
    ax.set_title(title or f"Predicted vs actual gain: {st['n']} steps, r "
                          f"{_r(st['pearson_r'])}, MAE {st['mae']:.2f}")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=2, fontsize=7,
              frameon=False)
    return save_figure(fig, path, fmt, dpi or DPI)
