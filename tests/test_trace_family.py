"""The bench's trace model as a family: every lab feature a switch, off at its default."""

import numpy as np
import pandas as pd
import pytest

from fakirplane.bench import trace_features as tf
from fakirplane.bench.traces import resolve_trace_options, simulate_run_trace
from fakirplane.errors import InputError

AVALANCHES = pd.DataFrame({"angle_deg": [20.0, 24.0, 24.0, 30.0], "collected_g": [50.0, 5, 2, 80]})


def _trace(options, feature_seed=0, seed=1):
    o = resolve_trace_options(options)
    return simulate_run_trace(
        AVALANCHES, 32.0, o, np.random.default_rng(seed), np.random.default_rng(feature_seed)
    )


def test_features_off_draw_nothing_of_their_own_stream():
    a, truth_a = _trace({}, feature_seed=0)
    b, truth_b = _trace({}, feature_seed=99)
    pd.testing.assert_frame_equal(a, b)
    pd.testing.assert_frame_equal(truth_a, truth_b)


@pytest.mark.parametrize("feature", [f for f in tf.FAMILY_FEATURES])
def test_each_feature_changes_the_trace(feature):
    plain, _ = _trace({})
    options = tf.feature_options({feature: True}, np.random.default_rng(5))
    assert options, feature
    changed, _ = _trace(options)
    same_length = len(changed) == len(plain)
    assert not same_length or not changed.equals(plain), feature


def test_gamma_front_starts_smoothly():
    o = resolve_trace_options({"front_shape": 3.0, "flow_time_s": 3.0})
    time = np.arange(0.0, 10.0, 0.1)
    collected, rate = tf.gamma_outflow(time, np.array([1.0]), np.array([10.0]), o)
    assert rate[time < 1.0].max() == 0.0
    just_after = rate[(time > 1.0) & (time < 1.15)]
    assert just_after.max() < 0.1 * rate.max()  # no abrupt front (an exponential: 80 %)
    assert collected[time <= 4.0 + 1e-9][-1] == pytest.approx(9.5, abs=0.05)  # 95 % in flow_time


def test_family_member_is_seeded_and_varies():
    assert tf.draw_family_member(3) == tf.draw_family_member(3)
    members = [tf.draw_family_member(s)[0] for s in range(20)]
    assert len({tuple(sorted(m.items())) for m in members}) > 10
    for features, options in (tf.draw_family_member(s) for s in range(20)):
        resolve_trace_options(options)  # every member is a valid bench
        assert not (features["tilts_on"] and features["watch"])


def test_feature_ranges_are_checked():
    with pytest.raises(InputError) as error:
        resolve_trace_options({"sampling_jitter_s": 0.06})
    assert "sampling_jitter_s" in str(error.value)
    with pytest.raises(InputError):
        resolve_trace_options({"front_shape": 0.5})


def test_trade_conditions_take_a_family():
    from fakirplane.study.detection import _member_options, trace_conditions

    conditions = trace_conditions(
        {
            "fam": {
                "family": {"features": ["front", "pan"], "seed": 3},
                "detection": {"method": "rates"},
            }
        }
    )
    assert conditions["fam"]["family"] == {"features": ["front", "pan"], "seed": 3}
    a = _member_options({}, conditions["fam"]["family"], seed=11)
    b = _member_options({}, conditions["fam"]["family"], seed=12)
    assert set(a) == {"front_shape", "flow_time_s", "pan_frequency_hz", "pan_damping"}
    assert a == _member_options({}, conditions["fam"]["family"], seed=11) and a != b
    with pytest.raises(InputError) as error:
        trace_conditions({"bad": {"family": {"features": ["wobble"]}}})
    assert "family" in error.value.render()
