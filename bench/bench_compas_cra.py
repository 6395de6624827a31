"""Our static analysis against compas_cra 0.8.0's RBE (rigid block equilibrium, Kao et al. 2022).

    $(tools/provision-engine.sh) bench/bench_compas_cra.py [--quick]      (from the repo root)

compas_cra lives in its own venv (tools/provision-cra.sh; FREECAD_CONE_CRA_PYTHON overrides its
python): its Linux wheel links IPOPT and MUMPS into ``compas_cra._native``, so RBE needs neither
pyomo nor an ipopt executable. This script runs with the engine python and starts itself in the
cra venv as a worker (``--worker``, JSON lines on stdin/stdout) for everything compas; without
that venv it prints how to make one and exits 0 (so ``make bench`` still runs).

Cases, each solved by both engines in this run:

- compas_cra's shipped samples (``compas_cra/data/samples``, supports and interface parameters
  as in its docs/examples): their blocks and interfaces are converted to our Structure (bodies
  with the blocks' volume and centroid, one planar contact per interface polygon, normal = the
  interface frame's z axis, from edge u into edge v). Detected interfaces are cached under
  ~/.cache/freecad-cone/cra-samples (compas's detection takes up to a minute per sample).
- our test assemblies (box on slab, leaning stack, 36-block arch, an 80-block and the
  500-block wall from freecad_cone.motion.samples): 2D polygons as prisms; the worker builds a CRA_Assembly of
  prism meshes with our contacts as its interfaces (frame z = our normal, x/y = our tangent
  axes), and also runs compas's own interface detection as a cross-check of the contact count.

Verdicts: ours is StaticSystem.motion (exact LP, else the osqp energy); RBE minimises
Σ fn⁺² + 10⁶ Σ fn⁻² + Σ ft² with tension fn⁻ allowed, so a stable assembly still ends with a
tension of the solver's order (~1e-5 of the weight): RBE says "in equilibrium" when the total
tension is at most TENSION_TOL of the free blocks' weight, and "not" when it is more or when
IPOPT finds no solution at all (no force balance even with tension, e.g. frictionless sliding).
Friction: both engines linearise the Coulomb cone with 8 planes/generators, exact along the
contact's x/y axes; ours is the inscribed octagon, RBE's the circumscribed one (up to 8 % more
friction in the diagonal directions). Tilt: bisection to TILT_TOL_DEG about the axis in both
senses, the smaller angle; for RBE the assembly is rotated (CRA_Assembly.rotate_assembly).
Times: ours = building StaticSystem + motion(); theirs = rbe_solve (its matrices + IPOPT).
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import json
import math
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
CACHE = os.environ.get("FREECAD_CONE_CACHE", os.path.expanduser("~/.cache/freecad-cone"))
TENSION_TOL = 1e-3
TILT_TOL_DEG = 0.01
TILT_MAX_DEG = 60.0
CRA_SIZE = 10.0  # model diagonal of our assemblies in compas_cra (see cra_blocks_from_polygons)

#: compas_cra samples: file, supports (None: as stored), interface detection (None: stored), μ
SAMPLES = [
    ("cubes", [0], {"nmax": 10, "amin": 1e-2, "tmax": 1e-2}, 0.84),
    ("type-a", [0], {"nmax": 10, "amin": 1e-2, "tmax": 1e-2}, 0.84),
    ("type-b", [0], {"nmax": 10, "amin": 1e-2, "tmax": 1e-2}, 0.84),
    ("type-c", [0], {"nmax": 10, "amin": 1e-2, "tmax": 1e-2}, 0.84),
    ("type-d", [0], {"nmax": 10, "amin": 1e-2, "tmax": 1e-2}, 0.84),
    ("H", [0, 1], {"nmax": 10, "amin": 1e-2, "tmax": 1e-2}, 0.84),
    ("A", [0, 1], {"nmax": 10, "amin": 1e-2, "tmax": 1e-2}, 0.84),
    ("curve-3-blocks", [0], None, 0.84),
    ("cube-curve-short", [0], None, 0.84),
    ("cube-curve-tall", [0], None, 0.84),
    ("concave-short", [0], None, 0.84),
    ("concave-long", [0], None, 0.84),
    ("shelf", [0], {"amin": 1e-6, "tmax": 1e-4}, 0.9),
    ("shelf-stable", [0], {"amin": 1e-6, "tmax": 1e-4}, 0.9),
    ("shelf-s1", [0], {"amin": 1e-6, "tmax": 1e-4}, 0.9),
    ("shelf-s2", [0], {"amin": 1e-6, "tmax": 1e-4}, 0.9),
    ("shelf-s3", [0], {"amin": 1e-6, "tmax": 1e-4}, 0.9),
    ("bridge", [0, 1], {"amin": 1e-6, "tmax": 1e-4}, 0.9),
    ("snake", [0], {"amin": 1e-4, "tmax": 1e-2}, 0.7),
    ("armadillo_cra", None, None, 0.84),
]
QUICK_SKIP = {"snake", "armadillo_cra", "bridge", "shelf-s1", "shelf-s2", "shelf-s3"}


# ==============================================================================================
# worker: runs in the cra venv, imports compas only


def _quiet():
    """compas_cra prints its matrix shapes and every block's density on stdout: keep them off the protocol."""
    return contextlib.redirect_stdout(io.StringIO())


