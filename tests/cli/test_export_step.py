"""bin/freecad-cone export-step: one STEP file per part plus assembly.step, read back and checked."""

import hashlib
import json
import os
import subprocess
import textwrap

import numpy as np
import pytest

from freecad_cone.design import solids as S
from freecad_cone.design.profiles import PlanarProfile
from freecad_cone.motion.shapes import shape_from_brep

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.path.join(REPO, "bin", "freecad-cone")
T = 3.0

# Runs inside FreeCAD (tools/fcpy): three parts whose labels clash once made file-system safe,
# and a pair of boxes with an n-type cone joint written by write_cone_joints.
FIXTURES = textwrap.dedent('''
    import os, sys, traceback
    rc = 0
    try:
        import FreeCAD as App
        import numpy as np
        from freecad_cone.design import solids as S
        from freecad_cone.design.profiles import PlanarProfile
        from freecad_cone.fc import build, cone_joints
        from freecad_cone.fc.document import save_as
        out = os.environ["FREECAD_CONE_FIXTURES"]

        d = App.newDocument("labels")
        asm = build.new_assembly(d)
        a = build.add_box(asm, "A", 10, 10, 10)
        a.Label = "Block 1"
        b = build.add_box(asm, "B", 4, 5, 6, App.Placement(App.Vector(0, 0, 10), App.Rotation(App.Vector(0, 0, 1), 30)))
        b.Label = "Block_1"
        c = build.add_cylinder(asm, "C", 3, 8, App.Placement(App.Vector(20, 0, 0), App.Rotation()))
        c.Label = "assembly"
        build.ground(asm, a)
        d.recompute()
        save_as(d, os.path.join(out, "labels.FCStd"))
        App.closeDocument(d.Name)

        d = App.newDocument("cone")
        asm = build.new_assembly(d)
        build.add_box(asm, "Lower", 10, 3, 4, App.Placement(App.Vector(0, 0, -4), App.Rotation()))
        build.add_box(asm, "Upper", 10, 3, 5)
        d.recompute()
        A, B = S.box((0, 0, -4), (10, 3, 4)), S.box((0, 0, 0), (10, 3, 5))
        p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], [0, 0, 1], [0, 1, 0], "n", (2.0, 1.5, 2.0))
        tool, _ = S.planar_joint_tool(p, S.fuse(A, B))
        res = S.split_union(A, B, tool)

        class Joint:
            def to_dict(self):
                return {"parts": ["Lower", "Upper"], "type": "n", "u": [0, 0, 1],
                        "params": {"w1": 2.0, "h": 1.5, "w2": 2.0}, "realized": {"half_angle_deg": 20.0}}

        class Result:
            parts = {"Lower": res.part_a, "Upper": res.part_b}
            joints = [Joint()]

        cone_joints.write_cone_joints(d, asm, Result())
        save_as(d, os.path.join(out, "cone.FCStd"))
        App.closeDocument(d.Name)

        d = App.newDocument("empty")
        build.new_assembly(d)
        d.recompute()
        save_as(d, os.path.join(out, "empty.FCStd"))
        App.closeDocument(d.Name)
    except Exception:
        traceback.print_exc()
        rc = 1
    sys.stdout.flush()
    os._exit(rc)
''')


