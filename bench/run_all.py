"""Run the benchmarks in bench/ one after the other and print each one's output.

    python3 bench/run_all.py [--quick]        (from anywhere; plain Python, standard library only)

1. ``bench_solver.py``     the incremental solver against FreeCAD 1.0's solver (runs each FreeCAD
   case itself through tools/fcpy, so this script must NOT be started with tools/fcpy);
2. ``bench_stability.py``  the static analysis engine (engine venv);
3. ``bench_rigidity.py``   the worst-case rigidity analysis (engine venv);
4. ``bench_design.py``     cone-joint design against MOCCA's Table 1, ``bench_realise.py`` the
   2D realiser's cost per candidate (engine venv);
5. ``bench_compas_cra.py`` against compas_cra's RBE (its own venv, else skipped).

The engine venv's python is FREECAD_CONE_ENGINE_PYTHON, else ~/.cache/freecad-cone/venv/bin/python,
else what tools/provision-engine.sh prints. ``make bench`` should call
``python3 bench/run_all.py`` (after ``provision``).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from bench_solver import engine_python  # noqa: E402 - the same venv lookup as the solver bench


def main() -> int:
    ap = argparse.ArgumentParser(description="run every benchmark in bench/")
    ap.add_argument("--quick", action="store_true", help="the quick variant of each benchmark that has one")
    args = ap.parse_args()
    py = engine_python()
    plan = [
        ("bench_solver.py", [sys.executable], ["--quick"] if args.quick else []),
        ("bench_stability.py", [py], []),
        ("bench_rigidity.py", [py], ["--quick"] if args.quick else []),
        ("bench_design.py", [py], ["--quick"] if args.quick else []),
        ("bench_realise.py", [py], ["--repeat", "1"] if args.quick else []),  # the 2D candidates' cost
        # against compas_cra's RBE; prints a skip message and exits 0 without tools/provision-cra.sh's venv
        ("bench_compas_cra.py", [py], ["--quick"] if args.quick else []),
    ]
    summary = []
    for script, interp, extra in plan:
        path = os.path.join(HERE, script)
        if not os.path.exists(path):
            print(f"== {script}: not present, skipped", flush=True)
            summary.append((script, "absent", 0.0))
            continue
        print(f"\n== {script} ({os.path.basename(interp[0])}) ==", flush=True)
        t0 = time.time()
        rc = subprocess.call(interp + [path] + extra, cwd=REPO, stdin=subprocess.DEVNULL)
        summary.append((script, "ok" if rc == 0 else f"exit {rc}", time.time() - t0))
    print("\n== run_all summary ==")
    for script, state, s in summary:
        print(f"  {script:22s} {state:8s} {s:7.1f} s")
    return 0 if all(state in ("ok", "absent") for _, state, _ in summary) else 1


if "FreeCAD" in sys.modules:  # started with tools/fcpy (freecadcmd names the script's module, not __main__)
    print("bench/run_all.py is a plain-Python script: run `python3 bench/run_all.py` "
          "(it starts FreeCAD itself, through tools/fcpy, for the cases that need it)", flush=True)
    sys.stdout.flush()
    os._exit(2)
elif __name__ == "__main__":
    sys.exit(main())
