"""The design CLI test's document (run with tools/fcpy; FREECAD_CONE_FIXTURES is the folder)."""

import os
import sys
import traceback

rc = 0
try:
    import FreeCAD as App

    from freecad_cone.fc import samples
    from freecad_cone.fc.document import save_as

    d = App.newDocument("leaning")
    samples.leaning_pair(d)
    save_as(d, os.path.join(os.environ["FREECAD_CONE_FIXTURES"], "leaning.FCStd"))
except Exception:
    traceback.print_exc()
    rc = 1
sys.stdout.flush()
os._exit(rc)
