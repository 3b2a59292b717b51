"""scripts/tp_loss_bounds.py against hand-computed cases: the TP target rebuilt from finished episodes
(REFERENCE_SPEC §B.2 notes, the same cases as tests/environment.rs
`batched_env_terminal_prediction_and_auto_reset`) and the two reference predictors' losses when every
episode has the same length.

Usage: python tests/python/tp_loss_bounds_check.py
"""
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "scripts"))
import tp_loss_bounds as b  # noqa: E402

passed, failed = 0, 0


def check(name, fn):
    global passed, failed
    try:
        fn()
        passed += 1
        print(f"ok   {name}")
    except Exception as e:  # noqa: BLE001 - report every failure, keep going
        failed += 1
        print(f"FAIL {name}: {e!r}")


def two_timeouts():
    # Two envs, both time out at vector step 202, then one more step of the next episodes.
    ends, lengths = np.array([202, 202]), np.array([202, 202])
    lbar = b.mean_lengths(ends, lengths, 203)
    assert lbar[1] == 200.0 and lbar[202] == 200.0, "the deque starts as [200]; lengths enter after"
    assert lbar[203] == 604.0 / 3.0, lbar[203]
    step, count, target = b.samples(ends, lengths, lbar)
    first = target[:202]
    assert np.array_equal(first[:201], np.arange(1, 202) / 200.0)
    assert first[201] == 0.0, "0 on the terminal step"
    assert np.array_equal(count[:202], np.arange(202)), "elapsed count before the action"
    assert np.array_equal(step[:202], np.arange(1, 203))


def deque_keeps_200():
    # 300 one-step episodes, one per step: after 200 of them the initial 200 has left the deque.
    ends, lengths = np.arange(1, 301), np.ones(300, dtype=np.int64)
    lbar = b.mean_lengths(ends, lengths, 300)
    assert lbar[2] == (200.0 + 1.0) / 2.0
    assert lbar[200] == (200.0 + 199.0) / 200.0
    assert lbar[201] == 1.0 and lbar[300] == 1.0


def equal_lengths():
    # Every episode L steps and L̄ = L: the targets of an episode are 1/L … (L−1)/L and 0.
    length = 50
    y = np.append(np.arange(1, length) / length, 0.0)
    constant = 40 * 0.5 * np.var(y)
    count = 0.0  # the last count always ends the episode: h = 1 there, 0 before
    no_end = 40 * 0.5 * 1.0 / length  # pays (L / L)² once per episode
    lbar = np.full(1000, float(length))
    ends = np.arange(length, 1000, length)
    lengths = np.full(ends.size, length)
    step, c, target = b.samples(ends, lengths, lbar)
    update = (step - 1) // length  # one episode per "update": its best constant is the window's
    got = b.window_bounds(target, c, update, (c + 1) / lbar[step])
    want = (constant, constant, count, no_end)
    assert np.allclose(got, want, rtol=0, atol=1e-12), (got, want)
    # Uniform on (0, 1) in the limit: 40 · ½ · 1/12.
    assert abs(constant - 40 * 0.5 / 12) < 0.05, constant


check("the target of two time-outs, with the deque's mean before and after", two_timeouts)
check("the deque holds the last 200 lengths", deque_keeps_200)
check("constant and step-count predictors of equal-length episodes", equal_lengths)
print(f"{passed} passed, {failed} failed")
sys.exit(1 if failed else 0)
