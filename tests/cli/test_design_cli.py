"""bin/freecad-cone design on a document: verdicts, realised joints, STEP files that re-import."""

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
    r = subprocess.run([BIN, "design", str(leaning), "--json", "--step-dir", str(step), "--progress"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)  # the progress goes to stderr, one timed line per step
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
    assert sorted(os.listdir(step)) == ["c0.step", "c1.step", "c2.step"]
    from freecad_cone.design.solids import is_valid, read_step, volume

    shapes = [read_step(step / f) for f in sorted(os.listdir(step))]
    assert all(is_valid(s) for s in shapes)
    vols = [volume(s) for s in shapes]
    assert abs(sum(vols) - 3 * 500.0) <= 1e-6 * 1500.0  # three 10 x 5 x 10 boxes: material only moved
    assert max(abs(v - 500.0) for v in vols) > 1.0  # ... between the parts, by the joints


def test_design_bad_alpha_is_one_line(leaning):
    r = subprocess.run([BIN, "design", str(leaning), "--alpha", "steep"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "--alpha" in r.stderr and len(r.stderr.strip().splitlines()) == 1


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


def test_design_unknown_key_is_one_line(leaning):
    r = subprocess.run([BIN, "design", str(leaning), "--key", "nosuchpart"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and "--key" in r.stderr and "nosuchpart" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
