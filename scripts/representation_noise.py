"""The noise baseline of the representation scores (docs/representation.md) under each spatial
kernel: iid uniform noise units on [-1, 1] on a uniform lattice of poses (15 x 15 points 20 apart,
12 headings each, as the Rust unit tests' lattice), scored with the independent numpy reference
(tests/python/representation_reference.py).

    python scripts/representation_noise.py [--units 16]   # needs numpy, scipy, polars
"""
import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "python"))
import representation_reference as ref  # noqa: E402


def weights(x, y, kernel):
    """Kernel weights (900 grid points x N steps) in the tool's layout (cell iy*30+ix), as the
    reference computes them per unit: `ref.spatial_map` (exponential) and `ref.gaussian_smooth`
    (truncated Gaussian, rows flipped back)."""
    d = np.sqrt((ref.CELLS[:, 0:1] - x[None, :]) ** 2 + (ref.CELLS[:, 1:2] - y[None, :]) ** 2)
    if kernel == "exponential":
        return np.exp(-d / 20.0)
    g = np.exp(-(d**2) / (2 * 10.0**2))
    return np.where(g > 0.1, g, 0.0)


def spatial_maps(x, y, z, kernel):
    """Mean-subtracted maps of every column of z (N x units); 0 before subtraction where no weight."""
    w = weights(x, y, kernel)
    total = w.sum(axis=1, keepdims=True)
    a = np.divide(w @ z, total, out=np.zeros((900, z.shape[1])), where=total > 0)
    return a - a.mean(axis=0)


def agent_scores(sets, z, kernel, combine):
    """Per unit (spatial, direction) score; `sets` = [(x, y, heading)], `z[k]` the N_k x units
    activations of set k."""
    if combine == "pooled":
        sets = [tuple(np.concatenate([s[i] for s in sets]) for i in range(3))]
        z = [np.concatenate(z)]
    smaps = np.mean([spatial_maps(s[0], s[1], zk, kernel) for s, zk in zip(sets, z)], axis=0)
    out = []
    for u in range(z[0].shape[1]):
        allz = np.concatenate([zk[:, u] for zk in z])
        if np.all(allz == allz[0]):
            out.append((0.0, 0.0))
            continue
        dmap = np.mean([ref.direction_map(s[2], zk[:, u]) for s, zk in zip(sets, z)], axis=0)
        out.append((ref.spatial_score(smaps[:, u]), ref.direction_score(dmap)))
    return np.array(out)


KERNELS = ["exponential", "gaussian_truncated"]


def lattice_baseline(seeds):
    """iid uniform noise units on a uniform lattice (15 x 15 points 20 apart, 12 headings each, as
    the Rust unit tests' lattice): per kernel, the spatial scores and the direction scores."""
    ix, iy, k = np.meshgrid(np.arange(15), np.arange(15), np.arange(12), indexing="ij")
    x, y = (10.0 + 20.0 * ix.ravel()), (10.0 + 20.0 * iy.ravel())
    h = -np.pi + 2 * np.pi * (k.ravel() + 0.5) / 12
    rng = np.random.default_rng(0)
    z = rng.uniform(-1, 1, (len(x), seeds))
    for kernel in KERNELS:
        v = agent_scores([(x, y, h)], [z], kernel, "average")
        print(
            f"lattice, {kernel}: {seeds} noise units, spatial {v[:, 0].min():.3f}–{v[:, 0].max():.3f} "
            f"(mean {v[:, 0].mean():.3f}), direction {v[:, 1].min():.3f}–{v[:, 1].max():.3f}"
        )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--units", type=int, default=16, help="noise units on the lattice")
    lattice_baseline(ap.parse_args().units)


if __name__ == "__main__":
    main()
