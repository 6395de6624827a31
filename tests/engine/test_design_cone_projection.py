"""Warm-started cone distances (design.cone_projection) against scipy's nnls, one problem at a time."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import nnls

from freecad_cone.design.cone_projection import ConeDistances


@pytest.mark.parametrize("dim, m", [(3, 50), (6, 120)])
def test_warm_started_distances_equal_nnls_on_a_moving_cone(dim, m):
    rng = np.random.default_rng(dim)
    a0 = rng.normal(size=(dim, m))
    a0[0] += 2.0  # a pointed cone: some faces inside, some outside
    faces = rng.normal(size=(40, dim))
    faces /= np.linalg.norm(faces, axis=1, keepdims=True)
    cd = ConeDistances()
    for step in range(60):
        a = a0 + 1e-3 * (step % 5) * rng.normal(size=a0.shape)
        ref = sum(nnls(a, f)[1] ** 2 for f in faces)
        assert cd(a, faces) == pytest.approx(ref, rel=1e-10, abs=1e-14)
    # most right-hand sides were proved optimal from the previous active set, most of the first
    # call's by the batched Lawson–Hanson steps from empty sets (the last few rows go to nnls)
    assert cd.warm_hits > 0.5 * 60 * len(faces) and cd.repaired > 0.5 * len(faces)


@pytest.mark.parametrize("steps", [4, 0])
def test_repaired_active_sets_equal_nnls_on_a_fast_moving_cone(steps, monkeypatch):
    """A cone that moves 10× more per call: many remembered sets are off by a column or two and
    are repaired by the batched Lawson–Hanson steps; all equal nnls. With no steps allowed every
    set that is not proved optimal at once goes to nnls, with the same result."""
    from freecad_cone.design import cone_projection

    monkeypatch.setattr(cone_projection, "STEPS_PER_DIMENSION", steps)
    rng = np.random.default_rng(7)
    a0 = rng.normal(size=(6, 200))
    a0[0] += 2.0
    faces = rng.normal(size=(50, 6))
    faces /= np.linalg.norm(faces, axis=1, keepdims=True)
    cd = ConeDistances()
    for step in range(40):
        a = a0 + 1e-2 * (step % 7) * rng.normal(size=a0.shape)
        each = cd.each(a, faces)
        ref = np.array([nnls(a, f)[1] ** 2 for f in faces])
        assert np.allclose(each, ref, rtol=1e-10, atol=1e-14)
    if steps:
        assert cd.repaired > 50 and cd.warm_hits > 0 and cd.cold_solves < 0.1 * cd.repaired
    else:
        assert cd.repaired == 0 and cd.warm_hits > 0 and cd.cold_solves > 50


def test_inside_and_polar_right_hand_sides():
    a = np.eye(3)  # the positive octant
    cd = ConeDistances()
    faces = np.array([[0.6, 0.8, 0.0], [-1.0, 0.0, 0.0], [1.0, -1.0, 0.0]])
    expect = 0.0 + 1.0 + 1.0  # inside; in the polar cone (|f|²); projection drops the −y part
    for _ in range(3):  # cold, then warm
        assert cd(a, faces) == pytest.approx(expect, abs=1e-15)
    assert cd.warm_hits == 6
    assert cd(a, np.zeros((0, 3))) == 0.0


@pytest.mark.parametrize("dim, m", [(3, 50), (6, 120)])
def test_a_batch_of_moving_cones_in_lanes_equals_nnls_and_keeps_each_lanes_warm_start(dim, m):
    """Three cones moving apart, solved as one batch per step, each in its own lane: every
    distance equals nnls, and each lane's rows are proved optimal from its own previous sets (a
    shared memory would hand each lane the last cone's sets, far from its own)."""
    rng = np.random.default_rng(10 + dim)
    bases = []
    for shift in (2.0, -1.0, 0.5):
        b = rng.normal(size=(dim, m))
        b[0] += shift
        bases.append(b)
    faces = rng.normal(size=(30, dim))
    faces /= np.linalg.norm(faces, axis=1, keepdims=True)
    cd = ConeDistances()
    for step in range(40):
        batch = np.array([b + 1e-3 * (step % 5) * rng.normal(size=b.shape) for b in bases])
        each = cd.each_many(batch, faces, lanes=["x", "y", "z"])
        ref = np.array([[nnls(a, f)[1] ** 2 for f in faces] for a in batch])
        assert each.shape == (3, len(faces))
        assert np.allclose(each, ref, rtol=1e-10, atol=1e-14)
    assert cd.warm_hits > 0.5 * 40 * 3 * len(faces)
