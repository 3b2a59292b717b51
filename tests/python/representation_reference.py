"""An independent implementation of REFERENCE_SPEC §I (numpy + scipy), written from the spec's
text, not from the Rust code. It made tests/fixtures/representation/: a long-format activation
table of synthetic units along random-walk trajectories, and the scores this script gives them
(expected.parquet, the exponential map kernel of §I.2's text), and the spatial maps and scores with
the truncated Gaussian kernel of the script that computed the paper's heatmaps
(expected_gaussian.parquet, expected_gaussian_maps.parquet; see `gaussian_smooth` below).
tests/representation.rs checks `mwm-pipe tool score` against all three.

    python tests/python/representation_reference.py OUT_DIR   # needs numpy, scipy, polars
"""
import sys

import numpy as np
import polars as pl
from scipy.ndimage import gaussian_filter1d

GRID = np.arange(5.0, 300.0, 10.0)  # 30 centres
GX, GY = np.meshgrid(GRID, GRID)  # GX[iy, ix]
CELLS = np.stack([GX.ravel(), GY.ravel()], axis=1)  # cell iy*30+ix
PHI = -np.pi + 2 * np.pi * np.arange(100) / 100


def spatial_map(x, y, z):
    d = np.sqrt((CELLS[:, 0:1] - x[None, :]) ** 2 + (CELLS[:, 1:2] - y[None, :]) ** 2)
    g = np.exp(-d / 20.0)
    a = (g * z[None, :]).sum(axis=1) / g.sum(axis=1)
    return a - a.mean()


def gaussian_smooth(x, y, z, sigma=10.0, threshold=0.1):
    """The heatmap of training-rl-algo `write_and_test/run_checkpoint_analysis.py::gaussian_smooth`
    (read, not copied; its defaults): a 30 x 30 grid from np.linspace(5, 295, 30) laid out as
    np.meshgrid, with the y coordinates of the rows reversed (row r is y = 295 - 10 r); at each
    point the weights exp(-d**2 / (2 sigma**2)) of all samples; only weights above `threshold`
    count; the value is their weighted mean of z, and 0 where no weight is above it. Not
    mean-subtracted: the score subtracts the mean over all 900 points, so an empty point reads
    as activation 0."""
    line = np.linspace(5, 295, 30)
    px, py = np.meshgrid(line, line)
    py = py[::-1]
    points = np.stack([px.ravel(), py.ravel()], axis=1)
    d = np.sqrt((points[:, 0:1] - x[None, :]) ** 2 + (points[:, 1:2] - y[None, :]) ** 2)
    w = np.exp(-(d**2) / (2 * sigma**2))
    w = np.where(w > threshold, w, 0.0)
    total = w.sum(axis=1)
    value = np.divide((w * z[None, :]).sum(axis=1), total, out=np.zeros(len(points)), where=total > 0)
    return value.reshape(30, 30), int((total == 0).sum())


def spatial_score(a):
    a = a - a.mean()
    d = np.sqrt(((CELLS[:, None, :] - CELLS[None, :, :]) ** 2).sum(axis=2))
    k = np.exp(-d / 50.0)
    p = np.where(a > 0, a, 0.0)
    n = np.where(a < 0, -a, 0.0)
    return (p @ k @ p + n @ k @ n) / (a**2).sum() / 100.0


def direction_map(heading, z):
    w = z - z.mean()
    th = (heading + np.pi) % (2 * np.pi) - np.pi
    order = np.argsort(th, kind="stable")
    ts, ws = th[order], w[order]
    n = len(ws)
    smooth = gaussian_filter1d(np.concatenate([ws, ws, ws]), 3, mode="reflect")[n : 2 * n]
    return np.interp(PHI, ts, smooth)


def resultant(w):
    s = w.sum()
    if s == 0:
        return 0.0
    return np.hypot((w * np.cos(PHI)).sum(), (w * np.sin(PHI)).sum()) / s


def direction_score(m):
    return (resultant(np.maximum(m, 0)) + resultant(-np.minimum(m, 0))) / 2


def mvl(m):
    return resultant(m - m.min())