def run(*args):
    return subprocess.run([BIN, *args], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def fixtures(tmp_path_factory):
    folder = tmp_path_factory.mktemp("export")
    script = folder / "make_export_fixtures.py"
    script.write_text(FIXTURES)
    env = dict(os.environ, FREECAD_CONE_FIXTURES=str(folder))
    r = subprocess.run([os.path.join(REPO, "tools", "fcpy"), str(script)], capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return folder


def document_volumes(path):
    """Each part's volume by label, from the document's own BREP (OCC's adaptive integration)."""
    r = run("info", str(path), "--json", "--brep")
    assert r.returncode == 0, r.stderr
    return {p["label"]: S.volume(shape_from_brep(p["brep"])) for p in json.loads(r.stdout)["parts"]}


def export(path, outdir, *extra):
    r = run("export-step", str(path), str(outdir), "--json", *extra)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_one_file_per_part_named_by_label(fixtures, tmp_path):
    doc = fixtures / "labels.FCStd"
    out = tmp_path / "step"  # created by the command
    d = export(doc, out)
    assert sorted(os.listdir(out)) == ["Block_1.step", "Block_1_2.step", "assembly.step", "assembly_2.step"]
    assert set(d["files"]) == {"Block 1", "Block_1", "assembly"} and d["clearance"] == 0.0
    assert d["warnings"] == []
    assert d["assembly"] == str(out / "assembly.step")
    volumes = document_volumes(doc)
    assert volumes == pytest.approx({"Block 1": 1000.0, "Block_1": 120.0, "assembly": np.pi * 9 * 8}, rel=1e-9)
    for label, f in d["files"].items():
        back = S.read_step(f["path"])
        assert S.is_valid(back) and len(S.sub_shapes(back, S.TopAbs_SOLID)) == 1
        assert S.volume(back) == pytest.approx(volumes[label], rel=1e-6)
        assert f["volume"] == pytest.approx(volumes[label], rel=1e-6)
        assert "MILLI" in open(f["path"]).read().upper()
    # part files are in the part's own coordinates, assembly.step has every part at its placement
    lo = S.bbox_corners(S.read_step(d["files"]["Block_1"]["path"])).min(axis=0)
    assert lo == pytest.approx([0, 0, 0], abs=1e-6)
    whole = S.read_step(d["assembly"])
    assert len(S.sub_shapes(whole, S.TopAbs_SOLID)) == 3
    assert S.volume(whole) == pytest.approx(sum(volumes.values()), rel=1e-6)
    cyl_lo = S.bbox_corners(S.sub_shapes(whole, S.TopAbs_SOLID)[2]).min(axis=0)
    assert cyl_lo == pytest.approx([17, -3, 0], abs=1e-6)


def test_cone_joint_parts_and_clearance(fixtures, tmp_path):
    doc = fixtures / "cone.FCStd"
    volumes = document_volumes(doc)
    assert set(volumes) == {"Lower (cone)", "Upper (cone)"}
    d0 = export(doc, tmp_path / "c0")
    assert len(d0["files"]) == 2 and len(os.listdir(tmp_path / "c0")) == 3
    for label, f in d0["files"].items():
        assert S.volume(S.read_step(f["path"])) == pytest.approx(volumes[label], rel=1e-6)
    # at clearance 0 the joined pair (from the ConeJoints group) is checked not to overlap
    (pair,) = d0["pairs"]
    assert pair["parts"] == ["Lower_cone", "Upper_cone"] and pair["overlap_volume"] < 1e-9

    gap = 0.1
    d1 = export(doc, tmp_path / "c1", "--clearance", str(gap))
    assert d1["warnings"] == []
    (pair,) = d1["pairs"]
    assert pair["distance"] == pytest.approx(gap, rel=1e-4)
    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], [0, 0, 1], [0, 1, 0], "n", (2.0, 1.5, 2.0))
    assert pair["joint_area"] == pytest.approx(T * p.length(), rel=1e-8)
    upper = S.read_step(d1["files"]["Upper (cone)"]["path"])
    lower = S.read_step(d1["files"]["Lower (cone)"]["path"])
    assert S.is_valid(upper) and len(S.sub_shapes(upper, S.TopAbs_SOLID)) == 1
    assert S.volume(lower) == pytest.approx(volumes["Lower (cone)"], rel=1e-6)  # the lower part is kept
    removed = volumes["Upper (cone)"] - S.volume(upper)
    assert removed == pytest.approx(gap * T * p.length(), rel=1e-4)
    # read back from the files: the two parts in the assembly are the gap apart
    whole = S.sub_shapes(S.read_step(d1["assembly"]), S.TopAbs_SOLID)
    assert S.distance(whole[0], whole[1]) == pytest.approx(gap, rel=1e-3)


@pytest.mark.parametrize("case, message", [
    ("missing", "no such file"),
    ("no_parent", "does not exist"),
    ("outdir_is_file", "exists and is not a folder"),
    ("negative", "non-negative"),
    ("nan", "argument --clearance: must be a non-negative number of mm, got nan"),
    ("not_a_number", "argument --clearance: 'abc' is not a number"),
])
def test_bad_input_one_line_exit_2(fixtures, tmp_path, case, message):
    doc, outdir, extra = fixtures / "labels.FCStd", tmp_path / "out", []
    if case == "missing":
        doc = tmp_path / "missing.FCStd"
    elif case == "no_parent":
        outdir = tmp_path / "no" / "such" / "dir"
    elif case == "outdir_is_file":
        outdir.write_text("x")
    else:
        extra = ["--clearance", {"negative": "-0.5", "nan": "nan", "not_a_number": "abc"}[case]]
    r = run("export-step", str(doc), str(outdir), *extra)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr
    if case != "outdir_is_file":
        assert not os.path.exists(outdir)


def test_clearance_without_cone_joints_warns(fixtures, tmp_path):
    """--clearance on parts no ConeJoints group joins: exported as they are, with a warning (exit 0)."""
    r = run("export-step", str(fixtures / "labels.FCStd"), str(tmp_path / "out"), "--clearance", "0.1", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["pairs"] == [] and d["clearance"] == 0.1
    (warning,) = d["warnings"]
    assert "--clearance 0.1 mm has no cone joint to apply to" in warning
    assert r.stderr.strip().splitlines() == [f"freecad-cone: warning: {warning}"]
    assert len(os.listdir(tmp_path / "out")) == 4
    r = run("export-step", str(fixtures / "labels.FCStd"), str(tmp_path / "text"), "--clearance", "0.1")
    assert r.returncode == 0 and "has no cone joint to apply to" in r.stderr and "warning" not in r.stdout


def test_failed_export_removes_only_the_folder_it_created(fixtures, tmp_path):
    doc = fixtures / "empty.FCStd"
    before = hashlib.sha256(doc.read_bytes()).hexdigest()
    r = run("export-step", str(doc), str(tmp_path / "new"))
    assert r.returncode == 2 and "has no parts to export" in r.stderr, r.stderr
    assert not os.path.exists(tmp_path / "new")  # created by the command, left empty: removed
    (tmp_path / "mine").mkdir()
    r = run("export-step", str(doc), str(tmp_path / "mine"))
    assert r.returncode == 2 and os.path.isdir(tmp_path / "mine")  # the user's own folder stays
    assert hashlib.sha256(doc.read_bytes()).hexdigest() == before
