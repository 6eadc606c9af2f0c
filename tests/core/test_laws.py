"""The control laws' registry: a law registered by name is the one a run's ServoLaw calls,
checked against its formula; bad laws and bad plugin files are refused with one line."""

import numpy as np
import pytest

from ivs_drake.core import laws
from ivs_drake.core.control import ibvs_law
from ivs_drake.core.interaction import interaction_matrix_pixels
from ivs_drake.core.servo_law import Reference, ServoLaw
from ivs_drake.scenario.choices import CONTROLLERS

K = np.array([[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]])
S_GOAL = np.array([[200.0, 150.0], [440.0, 150.0], [440.0, 330.0], [200.0, 330.0]])
Z_GOAL = np.full(4, 0.5)


class Proportional:
    """T_c = -gain L(s*, Z*)^+ (s - s*), L formed here with numpy's pinv."""

    def __init__(self, params):
        self.params = params
        self.pinv = np.linalg.pinv(interaction_matrix_pixels(params.s_goal, params.Z_goal,
                                                             params.K))

    def twist(self, s, reference, Z=None, X_DC_prior=None):
        return -self.params.lambda_per_s * self.pinv @ (s - self.params.s_goal).ravel()


@pytest.fixture
def registered():
    """Laws registered by a test, forgotten after it."""
    names = []
    yield names
    for name in names:
        if name in laws.law_names():
            laws.unregister_law(name)


def _law(name):
    return ServoLaw(name, K, 2.0, 0.5, S_GOAL, Z_GOAL)


def test_the_builtin_laws_are_the_run_options():
    assert laws.builtin_law_names() == CONTROLLERS == (
        "planned", "ibvs-current", "ibvs-desired", "ibvs-mean", "pbvs")
    assert laws.law_spec("planned").tracks_plan
    assert [laws.law_spec(n).uses_depths for n in CONTROLLERS] == [False, True, True, True, False]
    assert laws.law_spec("pbvs").uses_pose_prior


def test_a_registered_law_is_what_the_servo_step_calls(registered):
    laws.register_law("proportional", Proportional, caption="a proportional law")
    registered.append("proportional")
    assert laws.law_names()[-1] == "proportional"
    s = S_GOAL + [[3.0, -2.0], [1.0, 4.0], [-2.0, 0.5], [0.0, -1.0]]
    T_c, failure = _law("proportional").twist(s, np.ones(4, bool), Reference.hold(S_GOAL))
    assert failure == ""
    # the built-in classic law with L at the desired features computes the same twist
    expected = ibvs_law(s, S_GOAL, Z_GOAL, Z_GOAL, K, 2.0, law="desired")
    np.testing.assert_allclose(T_c, expected, rtol=1e-10, atol=1e-12)
    T_c, _ = _law("proportional").twist(s, np.array([True, False, True, True]),
                                        Reference.hold(S_GOAL))
    assert not T_c.any()  # a mark missing: the safe stop, the law is not asked


def test_a_law_failure_stops_and_a_bad_twist_is_refused(registered):
    class Failing:
        def __init__(self, params):
            pass

        def twist(self, s, reference, Z=None, X_DC_prior=None):
            raise laws.LawFailure("no pose this frame")

    class Short(Failing):
        def twist(self, s, reference, Z=None, X_DC_prior=None):
            return np.zeros(5)

    class Infinite(Failing):
        def twist(self, s, reference, Z=None, X_DC_prior=None):
            return np.array([np.inf, 0, 0, 0, 0, 0])

    for name, factory in (("failing", Failing), ("short", Short), ("infinite", Infinite)):
        laws.register_law(name, factory)
        registered.append(name)
    found, hold = np.ones(4, bool), Reference.hold(S_GOAL)
    T_c, failure = _law("failing").twist(S_GOAL, found, hold)
    assert failure == "no pose this frame" and not T_c.any()
    with pytest.raises(ValueError, match=r"shape \(5,\)"):
        _law("short").twist(S_GOAL, found, hold)
    with pytest.raises(ValueError, match="non-finite"):
        _law("infinite").twist(S_GOAL, found, hold)


def test_bad_registrations_are_refused(registered):
    with pytest.raises(ValueError, match="already registered"):
        laws.register_law("planned", Proportional, replace=True)  # a built-in stays
    with pytest.raises(ValueError, match="lower-case"):
        laws.register_law("Has Spaces", Proportional)
    with pytest.raises(TypeError, match="callable"):
        laws.register_law("not-callable", 3)
    laws.register_law("twice", Proportional)
    registered.append("twice")
    with pytest.raises(ValueError, match="already registered"):
        laws.register_law("twice", Proportional)
    with pytest.raises(ValueError, match="controller must be one of 'planned'.*got 'nowhere'"):
        laws.law_spec("nowhere")
    with pytest.raises(ValueError, match="law must be one of"):
        _law("nowhere")
    with pytest.raises(ValueError, match="built in"):
        laws.unregister_law("pbvs")


def test_plugin_files(tmp_path, registered):
    good = tmp_path / "my_law.py"
    good.write_text("from ivs_drake.core.laws import register_law\n"
                    "class Still:\n"
                    "    def __init__(self, params): pass\n"
                    "    def twist(self, s, reference, Z=None, X_DC_prior=None):\n"
                    "        return [0.0] * 6\n"
                    "register_law('still', Still)\n")
    assert laws.load_plugin(good) == ("still",)
    registered.append("still")
    assert laws.load_plugin(good) == ("still",)  # loaded once
    T_c, failure = _law("still").twist(S_GOAL + 1.0, np.ones(4, bool), Reference.hold(S_GOAL))
    assert failure == "" and T_c.shape == (6,) and not T_c.any()
    broken = tmp_path / "broken.py"
    broken.write_text("from ivs_drake.core.laws import register_law\n"
                      "register_law('half', object)\n"
                      "raise RuntimeError('the file\\nis broken')\n")
    with pytest.raises(ValueError, match=r"broken.py: the plugin failed to load: "
                                         r"RuntimeError: the file is broken$"):
        laws.load_plugin(broken)
    assert "half" not in laws.law_names()  # a file that failed registers nothing
    empty = tmp_path / "empty.py"
    empty.write_text("x = 1\n")
    with pytest.raises(ValueError, match="registers no law"):
        laws.load_plugin(empty)
    with pytest.raises(ValueError, match="no such plugin file"):
        laws.load_plugin(tmp_path / "missing.py")