def skaggs(x, y, z):
    lam = z - z.min()
    bx = np.clip(np.floor(x / 10), 0, 29).astype(int)
    by = np.clip(np.floor(y / 10), 0, 29).astype(int)
    b = by * 30 + bx
    count = np.bincount(b, minlength=900).astype(float)
    total = np.bincount(b, weights=lam, minlength=900)
    mean = lam.mean()
    if mean <= 0:
        return 0.0
    ok = (count > 0) & (total > 0)
    rate = total[ok] / count[ok] / mean
    return float((count[ok] / len(z) * rate * np.log2(rate)).sum())


def walk(rng, episodes, steps):
    rows = []
    for e in range(episodes):
        x, y, h = rng.uniform(20, 280), rng.uniform(20, 280), rng.uniform(-np.pi, np.pi)
        for t in range(steps):
            rows.append((e, t, x, y, h))
            a = rng.integers(0, 4)
            if a == 0:
                h -= 0.2
            elif a == 1:
                h += 0.2
            elif a == 2:
                x = float(np.clip(x + 10 * np.cos(h), 4, 296))
                y = float(np.clip(y + 10 * np.sin(h), 4, 296))
    return rows


def main(out):
    rng = np.random.default_rng(7)
    rows = walk(rng, 40, 60)
    ep = np.array([r[0] for r in rows])
    t = np.array([r[1] for r in rows])
    x = np.array([r[2] for r in rows])
    y = np.array([r[3] for r in rows])
    h = np.array([r[4] for r in rows])
    units = {
        0: np.tanh(2 * np.exp(-((x - 90) ** 2 + (y - 210) ** 2) / (2 * 45.0**2)) - 0.5),
        1: np.tanh(np.cos(h - 2.0)),
        2: rng.uniform(-1, 1, len(x)),
        3: np.full(len(x), 0.25),
        4: np.tanh(0.01 * (x - 150) + 0.5 * np.sin(h)),
    }
    act = []
    for u, z in units.items():
        act.append(
            pl.DataFrame(
                {"episode": ep, "t": t, "x": x, "y": y, "heading": h, "unit": u, "activation": z}
            )
        )
    table = pl.concat(act).with_columns(pl.col("unit").cast(pl.Int64))
    # Rows shuffled: the tool must not depend on their order.
    table = table.sample(fraction=1.0, shuffle=True, seed=3)
    table.write_parquet(f"{out}/activations.parquet")
    scores = []
    for u, z in units.items():
        if np.all(z == z[0]):
            scores.append((u, 0.0, 0.0, 0.0, 0.0))
            continue
        m = direction_map(h, z)
        scores.append(
            (u, spatial_score(spatial_map(x, y, z)), direction_score(m), skaggs(x, y, z), mvl(m))
        )
    schema = ["unit", "spatial_score", "direction_score", "spatial_info", "mvl"]
    pl.DataFrame(scores, schema=schema, orient="row").write_parquet(f"{out}/expected.parquet")
    print(pl.read_parquet(f"{out}/expected.parquet"))
    # The truncated Gaussian kernel: the heatmap in the script's layout is scored as the script's
    # score function does (it pairs the flattened map with an unreversed meshgrid, so rows sit at
    # mirrored y; the score only sees grid distances, which the mirror keeps). The maps are written
    # in the tool's layout (cell iy*30+ix at y = 5 + 10 iy, rows flipped back), mean-subtracted.
    gaussian, maps = [], []
    for (u, z), row in zip(units.items(), scores):
        heat, empty = gaussian_smooth(x, y, z)
        if np.all(z == z[0]):
            gaussian.append(row)
            flat = np.zeros(900)
        else:
            gaussian.append((u, spatial_score(heat.ravel()), *row[2:]))
            flat = heat[::-1].ravel() - heat.mean()
        maps.append(pl.DataFrame({"unit": u, "cell": np.arange(900), "value": flat}))
    print(f"gaussian_truncated: {empty} of 900 grid points have no sample within reach")
    pl.DataFrame(gaussian, schema=schema, orient="row").write_parquet(
        f"{out}/expected_gaussian.parquet"
    )
    pl.concat(maps).with_columns(pl.col("unit").cast(pl.Int64), pl.col("cell").cast(pl.Int64)).write_parquet(
        f"{out}/expected_gaussian_maps.parquet"
    )
    print(pl.read_parquet(f"{out}/expected_gaussian.parquet"))


if __name__ == "__main__":
    main(sys.argv[1])
