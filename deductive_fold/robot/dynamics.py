"""Fluent Dynamics: how the utility of a fold's outcome depends on the joints.

The paper chains the three spaces, dV/da = dV/dF . dF/du . du/da:

* dV/dF, from the utility model: the slope of each fluent's lambda at the observed state
  (central differences of ``UtilityModel.utility``, exact for piecewise-linear lambdas
  away from a knot, the mean of both sides at one);
* dF/du, from the cloth world and the camera: u are the points where the hands put the
  cloth down (x, y, z per hand); each is moved by +-``step`` and the move's fold is made
  again from the actual pinch points (``Fold.from_hands``), rendered and measured with the
  same sensor noise (common random numbers), central differences. The cloth world folds
  by where on the table a point goes down, so the z column is zero;
* du/da, from pinocchio: the linear rows of the grasp frame's Jacobian at the joints the
  arm had when it let go, turned into the table frame (3 x 7 per arm).

dV/du says which placement error costs the most utility; dV/da which joint matters most.
"""

from dataclasses import dataclass

import numpy as np

from ..world.folding import Fold, FoldError
from .ik import PandaKinematics
from .scene import ARMS
from .spaces import ACTUATOR_NAMES

PLACE_STEP_M = 0.01


def utility_gradient(utility, x, rel_step=1e-4):
    """dV/dF at the state ``x`` (the model's fluents, in its units)."""
    x = np.asarray(x, float)
    span = np.asarray(utility.hi_ - utility.lo_, float)
    g = np.zeros(len(x))
    for j in range(len(x)):
        h = rel_step * span[j]
        up, dn = x.copy(), x.copy()
        up[j] += h
        dn[j] -= h
        g[j] = (utility.utility(up) - utility.utility(dn)) / (2 * h)
    return g


@dataclass
class FluentDynamics:
    """The chain for one move, and what it says."""

    fluent_names: list
    u_names: list
    dV_dF: np.ndarray
    dF_du: np.ndarray
    du_da: np.ndarray
    utility: float            # V at the observed outcome

    @property
    def a_names(self):
        return list(ACTUATOR_NAMES[:14])

    @property
    def dV_du(self):
        return self.dV_dF @ self.dF_du

    @property
    def dV_da(self):
        return self.dV_du @ self.du_da

    @property
    def norm(self):
        return float(np.linalg.norm(self.dV_da))

    def most_sensitive_joint(self):
        g = self.dV_da
        j = int(np.argmax(np.abs(g)))
        return self.a_names[j], float(g[j])

    def costliest_placement(self):
        """(u name, dV/du): the placement coordinate whose error changes V the most."""
        g = self.dV_du
        k = int(np.argmax(np.abs(g)))
        return self.u_names[k], float(g[k])

    def to_dict(self):
        joint, slope = self.most_sensitive_joint()
        place, dv = self.costliest_placement()
        return {"fluents": list(self.fluent_names), "u": list(self.u_names),
                "a": self.a_names, "utility": round(self.utility, 5),
                "dV_dF": [round(float(v), 6) for v in self.dV_dF],
                "dF_du": [[round(float(v), 6) for v in row] for row in self.dF_du],
                "du_da": [[round(float(v), 6) for v in row] for row in self.du_da],
                "dV_du": [round(float(v), 6) for v in self.dV_du],
                "dV_da": [round(float(v), 6) for v in self.dV_da],
                "norm_dV_da": round(self.norm, 6),
                "most_sensitive_joint": {"joint": joint, "dV_da": round(slope, 6)},
                "costliest_placement": {"u": place, "dV_du_per_m": round(dv, 6),
                                        "utility_per_cm": round(0.01 * dv, 6)}}


def _pairs(executed_move):
    """(cloth point, release point) per hand of the move, as the executor made the fold."""
    out = []
    for h in executed_move.hands:
        if h.pinched and h.released_at is not None:
            out.append((np.asarray(h.cloth_point, float), np.asarray(h.released_at, float)))
    return out


def fluent_dynamics(utility, observer, executed_move, scene, seed=0, step=PLACE_STEP_M,
                    kinematics=None):
    """The chain for one executed move (an ``ExecutedMove`` with its cloth before), or
    None if no hand carried cloth down."""
    kin = kinematics or PandaKinematics()
    pairs = _pairs(executed_move)
    hands = [h for h in executed_move.hands if h.pinched and h.released_at is not None]
    if not pairs:
        return None
    names = list(utility.fluent_names_)
    before = executed_move.before

    def observe(places):
        fold = Fold.from_hands([(g, p) for (g, _), p in zip(pairs, places)])
        try:
            after = before.fold(fold) if fold is not None else before
        except FoldError:
            after = before
        return observer.vector(after, names, seed=seed)

    places = [p.copy() for _, p in pairs]
    x = observe(places)
    u_names, cols = [], []
    for i, h in enumerate(hands):
        for axis, name in ((0, "x"), (1, "y")):
            up = [p.copy() for p in places]
            dn = [p.copy() for p in places]
            up[i][axis] += step
            dn[i][axis] -= step
            cols.append((observe(up) - observe(dn)) / (2 * step))
            u_names.append(f"{h.arm} place {name}")
        cols.append(np.zeros(len(names)))        # the fold does not depend on the height
        u_names.append(f"{h.arm} place z")
    dF_du = np.column_stack(cols)
    du_da = np.zeros((len(u_names), 14))
    move = executed_move.move
    for i, h in enumerate(hands):
        q = move.pose(h.arm, "place").ik.q
        kin.fk(q)
        J = kin.jacobian(q)[:3]
        rot = scene.layout.base_rotation(h.arm)
        k = ARMS.index(h.arm)
        du_da[3 * i:3 * i + 3, 7 * k:7 * k + 7] = rot @ J
    return FluentDynamics(names, u_names, utility_gradient(utility, x), dF_du, du_da,
                          float(utility.utility(x)))