class Worker:
    def __init__(self):
        self.assemblies = {}

    def op_version(self, req):
        import compas_cra
        from compas_cra._native import IPOPT_VERSION

        return {"compas_cra": compas_cra.__version__, "ipopt": IPOPT_VERSION}

    @staticmethod
    def _export(a):
        blocks = []
        for node in a.graph.nodes():
            b = a.node_block(node)
            xyz = [b.vertex_coordinates(v) for v in b.vertices()]
            blocks.append({"key": node, "volume": b.volume(), "center": list(b.center()),
                           "support": bool(a.graph.node_attribute(node, "is_support")),
                           "lo": [min(p[i] for p in xyz) for i in range(3)],
                           "hi": [max(p[i] for p in xyz) for i in range(3)]})
        interfaces = []
        for u, v in a.graph.edges():
            for itf in a.graph.edge_attribute((u, v), "interfaces"):
                f = itf.frame
                interfaces.append({"u": u, "v": v, "points": [list(map(float, p)) for p in itf.points],
                                   "z": list(f.zaxis), "size": float(itf.size or 0.0)})
        return {"blocks": blocks, "interfaces": interfaces}

    def op_sample(self, req):
        import compas
        import compas_cra
        from compas_cra.algorithms import assembly_interfaces_numpy
        from compas_cra.datastructures import CRA_Assembly

        path = os.path.join(compas_cra.SAMPLE, req["name"] + ".json")
        key = hashlib.sha256(open(path, "rb").read() + json.dumps([req["supports"], req["iface"]]).encode()
                             ).hexdigest()[:16]
        cached = os.path.join(req["cache"], f"{req['name']}-{key}.json")
        detect_ms, from_cache = 0.0, os.path.exists(cached)
        if from_cache:
            a = compas.json_load(cached)
        else:
            a = compas.json_load(path).copy(cls=CRA_Assembly)
            if req["supports"] is not None:
                a.set_boundary_conditions(req["supports"])
            if req["iface"] is not None and a.graph.number_of_edges() == 0:
                t0 = time.perf_counter()
                with _quiet():
                    assembly_interfaces_numpy(a, **req["iface"])
                detect_ms = (time.perf_counter() - t0) * 1000
            os.makedirs(req["cache"], exist_ok=True)
            compas.json_dump(a, cached + ".part")
            os.replace(cached + ".part", cached)
        self.assemblies[req["id"]] = a
        return {**self._export(a), "detect_ms": detect_ms, "cached": from_cache}

    def op_build(self, req):
        from compas.geometry import Frame
        from compas_assembly.datastructures import Block
        from compas_cra.datastructures import CRA_Assembly

        a = CRA_Assembly()
        for k, b in enumerate(req["blocks"]):
            a.add_block(Block.from_vertices_and_faces(b["vertices"], b["faces"]), node=k)
        a.set_boundary_conditions([k for k, b in enumerate(req["blocks"]) if b["support"]])
        for itf in req["interfaces"]:
            pts = itf["points"]
            centre = [sum(p[i] for p in pts) / len(pts) for i in range(3)]
            a.add_to_interfaces(itf["u"], itf["v"], itf["size"], pts, Frame(centre, itf["x"], itf["y"]))
        vols = [a.node_block(k).volume() for k in range(len(req["blocks"]))]
        self.assemblies[req["id"]] = a
        return {"min_volume": min(vols), "interfaces": sum(len(a.graph.edge_attribute(e, "interfaces"))
                                                           for e in a.graph.edges())}

    def op_detect(self, req):
        """compas's own interface detection on the blocks of an assembly (a cross-check of our contacts)."""
        from compas_cra.algorithms import assembly_interfaces_numpy
        from compas_cra.datastructures import CRA_Assembly

        src = self.assemblies[req["id"]]
        a = CRA_Assembly()
        for node in src.graph.nodes():
            a.add_block(src.node_block(node).copy(), node=node)
        t0 = time.perf_counter()
        with _quiet():
            assembly_interfaces_numpy(a, **req["iface"])
        return {"interfaces": sum(len(a.graph.edge_attribute(e, "interfaces")) for e in a.graph.edges()),
                "ms": (time.perf_counter() - t0) * 1000}

    def _rbe(self, a, mu, cpu_s=None):
        """compas_cra's rbe_solve (= rbe_solve_native: rbe_problem, the in-process IPOPT, the forces
        written back), with IPOPT's max_cpu_time as the one added option when ``cpu_s`` is given."""
        from compas_cra.equilibrium.cra_native import _check, _result_to_assembly
        from compas_cra.equilibrium.cra_nlp import rbe_problem
        from compas_cra.nlp import solve_nlp

        free = [n for n in a.graph.nodes() if not a.graph.node_attribute(n, "is_support")]
        weight = sum(a.node_block(n).volume() for n in free)
        t0 = time.perf_counter()
        try:
            with _quiet():
                problem, layout = rbe_problem(a, mu=mu, density=1.0)
                result = solve_nlp(problem, backend="native", options={"max_cpu_time": cpu_s} if cpu_s else None)
                _check(result)
                _result_to_assembly(result.x, layout, a, shift=4)
            status = "solved"
        except ValueError as e:  # compas_cra raises ValueError("solve failed: …") when IPOPT fails
            status = str(e)
        ms = (time.perf_counter() - t0) * 1000
        if status != "solved":
            timed_out = "CpuTime" in status or "Maximum_CpuTime" in status
            return {"equilibrium": None if timed_out else False, "status": status, "ms": ms, "tension": None}
        forces = [f for e in a.graph.edges() for itf in a.graph.edge_attribute(e, "interfaces") for f in itf.forces]
        tension = sum(f["c_nn"] for f in forces) / weight
        return {"equilibrium": tension <= TENSION_TOL, "status": status, "ms": ms, "tension": tension,
                "compression": sum(f["c_np"] for f in forces) / weight}

    def _tilted(self, key, axis, deg):
        from compas_cra.datastructures import CRA_Assembly

        a = self.assemblies[key].copy(cls=CRA_Assembly)
        if deg:
            a.rotate_assembly([0, 0, 0], axis, deg)
        return a

    def op_rbe(self, req):
        tilt = req.get("tilt")
        a = self._tilted(req["id"], *tilt) if tilt else self.assemblies[req["id"]]
        return self._rbe(a, req["mu"], req.get("cpu_s"))

    def op_tilt(self, req):
        """Largest rotation of the assembly about ``axis`` (both senses) still in equilibrium, by bisection."""
        t0 = time.perf_counter()
        solves, angles = 0, []
        for sign in (1.0, -1.0):
            axis = [sign * x for x in req["axis"]]

            def ok(deg, axis=axis):
                nonlocal solves
                solves += 1
                return bool(self._rbe(self._tilted(req["id"], axis, deg), req["mu"])["equilibrium"])

            if not ok(0.0):
                angles.append(0.0)
                continue
            lo, hi = 0.0, 1.0
            while hi < req["max_deg"] and ok(hi):
                lo, hi = hi, min(2 * hi, req["max_deg"])
            if hi >= req["max_deg"] and ok(hi):
                angles.append(hi)
                continue
            while hi - lo > req["tol_deg"]:
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if ok(mid) else (lo, mid)
            angles.append(lo)
        return {"angle_deg": min(angles), "per_sense": angles, "solves": solves,
                "ms": (time.perf_counter() - t0) * 1000}


