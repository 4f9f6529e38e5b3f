"""Fluent Dynamics: dV/da = dV/dF . dF/du . du/da checked against moving the joints, and
the fold the cloth world makes from where the hands went."""

import numpy as np
import pytest

from deductive_fold.robot.dynamics import fluent_dynamics, utility_gradient
from deductive_fold.robot.execution import Executor
from deductive_fold.robot.grounding import Grounder
from deductive_fold.robot.ik import PandaKinematics
from deductive_fold.robot.pictures import StepPictures
from deductive_fold.robot.scene import RobotScene
from deductive_fold.world.demos import demonstrate
from deductive_fold.world.folding import Fold, FoldError


class CentroidObserver:
    """Fluents without a camera: where the cloth's material lies (its centroid), smooth
    in the fold line, unlike a bounding box that kinks at an axis-aligned fold."""

    def vector(self, cloth, names, seed=0):
        a = np.array([layer.area for layer in cloth.layers])
        c = np.array([layer.shape.centroid.coords[0] for layer in cloth.layers])
        return a @ c / a.sum()


class LinearUtility:
    fluent_names_ = ["centroid_x", "centroid_y"]
    lo_ = np.zeros(2)
    hi_ = np.ones(2)
    w = np.array([-3.0, -2.0])

    def utility(self, x):
        return np.asarray(x, float) @ self.w


def _moved_joint_utility(utility, observer, kin, move, hands, i, q, j, delta, rot, base):
    """V after hand ``i`` let go with its joint ``j`` moved by ``delta``."""
    qq = q.copy()
    qq[j] += delta
    places = [h.released_at for h in hands]
    places[i] = (rot @ kin.fk(qq)[0] + base)[:2]
    fold = Fold.from_hands(list(zip([h.cloth_point for h in hands], places)))
    return utility.utility(observer.vector(move.before.fold(fold), None))


def test_the_chain_predicts_what_moving_a_joint_does_to_the_utility(tmp_path):
    demo = demonstrate("towel", ["fold_third_v_from_left"], seed=2)
    cloth, action = demo.states[0], demo.actions[0]
    with RobotScene() as scene:
        grounder = Grounder(scene)
        pictures = StepPictures(tmp_path, prefix="s0_", title="step 0", width=240,
                                height=180)
        done = Executor(scene).execute(grounder.ground(cloth, action), cloth,
                                       on_event=pictures)
        move = done.moves[0]
        utility, observer = LinearUtility(), CentroidObserver()
        fd = fluent_dynamics(utility, observer, move, scene, step=0.005)
        assert fd.dV_dF == pytest.approx(utility.w)
        assert fd.dV_da.shape == (14,) and fd.du_da.shape == (len(fd.u_names), 14)
        # move each joint of a working arm a little at its place configuration: the
        # fold follows the hand, and V changes as the chain says
        kin = PandaKinematics()
        hands = [h for h in move.hands if h.pinched]
        for i, h in enumerate(hands):
            q = move.move.pose(h.arm, "place").ik.q
            rot, base = scene.base_frame(h.arm)
            k = ["left", "right"].index(h.arm)
            for j in range(7):
                eps = 1e-3
                v = [_moved_joint_utility(utility, observer, kin, move, hands, i, q, j, d,
                                          rot, base) for d in (eps, -eps)]
                direct = (v[0] - v[1]) / (2 * eps)
                assert fd.dV_da[7 * k + j] == pytest.approx(direct, abs=0.02 + 0.05 * abs(direct))
        joint, slope = fd.most_sensitive_joint()
        assert abs(slope) == pytest.approx(np.abs(fd.dV_da).max())
        name, dv = fd.costliest_placement()
        assert name.endswith(("x", "y")) and abs(dv) == pytest.approx(np.abs(fd.dV_du).max())
        assert fd.to_dict()["norm_dV_da"] == pytest.approx(np.linalg.norm(fd.dV_da), abs=1e-5)
    names = sorted(p.name for p in pictures.written)
    assert names == ["s0_move0_grasp.png", "s0_move0_place.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000
               for p in pictures.written)


def test_utility_gradient_is_the_slope_of_each_lambda(models):
    utility, _ = models
    x = 0.5 * (utility.lo_ + utility.hi_)
    g = utility_gradient(utility, x)
    for j in range(len(x)):
        h = 1e-3 * (utility.hi_[j] - utility.lo_[j])
        e = np.zeros(len(x))
        e[j] = h
        assert g[j] == pytest.approx((utility.utility(x + e) - utility.utility(x - e)) / (2 * h),
                                     abs=1e-6 + 1e-3 * abs(g[j]))


def test_the_fold_of_the_hands():
    f = Fold.from_grasp_place((-0.2, 0.1), (0.2, 0.1))
    assert f.point == pytest.approx((0.0, 0.1)) and f.normal == pytest.approx((-1.0, 0.0))
    assert f.reflect((-0.2, 0.1)) == pytest.approx((0.2, 0.1))
    with pytest.raises(FoldError):
        Fold.from_grasp_place((0.1, 0.1), (0.1, 0.1))
    # two hands laying two corners over the same line make that line
    two = Fold.from_hands([((-0.2, -0.3), (0.2, -0.3)), ((-0.2, 0.3), (0.2, 0.3))])
    assert abs(two.signed_distance((0.0, 0.0))) < 1e-12 and two.normal == pytest.approx((-1, 0))
    # one hand let go where it took hold: its point stays on the line (a corner fold)
    corner = Fold.from_hands([((-0.2, -0.3), (0.2, -0.3)), ((-0.2, 0.3), (-0.2, 0.3))])
    assert abs(corner.signed_distance((-0.2, 0.3))) < 1e-12
    assert corner.signed_distance((-0.2, -0.3)) > 0          # the carried corner moves
    assert Fold.from_hands([((0.0, 0.0), (0.001, 0.0))]) is None
    with pytest.raises(FoldError):
        Fold.from_hands([((0, 0), (1, 0))] * 3)
