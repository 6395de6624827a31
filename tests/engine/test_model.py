import numpy as np
import pytest

from freecad_cone.model import Assembly, Joint, ModelError, Part, Pose

rng = np.random.default_rng(7)


def random_pose():
    return Pose(rng.normal(size=3) * 10, rng.normal(size=4))


def test_pose_matches_matrices():
    for _ in range(50):
        a, b = random_pose(), random_pose()
        ab = a * b
        x = rng.normal(size=3)
        assert np.allclose(ab.apply(x), a.apply(b.apply(x)), atol=1e-12)
        assert np.allclose(ab.R, a.R @ b.R, atol=1e-12)
        assert np.allclose((a * a.inverse()).t, 0, atol=1e-12)
        assert np.allclose(np.linalg.det(a.R), 1.0)
        back = Pose.from_matrix(a.R, a.t)
        assert a.distance(back)[1] < 1e-7 and a.distance(back)[0] < 1e-12


def test_axis_angle_and_distance():
    p = Pose.from_axis_angle([0, 0, 1], np.pi / 2)
    assert np.allclose(p.apply([1, 0, 0]), [0, 1, 0])
    assert p.distance(Pose())[1] == pytest.approx(np.pi / 2)


def test_bad_quaternion():
    with pytest.raises(ModelError):
        Pose([0, 0, 0], [0, 0, 0, 0])


def _asm(**kw):
    parts = {n: Part(n, n, Pose()) for n in ("A", "B")}
    return Assembly("Asm", parts=parts, **kw)


def test_validation_names_the_object():
    with pytest.raises(ModelError, match="grounded part 'C'"):
        _asm(grounded=["C"])
    with pytest.raises(ModelError, match="joint 'J' references 'C'"):
        _asm(joints=[Joint("J", "Fixed", "A", "C")])
    with pytest.raises(ModelError, match="unknown type 'Weld'"):
        _asm(joints=[Joint("J", "Weld", "A", "B")])


def test_json_roundtrip():
    j = Joint("J", "Revolute", "A", "B", frame1=random_pose(), frame2=random_pose(), distance=3.5)
    j.with_offset(2, Pose([0, 0, 2]))
    a = _asm(joints=[j], grounded=["A"])
    b = Assembly.from_json(a.to_json())
    jb = b.joint("J")
    assert jb.frame2.distance(j.frame2) == pytest.approx((0, 0), abs=1e-12)
    assert jb.offset2.t[2] == 2 and jb.distance == 3.5 and b.grounded == ["A"]


def test_with_offset_moves_frame():
    f = Pose([1, 2, 3], [0, 0, 0.3826834, 0.9238795])
    j = Joint("J", "Fixed", "A", "B", frame1=f)
    j.with_offset(1, Pose([0, 0, 5]))
    assert np.allclose(j.frame1.t, [1, 2, 8])
    j.with_offset(1, Pose())
    assert j.frame1.distance(f)[0] < 1e-12


def test_part_names_from_names_or_labels():
    from freecad_cone.model import parse_part_names

    labels = {"Box": "Lid", "Box001": "Base", "Box002": "Base", "Lid": "Other"}
    assert parse_part_names(" Lid , Box001,,", labels, "--sequence", "Asm") == ["Lid", "Box001"]  # a name first
    assert parse_part_names("Other", labels, "--sequence", "Asm") == ["Lid"]
    with pytest.raises(ModelError, match="--sequence: 'Base' is the label of parts Box001, Box002 of assembly 'Asm'"):
        parse_part_names("Base", labels, "--sequence", "Asm")
    with pytest.raises(ModelError, match="--key: 'Nope' is not a part of assembly 'Asm'"):
        parse_part_names("Nope", labels, "--key", "Asm")
