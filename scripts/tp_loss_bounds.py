"""What Terminal Prediction's logged aux loss would be for two reference predictors, rebuilt from a
train instance's `episodes` table (REFERENCE_SPEC §B.2 notes, §B.4, §K.3).

The TP target of the sample at step j (1-based) of an episode of length L is j / L̄ for j < L and
0 for j = L (the env has already reset), with L̄ the mean of the deque of recent finished lengths
(at most 200, initialised with 200) taken before this step's finished episodes are appended. The
`episodes` table lists every finished episode (global env step at its end, length) in the order the
batched env pushed them, so L̄ at every vector step and the target of every sample of every finished
episode can be rebuilt exactly. Samples of the episodes still running when training stopped are
missing (at most 202 vector steps at the end); those windows are reported with their sample count.

Per window of `--window` updates (samples of `window × batch`), in the logged units (40 × ½·MSE,
the sum over 4 epochs × 10 minibatches):
  * const_window: the best constant predictor of the window (40 · ½ · variance of its targets);
  * const_update: the best constant of each update (40 · ½ · variance of its batch of targets),
    averaged over the window: a bias that follows every change of L̄ and of the length distribution
    (too generous early in training, while the envs' episodes are still in step with each other);
  * count: the best predictor that knows the elapsed step count j − 1 exactly and L̄, and nothing
    else: E[target | j, L̄] = (j / L̄)·(1 − h_j), with h_j the window's share of the samples at count
    j − 1 that are terminal (it cannot know which step ends the episode);
  * count_no_end: predicts j / L̄ (exact but for the terminal step, where it pays (j / L̄)²);
  * logged: the mean of the curve table's aux_loss over the window's updates (TP runs only; the
    bounds need only the episode lengths, so they are printed for any run).

Usage: python scripts/tp_loss_bounds.py STORE/train/KEY [--window 100] [--envs 100]
"""
import argparse
import collections
import json
import pathlib
import sys

import numpy as np
import pyarrow.parquet as pq

DEQUE_LEN = 200
DEQUE_INITIAL = 200.0


def mean_lengths(step_of_end, lengths, vector_steps):
    """L̄ used at each vector step 1..vector_steps (index 0 unused)."""
    ends = collections.defaultdict(list)
    for s, length in zip(step_of_end, lengths):
        ends[s].append(length)
    deque = collections.deque([DEQUE_INITIAL], maxlen=DEQUE_LEN)
    out = np.zeros(vector_steps + 1)
    for s in range(1, vector_steps + 1):
        out[s] = sum(deque) / len(deque)
        deque.extend(ends.get(s, []))
    return out


def samples(step_of_end, lengths, lbar):
    """(vector step, elapsed count before the action, target) of every sample of every episode."""
    total = int(np.sum(lengths))
    step = np.empty(total, dtype=np.int64)
    count = np.empty(total, dtype=np.int64)
    target = np.empty(total)
    at = 0
    for s_end, length in zip(step_of_end, lengths):
        j = np.arange(1, length + 1)
        s = s_end - length + j
        step[at : at + length] = s
        count[at : at + length] = j - 1
        t = j / lbar[s]
        t[-1] = 0.0
        target[at : at + length] = t
        at += length
    return step, count, target


def logged_units(squared_error_mean):
    return 40.0 * 0.5 * squared_error_mean


def window_bounds(target, count, update, exact):
    """(const_window, const_update, count, count_no_end) of one window's samples, in logged units;
    `exact` is each sample's j / L̄."""
    per_update = [np.var(target[update == k]) for k in np.unique(update)]
    ends = np.bincount(count, weights=(target == 0.0))
    ns = np.bincount(count)
    hazard = np.divide(ends, ns, out=np.zeros_like(ends), where=ns > 0)
    return (
        logged_units(np.var(target)),
        logged_units(np.mean(per_update)),
        logged_units(np.mean((target - exact * (1.0 - hazard[count])) ** 2)),
        logged_units(np.mean((target - exact) ** 2)),
    )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("entry", type=pathlib.Path)
    ap.add_argument("--window", type=int, default=100)
    ap.add_argument("--envs", type=int, default=100)
    args = ap.parse_args()
    meta = json.loads((args.entry / "meta.json").read_text())
    params = meta["params"]
    is_tp = "terminal_prediction" in params["aux"].split("+")
    envs, t = params["envs"], params["num_steps"]
    if envs != args.envs:
        sys.exit(f"{args.entry}: {envs} envs, expected {args.envs}")
    ep = pq.read_table(args.entry / "episodes.parquet").to_pandas()
    curve = pq.read_table(args.entry / "curve.parquet").to_pandas()
    if (ep["env_step"] % envs).any():
        sys.exit(f"{args.entry}/episodes.parquet: env_step not a multiple of {envs}")
    step_of_end = (ep["env_step"] // envs).to_numpy().astype(np.int64)
    lengths = ep["length"].to_numpy().astype(np.int64)
    updates = len(curve)
    vector_steps = updates * t
    lbar = mean_lengths(step_of_end, lengths, vector_steps)
    step, count, target = samples(step_of_end, lengths, lbar)
    update = (step - 1) // t
    print(f"# {meta['instance']} key {meta['key']}  aux {params['aux']}  seed {params['seed']}  "
          f"batch {envs * t}  updates {updates}")
    print("first_update last_update samples complete mean_len  lbar  const_window  const_update  count  count_no_end  logged")
    for lo in range(0, updates, args.window):
        hi = min(lo + args.window, updates)
        sel = (update >= lo) & (update < hi)
        y, c = target[sel], count[sel]
        n = y.size
        if n == 0:
            continue
        exact = (c + 1) / lbar[step[sel]]
        const_window, const_update, count_best, no_end = window_bounds(y, c, update[sel], exact)
        logged = curve["aux_loss"].iloc[lo:hi].mean() if is_tp else float("nan")
        expected = (hi - lo) * envs * t
        in_window = (step_of_end > lo * t) & (step_of_end <= hi * t)
        mean_len = lengths[in_window].mean() if in_window.any() else float("nan")
        lbar_w = lbar[lo * t + 1 : hi * t + 1].mean()
        print(f"{lo:12d} {hi - 1:11d} {n:7d} {n / expected:8.3f} {mean_len:8.1f} {lbar_w:5.1f} "
              f"{const_window:13.3f} {const_update:13.3f} {count_best:6.3f} {no_end:13.3f} {logged:7.3f}")


if __name__ == "__main__":
    main()
