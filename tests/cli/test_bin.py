"""bin/freecad-cone as a user runs it: exit codes, one-line errors, JSON."""

import json
import os
import subprocess

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.path.join(REPO, "bin", "freecad-cone")
EXAMPLE = os.path.join(REPO, "examples", "four_bar.FCStd")


def run(*args, cwd=None):
    return subprocess.run([BIN, *args], capture_output=True, text=True, cwd=cwd, timeout=300)


@pytest.fixture(scope="session")
def fixtures(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fcstd")
    env = dict(os.environ, FREECAD_CONE_FIXTURES=str(folder))
    r = subprocess.run([os.path.join(REPO, "tools", "fcpy"), os.path.join(REPO, "tests", "cli", "make_fixtures.py")],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return folder


def test_help_and_version():
    r = run("--version")
    assert r.returncode == 0 and r.stdout.strip().startswith("freecad-cone ")
    r = run("--help")
    assert r.returncode == 0 and "info" in r.stdout


def test_info_json_fields():
    r = run("info", EXAMPLE, "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert {p["name"] for p in d["parts"]} == {"Ground", "Crank", "Coupler", "Rocker"}
    part = d["parts"][0]
    for key in ("name", "label", "placement", "volume", "centroid", "source"):
        assert key in part
    joint = d["joints"][0]
    for key in ("name", "type", "part1", "part2", "frame1", "frame2", "offset1", "offset2",
                "distance", "distance2", "angle", "activated", "limits", "ref1", "ref2"):
        assert key in joint
    assert d["grounded"] == ["Ground"]
    assert sum(p["volume"] for p in d["parts"]) == pytest.approx(4000 + 1600 + 3600 + 2800)


def test_info_text_relative_path():
    r = run("info", "examples/four_bar.FCStd", cwd=REPO)
    assert r.returncode == 0, r.stderr
    assert "4 parts, 4 joints, 1 grounded" in r.stdout


def test_info_brep_included_on_request():
    d = json.loads(run("info", EXAMPLE, "--json", "--brep").stdout)
    assert all(p["brep"].startswith("DBRep_DrawableShape") or "CASCADE Topology" in p["brep"] for p in d["parts"])


@pytest.mark.parametrize(
    "name, message",
    [
        ("missing.FCStd", "no such file"),
        ("not_fcstd", "not a FreeCAD document"),
        ("no_assembly.FCStd", "has no assembly"),
        ("two_assemblies.FCStd", "2 assemblies"),
        ("deleted_reference.FCStd", "joint 'Glue' Reference2 points to 'B', which no longer exists"),
    ],
)
def test_bad_input_one_line_exit_2(fixtures, name, message):
    path = fixtures / name
    if name == "not_fcstd":
        path.write_text("hello")
    r = run("info", str(path))
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr
    assert "Traceback" not in r.stderr


def test_choose_assembly(fixtures):
    r = run("info", str(fixtures / "two_assemblies.FCStd"), "--assembly", "Second", "--json")
    assert r.returncode == 0, r.stderr
    assert [p["name"] for p in json.loads(r.stdout)["parts"]] == ["Extra"]


def test_unknown_command_exit_2():
    r = run("frobnicate")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def _sha(path):
    import hashlib

    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def test_solve_json_and_files(tmp_path):
    import shutil

    src = tmp_path / "fb.FCStd"
    shutil.copy(EXAMPLE, src)
    digest = _sha(src)
    out = tmp_path / "solved.FCStd"
    r = run("solve", str(src), "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for key in ("status", "dof", "components", "redundant_joints", "conflicting_joints", "floating_parts",
                "unsupported_joints", "max_residual_mm", "max_residual_rad", "max_move_mm", "time_ms", "placements"):
        assert key in d, key
    assert d["dof"] == 1 and d["max_residual_mm"] < 1e-9 and d["status"] == "redundant"
    assert set(d["placements"]) == {"Crank", "Coupler", "Rocker"}
    assert len(d["placements"]["Crank"]["rotation"]) == 4
    assert _sha(src) == digest  # never changed without --in-place
    assert out.exists()
    r = run("solve", str(src), "--in-place")
    assert r.returncode == 0 and "saved:" in r.stdout
    r = run("solve", str(src), "--out", str(src))
    assert r.returncode == 2 and "--in-place" in r.stderr


def test_dof_json():
    r = run("dof", EXAMPLE, "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["dof"] == 1 and d["part_dof"] == {"Ground": 0, "Crank": 1, "Coupler": 1, "Rocker": 1}


def test_stability_json():
    r = run("stability", EXAMPLE, "--json", "--alpha", "5")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for key in ("equilibrium", "energy", "contacts", "parts", "time_ms"):
        assert key in d
    assert d["contacts"] == 3
    # the four-bar's parts are no prisms along one axis: --planar auto (the default) is 3D
    assert d["planar"] is False and d["analysis"] == "3D" and d["planar_requested"] == "auto"
    assert d["prism_axis"] is None and d["planar_note"] is None
    r = run("stability", EXAMPLE, "--planar", "yes")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "--planar yes: the parts have no common prism axis" in r.stderr, r.stderr
    r = run("stability", EXAMPLE, "--key", "Nope")
    assert r.returncode == 2 and "'Nope' is not a part" in r.stderr


def test_rigidity_json():
    r = run("rigidity", EXAMPLE, "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["rigid"] is False and d["lambda1"] == 0 and len(d["zero_modes"]) == 1
    assert set(d["time_s"]) >= {"stiffness", "eigen", "total"}