def worker_main() -> int:
    # the protocol keeps its own copy of stdout; fd 1 goes to /dev/null for anything compiled code prints
    proto = os.fdopen(os.dup(1), "w", buffering=1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    w = Worker()
    for line in sys.stdin:
        req = json.loads(line)
        try:
            out = {"ok": True, **getattr(w, "op_" + req["op"])(req)}
        except Exception as e:  # reported to the driver, which prints it in the table
            out = {"ok": False, "error": f"{type(e).__name__}: {e}"}
        proto.write(json.dumps(out) + "\n")
    return 0


# ==============================================================================================
# driver: engine venv


def cra_python() -> str | None:
    cand = os.environ.get("FREECAD_CONE_CRA_PYTHON") or os.path.join(
        os.environ.get("FREECAD_CONE_CRA_VENV", os.path.join(CACHE, "venv-cra")), "bin", "python")
    return cand if os.path.exists(cand) else None


class Client:
    def __init__(self, python: str):
        self.proc = subprocess.Popen([python, os.path.abspath(__file__), "--worker"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True, cwd=REPO)

    def __call__(self, op: str, **req) -> dict:
        self.proc.stdin.write(json.dumps({"op": op, **req}) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"compas_cra worker exited (code {self.proc.wait()})")
        return json.loads(line)

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


def structure_from_cra(data: dict):
    """Our Structure from exported compas blocks and interfaces."""
    import numpy as np

    from freecad_cone.motion import Body, Contact, Structure

    bodies = [Body(str(b["key"]), b["volume"], np.array(b["center"]), grounded=b["support"]) for b in data["blocks"]]
    lo = np.min([b["lo"] for b in data["blocks"]], axis=0)
    hi = np.max([b["hi"] for b in data["blocks"]], axis=0)
    contacts = []
    for itf in data["interfaces"]:
        pts = np.array(itf["points"], float)
        z = np.array(itf["z"], float)
        z /= np.linalg.norm(z)
        contacts.append(Contact(str(itf["u"]), str(itf["v"]), pts, np.tile(z, (len(pts), 1)), itf["size"],
                                pts.mean(axis=0)))
    return Structure(bodies, contacts, length_scale=float(np.linalg.norm(hi - lo)))


def cra_blocks_from_polygons(polygons: dict, structure, depth: float) -> dict:
    """Prism meshes (polygon in xz, y from 0 to depth) and our contacts as compas interfaces.

    Scaled to a model diagonal of CRA_SIZE: IPOPT's infeasibility detection misfires on the
    weights of blocks in millimetres (10⁶–10⁷ with density 1), e.g. on the tilted arch; the
    verdicts and tilt angles of rigid blocks of one density do not depend on the scale.
    """
    import numpy as np

    from freecad_cone.motion.contacts import _ccw
    from freecad_cone.motion.shapes import plane_basis

    index = {name: k for k, name in enumerate(polygons)}
    grounded = set(structure.grounded)
    f = CRA_SIZE / structure.length_scale
    blocks = []
    for name, poly in polygons.items():
        p = _ccw(poly) * f
        k = len(p)
        verts = [[float(x), 0.0, float(z)] for x, z in p] + [[float(x), depth * f, float(z)] for x, z in p]
        # outward faces: the y = 0 face in the polygon's counter-clockwise (x, z) order faces -y
        faces = [list(range(k)), list(range(2 * k - 1, k - 1, -1))]
        faces += [[i, k + i, k + (i + 1) % k, (i + 1) % k] for i in range(k)]
        blocks.append({"vertices": verts, "faces": faces, "support": name in grounded})
    interfaces = []
    for c in structure.contacts:
        t1, t2 = plane_basis(c.normal)
        interfaces.append({"u": index[c.part_a], "v": index[c.part_b], "points": (np.asarray(c.points) * f).tolist(),
                           "x": list(map(float, t1)), "y": list(map(float, t2)), "size": c.area * f * f})
    return {"blocks": blocks, "interfaces": interfaces}


def ours(structure, mu, gravity=(0.0, 0.0, -1.0)):
    from freecad_cone.motion import StaticSystem

    t0 = time.perf_counter()
    s = StaticSystem(structure, friction=mu or None)
    m = s.motion(s.gravity_vector(gravity))
    return {"equilibrium": m.equilibrium, "relative_energy": m.relative_energy, "energy": m.energy,
            "ms": (time.perf_counter() - t0) * 1000}


def ours_tilt(structure, mu, axis):
    from freecad_cone.motion import StaticSystem
    from freecad_cone.motion.tilt import tilt_analysis

    t0 = time.perf_counter()
    r = tilt_analysis(StaticSystem(structure, friction=mu or None), axis=axis, tol_deg=TILT_TOL_DEG,
                      max_deg=TILT_MAX_DEG)
    return {"angle_deg": r.angle_deg, "ms": (time.perf_counter() - t0) * 1000}


ROWS = []


def row(case, blocks, contacts, mine, theirs, note=""):
    if theirs.get("ok", True) is False:
        verdict_t, agree, t_ms = "-" if "not run" in theirs["error"] else "error", "-", float("nan")
        note = (note + " " if note else "") + theirs["error"][:60]
    elif theirs["equilibrium"] is None:  # IPOPT's CPU-time limit
        verdict_t, agree, t_ms = "-", "-", theirs["ms"]
        note = (note + "; " if note else "") + "RBE: " + theirs["status"][:48]
    else:
        verdict_t = "yes" if theirs["equilibrium"] else "no"
        agree = "yes" if mine["equilibrium"] == theirs["equilibrium"] else "NO"
        t_ms = theirs["ms"]
        if theirs.get("tension") is not None:
            note = (note + "; " if note else "") + f"RBE tension/W {theirs['tension']:.1e}"
        elif theirs.get("status"):
            note = (note + "; " if note else "") + "RBE: " + theirs["status"][:48]
    verdict_o = "yes" if mine["equilibrium"] else "no"
    if not mine["equilibrium"]:
        note = f"our E/E0 {mine['relative_energy']:.2e}" + ("; " + note if note else "")
    ROWS.append((case, blocks, contacts, verdict_o, verdict_t, mine["ms"], t_ms, agree, note))
    print(f"  {case}: ours {verdict_o} ({mine['ms']:.0f} ms), RBE {verdict_t} ({t_ms:.0f} ms) {note}", flush=True)


TILT_ROWS = []


def tilt_row(case, mine, theirs, expected=None):
    if theirs.get("ok", True) is False:
        TILT_ROWS.append((case, mine["angle_deg"], float("nan"), float("nan"), mine["ms"], float("nan"), expected,
                          theirs["error"][:60]))
        return
    d = mine["angle_deg"] - theirs["angle_deg"]
    TILT_ROWS.append((case, mine["angle_deg"], theirs["angle_deg"], d, mine["ms"], theirs["ms"], expected,
                      f"{theirs['solves']} RBE solves"))
    print(f"  tilt {case}: ours {mine['angle_deg']:.3f}° ({mine['ms']:.0f} ms), RBE {theirs['angle_deg']:.3f}° "
          f"({theirs['ms']:.0f} ms)", flush=True)


def run_samples(cra, quick: bool):
    print("compas_cra samples (their blocks and interfaces):", flush=True)
    cache = os.path.join(CACHE, "cra-samples")
    for name, supports, iface, mu in SAMPLES:
        if quick and name in QUICK_SKIP:
            continue
        data = cra("sample", id=name, name=name, supports=supports, iface=iface, cache=cache)
        if not data["ok"]:
            print(f"  {name}: {data['error']}", flush=True)
            continue
        st = structure_from_cra(data)
        mine = ours(st, mu)
        theirs = cra("rbe", id=name, mu=mu)
        nfree = sum(not b.grounded for b in st.bodies)
        row(f"{name} (μ {mu})", f"{len(st.bodies)} ({nfree} free)", f"{len(st.contacts)} / {len(st.contacts)}",
            mine, theirs, note=f"detect {data['detect_ms'] / 1000:.0f} s" if data["detect_ms"] > 1000 else "")


def run_ours(cra, quick: bool, rbe_wall500: bool, rbe_cpu_s: float):
    from freecad_cone.motion import from_polygons
    from freecad_cone.motion import samples as sm
    from freecad_cone.motion.tilt import tilted_gravity

    print("our test assemblies (our contacts as their interfaces):", flush=True)

    def case(cid, polys, grounded, depth, detect=None):
        st = from_polygons(polys, grounded=grounded, depth=depth)
        built = cra("build", id=cid, **cra_blocks_from_polygons(polys, st, depth))
        assert built["ok"] and built["min_volume"] > 0, built
        theirs_n = "-"
        if detect is not None:
            d = cra("detect", id=cid, iface=detect)
            theirs_n = str(d["interfaces"]) if d["ok"] else "error"
        return st, f"{len(st.contacts)} / {theirs_n}"

    # box on slab: 30 × 20 (x × z) on a 100-wide slab, 30 deep; with μ it slides at atan μ about y
    # (the toppling limit atan(30/20) is higher)
    polys = {"slab": sm.rectangle(-50, -10, 100, 10), "box": sm.rectangle(-15, 0, 30, 20)}
    st, counts = case("box", polys, ["slab"], 30.0, detect={"amin": 1e-2, "tmax": 1e-4})
    row("box on slab, level, frictionless", "2 (1 free)", counts, ours(st, None), cra("rbe", id="box", mu=0.0))
    g10 = tilted_gravity((0, 0, -1), (0, 1, 0), 10.0)
    row("box on slab, tilted 10°, frictionless", "2 (1 free)", counts, ours(st, None, g10),
        cra("rbe", id="box", mu=0.0, tilt=[[0, 1, 0], 10.0]))
    for mu in (0.3, 0.5):
        tilt_row(f"box on slab, μ {mu}, about y", ours_tilt(st, mu, (0, 1, 0)),
                 cra("tilt", id="box", mu=mu, axis=[0, 1, 0], tol_deg=TILT_TOL_DEG, max_deg=TILT_MAX_DEG),
                 expected=math.degrees(math.atan(mu)))

    # leaning stack of unit cubes: n movable cubes stand iff offset < 1/(n+1)
    n = 4
    limit = 1.0 / (n + 1)
    for f in (0.98, 1.02):
        cid = f"stack{f}"
        st, counts = case(cid, sm.leaning_stack_polygons(n, f * limit), ["c0"], 1.0,
                          detect={"nmax": 10, "amin": 1e-3, "tmax": 1e-4})
        row(f"leaning stack n={n}, offset {f:.2f}·1/(n+1)", f"{n + 1} ({n} free)", counts, ours(st, None),
            cra("rbe", id=cid, mu=0.0))

    # 36-block semicircular arch, t/R = 0.15, on two grounded supports
    polys = sm.arch_polygons(36, 1000.0, 0.15)
    st, counts = case("arch", polys, ["sL", "sR"], 150.0, detect={"nmax": 10, "amin": 1e-2, "tmax": 1e-4})
    row("arch 36, frictionless", "38 (36 free)", counts, ours(st, None), cra("rbe", id="arch", mu=0.0))
    row("arch 36, μ 0.84", "38 (36 free)", counts, ours(st, 0.84), cra("rbe", id="arch", mu=0.84))
    tilt_row("arch 36, μ 0.84, in its plane", ours_tilt(st, 0.84, (0, 1, 0)),
             cra("tilt", id="arch", mu=0.84, axis=[0, 1, 0], tol_deg=TILT_TOL_DEG, max_deg=TILT_MAX_DEG),
             expected=8.2)

    # running-bond walls on a grounded slab, frictionless: 80 blocks for both engines; the 500-block
    # wall of bench_stability.py for RBE only with --rbe-wall500 (IPOPT with MUMPS needs minutes
    # per iteration there, and max_cpu_time is only checked between iterations)
    deg = math.degrees(0.2)  # gravity (sin 0.2, 0, -cos 0.2), as in bench_stability.py
    for cols, rows in ((10, 8), (25, 20)):
        big = cols * rows > 100
        if quick and big:
            continue
        cid, nb = f"wall{cols}x{rows}", cols * rows
        st, counts = case(cid, sm.grid_wall_polygons(cols, rows), ["ground"], 1.0)
        blocks = f"{nb + 1} ({nb} free)"
        skipped = {"ok": False, "error": "RBE not run (--rbe-wall500)"} if big and not rbe_wall500 else None
        row(f"wall {nb}, level, frictionless", blocks, counts, ours(st, None),
            skipped or cra("rbe", id=cid, mu=0.0, cpu_s=rbe_cpu_s if big else None))
        row(f"wall {nb}, tilted {deg:.1f}°, frictionless", blocks, counts,
            ours(st, None, tilted_gravity((0, 0, -1), (0, 1, 0), deg)),
            skipped or cra("rbe", id=cid, mu=0.0, tilt=[[0, 1, 0], deg], cpu_s=rbe_cpu_s if big else None))


def print_tables():
    print("\n== verdicts: in equilibrium? ==")
    head = ("case", "blocks", "contacts ours/theirs", "ours", "RBE", "our ms", "RBE ms", "agree", "notes")
    widths = (42, 14, 20, 5, 6, 8, 8, 6, 0)
    print("  ".join(h.ljust(w) for h, w in zip(head, widths)))
    for r in ROWS:
        cells = (r[0], r[1], r[2], r[3], r[4], f"{r[5]:.0f}", f"{r[6]:.0f}", r[7], r[8])
        print("  ".join(str(c).ljust(w) for c, w in zip(cells, widths)))
    agree = sum(r[7] == "yes" for r in ROWS)
    compared = sum(r[7] in ("yes", "NO") for r in ROWS)
    print(f"verdicts agree on {agree} of {compared} cases with both verdicts ({len(ROWS)} cases)")
    if TILT_ROWS:
        print("\n== tilt angle (largest tilt still in equilibrium) ==")
        print(f"{'case':42s}  {'ours °':>8s}  {'RBE °':>8s}  {'Δ °':>7s}  {'expected':>8s}  {'our ms':>7s}  "
              f"{'RBE ms':>7s}  notes")
        for case, a, b, d, ma, mb, exp, note in TILT_ROWS:
            e = f"{exp:.3f}" if exp is not None else "-"
            print(f"{case:42s}  {a:8.3f}  {b:8.3f}  {d:7.3f}  {e:>8s}  {ma:7.0f}  {mb:7.0f}  {note}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the 500-block wall and the slowest samples")
    ap.add_argument("--rbe-wall500", action="store_true", help="also run RBE on the 500-block wall (very slow)")
    ap.add_argument("--rbe-cpu", type=float, default=60.0, metavar="S",
                    help="IPOPT max_cpu_time for RBE on the 500-block wall (default 60 s)")
    args = ap.parse_args()
    py = cra_python()
    if py is None:
        print("compas_cra venv not found (FREECAD_CONE_CRA_PYTHON / ~/.cache/freecad-cone/venv-cra): "
              "run tools/provision-cra.sh to build it; bench_compas_cra skipped", flush=True)
        return 0
    sys.path.insert(0, REPO)
    cra = Client(py)
    try:
        v = cra("version")
        print(f"compas_cra {v['compas_cra']} (IPOPT {v['ipopt']}, in-process) vs freecad_cone.motion; "
              f"RBE verdict: tension ≤ {TENSION_TOL:g} × weight", flush=True)
        run_ours(cra, args.quick, args.rbe_wall500, args.rbe_cpu)
        run_samples(cra, args.quick)
    finally:
        cra.close()
    print_tables()
    return 0


if __name__ == "__main__":
    sys.exit(worker_main() if "--worker" in sys.argv[1:] else main())
