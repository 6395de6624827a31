"""bin/freecad-cone design on a document: verdicts, realised joints, STEP files that re-import."""

import hashlib
import json
import os
import subprocess

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.path.join(REPO, "bin", "freecad-cone")


@pytest.fixture(scope="module")
def leaning(tmp_path_factory):
    folder = tmp_path_factory.mktemp("design")
    env = dict(os.environ, FREECAD_CONE_FIXTURES=str(folder))
    script = os.path.join(REPO, "tests", "cli", "make_design_fixture.py")
    r = subprocess.run([os.path.join(REPO, "tools", "fcpy"), script], capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return folder / "leaning.FCStd"


def test_design_json_and_step(leaning, tmp_path):
    step = tmp_path / "step"
    r = subprocess.run([BIN, "design", str(leaning), "--json", "--step-dir", str(step), "--progress", "--strict"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr  # --strict: every goal met
    d = json.loads(r.stdout)  # the progress goes to stderr, one timed line per step
    assert d["goals_met"] is True and d["unmet_goals"] == []
    lines = r.stderr.strip().splitlines()
    assert lines[0].endswith("] the parts as they are: contacts, equilibrium and assemblability"), lines
    assert sum(" built (" in ln for ln in lines) == 2 and lines[-1].endswith("checking the new solids")
    times = [float(ln[1:ln.index(" s]")]) for ln in lines]
    assert times == sorted(times)
    assert d["equilibrium_before"] is False and d["equilibrium_after"] is True
    assert d["assemblable_after"] is True
    assert len(d["joints"]) == 2
    for j in d["joints"]:
        assert j["type"] in ("n", "z") and 5.0 <= j["realized"]["half_angle_deg"] < 90.0
        assert abs(sum(x * x for x in j["u"]) - 1.0) < 1e-9
    for key in ("energy_history", "time_s", "disassembly_after"):
        assert key in d
    # the designed document's parts, written as export-step writes them: part-local files named by
    # label, assembly.step, each read back and checked, the joined pairs checked not to overlap
    files = d["step_files"]
    assert set(files) == {"c0 (cone)", "c1 (cone)", "c2 (cone)"}
    assert sorted(os.listdir(step)) == sorted([os.path.basename(f) for f in files.values()] + ["assembly.step"])
    assert len(d["step"]["pairs"]) == 2 and all(p["overlap_volume"] < 1e-6 for p in d["step"]["pairs"])
    from freecad_cone.design.solids import TopAbs_SOLID, is_valid, read_step, sub_shapes, volume

    shapes = [read_step(f) for f in files.values()]
    assert all(is_valid(s) for s in shapes)
    vols = [volume(s) for s in shapes]
    assert abs(sum(vols) - 3 * 500.0) <= 1e-6 * 1500.0  # three 10 x 5 x 10 boxes: material only moved
    assert max(abs(v - 500.0) for v in vols) > 1.0  # ... between the parts, by the joints
    whole = read_step(step / "assembly.step")
    assert len(sub_shapes(whole, TopAbs_SOLID)) == 3 and abs(volume(whole) - sum(vols)) <= 1e-6 * 1500.0
    assert d["document"]["parts"] and "saved" not in d  # written into the document, which is not saved


def test_design_strict_exits_3_when_a_goal_is_missed_and_still_writes(leaning, tmp_path):
    """Standing tilted by 85° in every direction is beyond one iteration's joints on the stack."""
    out = tmp_path / "designed.FCStd"
    args = [BIN, "design", str(leaning), "--lateral", "85", "--iterations", "1", "--out", str(out)]
    r = subprocess.run(args + ["--strict"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 3, (r.stdout, r.stderr)
    assert "goals NOT met: lateral" in r.stdout.splitlines() and out.is_file()
    assert "new solids in group 'ConeJoints': c0 -> c0_cone, c1 -> c1_cone, c2 -> c2_cone" in r.stdout
    r = subprocess.run(args + ["--json"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr  # without --strict the verdict is in the output only
    d = json.loads(r.stdout)
    assert d["goals_met"] is False and d["unmet_goals"] == ["lateral"] and d["goals_after"]["lateral"] is False
    assert d["equilibrium_after"] is True and d["moving_after"] == []  # upright it stands: nothing moves


def test_design_names_the_parts_that_still_move(leaning):
    """Bends of 0.3 mm are too blunt for n-type joints on the stack's 4 mm contacts: the upper pair
    still topples, and the result says which parts move. With the default joint type the s-type
    (a free spline, docs/design.md "Free-form joints") holds them with those bends."""
    args = [BIN, "design", str(leaning), "--min-radius", "0.3", "--iterations", "1", "--json"]
    r = subprocess.run(args + ["--joint-type", "n"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["equilibrium_after"] is False and d["unmet_goals"] == ["equilibrium"]
    assert d["moving_after"] == ["c1", "c2"]
    assert all(j["realized"]["min_bend_radius"] >= 0.98 * 0.3 for j in d["joints"])
    r = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["equilibrium_after"] is True and d["unmet_goals"] == [] and d["moving_after"] == []
    assert {j["type"] for j in d["joints"]} == {"s"}  # n and z (0.3 mm bends, no hooks) do not hold it
    assert all(j["realized"]["min_bend_radius"] >= 0.98 * 0.3 for j in d["joints"])
    assert all("end_slope1" not in j["params"] for j in d["joints"])  # a bend radius: no kinks


def test_design_bad_alpha_is_one_line(leaning):
    r = subprocess.run([BIN, "design", str(leaning), "--alpha", "steep"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "argument --alpha: 'steep' is not a number" in r.stderr and "(0, 90)" in r.stderr, r.stderr


def _sha256(path) -> str:
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def _rejected(leaning, tmp_path, args, message):
    """design with ``args`` fails in its argument checks: exit 2, one line holding ``message``, the
    input unchanged and nothing written (the valid --out/--step-dir the call adds are not created)."""
    before = _sha256(leaning)
    existing = sorted(os.listdir(tmp_path))
    extra = [] if "--out" in args else ["--out", str(tmp_path / "designed.FCStd")]
    extra += [] if "--step-dir" in args else ["--step-dir", str(tmp_path / "step")]
    r = subprocess.run([BIN, "design", str(leaning), *args, *extra, "--json"], capture_output=True, text=True,
                       timeout=120, cwd=tmp_path)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stdout == "" and "Traceback" not in r.stderr and "internal error" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr
    assert _sha256(leaning) == before
    assert sorted(os.listdir(tmp_path)) == existing
    return lines[0]


@pytest.mark.parametrize("option, value, message", [
    ("--alpha", "nan", "argument --alpha: must be a number of degrees in (0, 90), or 'none', got nan"),
    ("--alpha", "inf", "argument --alpha: must be a number of degrees in (0, 90), or 'none', got inf"),
    ("--alpha", "-5", "argument --alpha: must be a number of degrees in (0, 90), or 'none', got -5"),
    ("--alpha", "90", "argument --alpha: must be a number of degrees in (0, 90), or 'none', got 90"),
    ("--alpha", "0", "argument --alpha: must be a number of degrees in (0, 90), or 'none', got 0"),
    ("--alpha", "abc", "argument --alpha: 'abc' is not a number: give a number of degrees in (0, 90), or 'none'"),
    ("--iterations", "0", "argument --iterations: must be a whole number of iterations >= 1, got 0"),
    ("--iterations", "-1", "argument --iterations: must be a whole number of iterations >= 1, got -1"),
    ("--iterations", "2.5", "argument --iterations: '2.5' is not a whole number"),
    ("--min-radius", "-1", "argument --min-radius: must be a non-negative number of mm, got -1"),
    ("--min-radius", "nan", "argument --min-radius: must be a non-negative number of mm, got nan"),
    ("--lateral", "-5", "argument --lateral: must be a number of degrees in (0, 90), got -5"),
    ("--lateral", "90", "argument --lateral: must be a number of degrees in (0, 90), got 90"),
    ("--lateral", "inf", "argument --lateral: must be a number of degrees in (0, 90), got inf"),
])
def test_design_bad_number_is_rejected_before_designing(leaning, tmp_path, option, value, message):
    line = _rejected(leaning, tmp_path, [option, value], message)
    assert line.endswith("(see 'freecad-cone design --help')")


@pytest.mark.parametrize("sequence, message", [
    ("c1,c2,c1", "sequence names c1 more than once"),
    ("c1,nosuchpart", "--sequence: 'nosuchpart' is not a part of assembly"),
])
def test_design_bad_sequence_is_rejected_before_designing(leaning, tmp_path, sequence, message):
    _rejected(leaning, tmp_path, ["--sequence", sequence], message)


@pytest.mark.parametrize("case, message", [
    ("out_is_folder", "is a folder"),
    ("out_missing_parent", "does not exist"),
    ("out_parent_is_file", "is a file, not a folder"),
    ("out_not_fcstd", "must end in .FCStd"),
    ("step_dir_is_file", "exists and is not a folder"),
    ("step_dir_under_file", "is a file, not a folder"),
])
def test_design_bad_output_path_is_rejected_before_designing(leaning, tmp_path, case, message):
    afile = tmp_path / "afile"
    afile.write_text("not a folder")
    (tmp_path / "folder").mkdir()
    args = {
        "out_is_folder": ["--out", str(tmp_path / "folder")],
        "out_missing_parent": ["--out", str(tmp_path / "no" / "such" / "designed.FCStd")],
        "out_parent_is_file": ["--out", str(afile / "designed.FCStd")],
        "out_not_fcstd": ["--out", str(tmp_path / "designed.step")],
        "step_dir_is_file": ["--step-dir", str(afile)],
        "step_dir_under_file": ["--step-dir", str(afile / "sub")],
    }[case]
    line = _rejected(leaning, tmp_path, args, message)
    assert line.startswith(f"freecad-cone: {args[0]} {args[1]}: ")
    assert afile.read_text() == "not a folder" and os.listdir(tmp_path / "folder") == []


def test_output_checks_in_process(tmp_path):
    """check_design_outputs needs no FreeCAD: an --out inside the --step-dir that design creates is fine."""
    from freecad_cone.cli import check_design_outputs
    from freecad_cone.errors import ModelError

    step = tmp_path / "new" / "step"
    check_design_outputs(str(step / "designed.FCStd"), str(step))
    check_design_outputs(str(tmp_path / "new" / "designed.FCStd"), str(step))
    check_design_outputs(str(tmp_path / "designed.fcstd"), None)  # FreeCAD keeps any case of .FCStd
    with pytest.raises(ModelError, match="does not exist"):
        check_design_outputs(str(tmp_path / "other" / "designed.FCStd"), str(step))
    assert os.listdir(tmp_path) == []


def test_output_folder_outside_the_shared_ones_is_written_on_the_host():
    """The FreeCAD root sees only bind-mounted folders: bin/freecad-cone shares each absolute path's folder."""
    import shutil
    import tempfile

    base = tempfile.mkdtemp(prefix="fcc-out-", dir=os.path.expanduser("~"))
    try:
        out = os.path.join(base, "step")
        example = os.path.join(REPO, "examples", "four_bar.FCStd")
        r = subprocess.run([BIN, "export-step", example, out, "--json"], capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        assert sorted(os.listdir(out)) == ["Coupler.step", "Crank.step", "Ground.step", "Rocker.step", "assembly.step"]
    finally:
        shutil.rmtree(base, ignore_errors=True)


def test_design_out_then_export_step(leaning, tmp_path):
    """The user's chain: design into a new document, then one STEP file per new part."""
    out = tmp_path / "designed.FCStd"
    r = subprocess.run([BIN, "design", str(leaning), "--out", str(out), "--json"], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["saved"] == str(out) and len(d["document"]["parts"]) == 3
    r = subprocess.run([BIN, "export-step", str(out), str(tmp_path / "step"), "--json"], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    e = json.loads(r.stdout)
    assert set(e["files"]) == {"c0 (cone)", "c1 (cone)", "c2 (cone)"} and e["assembly"].endswith("assembly.step")
    assert len(e["pairs"]) == 2 and all(p["overlap_volume"] < 1e-6 for p in e["pairs"])
    total = sum(f["volume"] for f in e["files"].values())
    assert abs(total - 1500.0) <= 1e-6 * 1500.0 and abs(e["assembly_volume"] - total) <= 1e-6 * total
    # info lists the designed document's cone joints, as the design reported them, and exact volumes
    r = subprocess.run([BIN, "info", str(out), "--json"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    i = json.loads(r.stdout)
    assert [j["labels"] for j in i["cone_joints"]] == [["c0 (cone)", "c1 (cone)"], ["c1 (cone)", "c2 (cone)"]]
    for got, want in zip(i["cone_joints"], d["joints"]):
        assert got["type"] == want["type"] and got["u"] == pytest.approx(want["u"], abs=1e-12)
        assert got["realized"]["half_angle_deg"] == pytest.approx(want["realized"]["half_angle_deg"], abs=1e-9)
    assert sum(p["volume"] for p in i["parts"]) == pytest.approx(1500.0, rel=1e-9)
    text = subprocess.run([BIN, "info", str(out)], capture_output=True, text=True, timeout=300).stdout.splitlines()
    assert text[text.index("Cone joints:") + 1].startswith("  c0 (cone) - c1 (cone): ")


def test_design_unknown_key_is_one_line(leaning):
    r = subprocess.run([BIN, "design", str(leaning), "--key", "nosuchpart"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and "--key" in r.stderr and "nosuchpart" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def _stability(*args):
    r = subprocess.run([BIN, "stability", *map(str, args)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_stability_judges_a_planar_key_design_as_design_does(leaning, tmp_path):
    """design --key judges interlocking in the plane (the parts are prisms along y); stability's
    default --planar auto does the same, --planar no is the 3D analysis, in which every prism can
    slide along y and so nothing interlocks."""
    out = tmp_path / "keyed.FCStd"
    r = subprocess.run([BIN, "design", str(leaning), "--key", "c2", "--out", str(out), "--json"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["planar"] is True and d["goals_after"] == {"interlocking": True}

    auto = json.loads(_stability(out, "--key", "c2_cone", "--json"))
    assert auto["interlocking"] is True
    assert auto["planar"] is True and auto["analysis"] == "planar" and auto["planar_requested"] == "auto"
    assert auto["prism_axis"] == pytest.approx([0, 1, 0], abs=1e-9) and auto["planar_note"] is None
    text = _stability(out, "--key", "c2_cone", "--planar", "yes")
    assert text.splitlines()[0] == "analysis: planar, 3 DOF per part (prism axis 0, 1, 0)", text
    assert "single-key interlocking with key c2_cone: yes" in text

    text = _stability(out, "--key", "c2_cone", "--planar", "no")
    assert text.splitlines()[0].startswith("analysis: 3D (as asked; the parts are prisms along 0, 1, 0"), text
    assert "single-key interlocking with key c2_cone: no" in text
    # a tilt sweep leaves the plane: auto stays 3D and says why
    swept = json.loads(_stability(out, "--tilt", "--json"))
    assert swept["analysis"] == "3D" and "tilt sweep" in swept["planar_note"]


def test_stability_partial_sequence_keeps_the_grounded_part_first(leaning):
    d = json.loads(_stability(leaning, "--sequence", "c2", "--json"))
    assert d["sequence"] == ["c0", "c2", "c1"]
    assert d["parts"]["c2"]["disassembly_cone_deg"] == pytest.approx(180.0)  # nothing placed touches it


@pytest.mark.parametrize("option, value, message", [
    ("--friction", "-0.1", "argument --friction: must be a non-negative friction coefficient, got -0.1"),
    ("--friction", "nan", "argument --friction: must be a non-negative friction coefficient, got nan"),
    ("--friction", "lots", "argument --friction: 'lots' is not a number: give a non-negative friction coefficient"),
    ("--alpha", "90", "argument --alpha: must be a number of degrees in (0, 90), or 'none', got 90"),
])
def test_stability_bad_number_is_one_line(leaning, option, value, message):
    r = subprocess.run([BIN, "stability", str(leaning), option, value], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr


def test_stability_judges_a_plain_stack_planar_as_design_does(leaning):
    """The undesigned stack's contact normals are all parallel and fix no prism axis; its equal
    slabs do (y), as design finds it: auto is planar, with the 3D analysis's energy; --planar yes
    with a tilt out of the plane is a one-line error (exit 2)."""
    auto = json.loads(_stability(leaning, "--json"))
    assert auto["analysis"].startswith("planar") and auto["prism_axis"] == pytest.approx([0, 1, 0], abs=1e-9)
    full = json.loads(_stability(leaning, "--json", "--planar", "no"))
    assert full["analysis"] == "3D" and auto["equilibrium"] is full["equilibrium"] is False
    assert auto["energy"] == pytest.approx(full["energy"], rel=1e-6)
    r = subprocess.run([BIN, "stability", str(leaning), "--planar", "yes", "--tilt-axis", "1,0,0"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "--planar yes: the tilt axis is not the prism axis; use --planar auto or no" in r.stderr, r.stderr
