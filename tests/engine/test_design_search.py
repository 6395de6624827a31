"""The realiser's local search: scipy's Nelder–Mead as a generator, several searches in lockstep."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize, rosen

from freecad_cone.design.realize import NM_MAXITER, _in_lockstep, _nelder_mead


def _stepped(x):
    """Flat steps and ties: where an unstable sort or a < against a <= would show."""
    return float(np.round(np.sum(np.abs(x - 0.3)), 2))


def _wavy(x):
    return float(np.sum(x ** 2) + np.sin(5 * x[0]))


CASES = [(rosen, [1.3, 0.7, 0.8, 1.9, 1.2]), (_stepped, [0.0, 1.0, 2.0, 0.5]), (_wavy, [2.0, -1.0, 0.0, 0.0])]


def _scipy(f, x0):
    points = []

    def g(x):
        points.append(np.copy(x))
        return f(x)

    r = minimize(g, np.array(x0, float), method="Nelder-Mead",
                 options={"xatol": 1e-4, "fatol": 1e-10, "maxiter": NM_MAXITER})
    return points, r


def test_lockstep_nelder_mead_asks_for_scipys_points_and_ends_where_scipy_does():
    """All three searches at once, each point evaluated in a batch with the others' points: each
    search asks for exactly the points scipy's own Nelder–Mead evaluates, in its order, and ends
    at its x and value (one batch call per step, fewer calls than points)."""
    asked = [[] for _ in CASES]
    calls = []

    def values(ys, lanes):
        calls.append(len(ys))
        for y, lane in zip(ys, lanes):
            asked[lane].append(np.copy(y))
        return [CASES[lane][0](y) for y, lane in zip(ys, lanes)]

    found = _in_lockstep([_nelder_mead(x0, 1e-4, 1e-10, NM_MAXITER) for _, x0 in CASES], values)
    for (f, x0), mine, (x, fx) in zip(CASES, asked, found):
        points, r = _scipy(f, x0)
        assert len(mine) == len(points) > 100
        assert all(np.array_equal(a, b) for a, b in zip(mine, points))
        assert np.array_equal(x, r.x) and fx == r.fun
    assert found[0][1] == pytest.approx(0.0, abs=1e-6)  # Rosenbrock's minimum, at (1, ..., 1)
    assert np.allclose(found[0][0], 1.0, atol=1e-2)
    assert sum(calls) == sum(len(a) for a in asked) and len(calls) < 0.6 * sum(calls)


def test_a_joints_grid_in_one_batch_and_its_starts_in_lockstep_give_the_joints_of_one_by_one(monkeypatch):
    """The 6-block 30° leaning tower's planar realisations, captured from its design and realised
    again, with the grid as one batch and the Nelder–Mead starts in lockstep (the realiser) and
    with every candidate evaluated alone (each batch split up, as before session 14): the same
    joints, with their parameters to the bit, and the realiser's batches hold many candidates."""
    import copy

    from freecad_cone.design import pipeline, realize
    from freecad_cone.design.samples import leaning_tower
    from freecad_cone.motion.samples import prisms_from_polygons

    calls = []
    original = pipeline.realise_planar

    def recording(*args, **kwargs):
        calls.append((copy.deepcopy(args), copy.deepcopy(kwargs)))
        return original(*args, **kwargs)

    monkeypatch.setattr(pipeline, "realise_planar", recording)
    pipeline.design_assembly(shapes=prisms_from_polygons(leaning_tower(6, 30), 10.0), grounded=["base"],
                             alpha_deg=5.0, workers=1, max_iterations=1)
    assert len(calls) == 6
    batched = [realize.realise_planar(*a, **kw) for a, kw in copy.deepcopy(calls)]
    sizes = []

    def alone(self, rows, lanes=None, wrenches=None):
        assert wrenches is None  # iteration 1: no joint's own weight
        sizes.append(len(rows))
        return [float(self(r)) for r in rows]

    monkeypatch.setattr(realize.Objective, "many", alone)
    single = [realize.realise_planar(*a, **kw) for a, kw in copy.deepcopy(calls)]
    assert max(sizes) >= 40  # a grid
    for x, y in zip(batched, single):
        assert (x.kind, x.params, x.feasible, x.evaluations) == (y.kind, y.params, y.feasible, y.evaluations)
        assert x.distance == pytest.approx(y.distance, rel=1e-9, abs=1e-15)
    assert sum(r.evaluations for r in batched) > 2000


def test_a_start_that_stalls_stops_and_one_that_gains_runs_on():
    """``stall`` = (k, abs, rel): on a flat function the search stops after k iterations (each a
    reflection, an inside contraction and a shrink: 1 + 3k requests with the first simplex); on
    Rosenbrock, which gains every few iterations until it converges, it ends where scipy does."""
    flat = _nelder_mead(np.array([1.0, 2.0]), 1e-4, 1e-10, NM_MAXITER, stall=(5, 0.0, 0.0))
    requests = 0
    try:
        pts = next(flat)
        while True:
            requests += 1
            pts = flat.send(np.ones(len(pts)))
    except StopIteration:
        pass
    assert requests == 1 + 3 * 5
    x0 = np.array([-1.2, 1.0])
    ref = minimize(rosen, x0, method="Nelder-Mead", options={"xatol": 1e-4, "fatol": 1e-10, "maxiter": NM_MAXITER})
    (x, f), = _in_lockstep([_nelder_mead(x0, 1e-4, 1e-10, NM_MAXITER, stall=(30, 1e-7, 1e-5))],
                           lambda ys, lanes: [rosen(y) for y in ys])
    assert f == pytest.approx(ref.fun, abs=1e-6) and np.allclose(x, ref.x, atol=1e-3)
