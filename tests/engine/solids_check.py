"""Checks of a design's solids shared by the design tests."""

from freecad_cone.design.solids import common_volume, is_valid, volume


def assert_solids_sound(r, shapes):
    """The design's parts (new or kept): valid, the total volume conserved to 1e-6, no overlap."""
    before = sum(volume(getattr(s, "wrapped", s)) for _, s in shapes)
    after = {n: r.parts.get(n, getattr(s, "wrapped", s)) for n, s in shapes}
    assert abs(sum(volume(s) for s in after.values()) - before) <= 1e-6 * before
    assert all(is_valid(s) for s in after.values())
    parts = list(after.values())
    worst = max(common_volume(a, b) for i, a in enumerate(parts) for b in parts[i + 1:])
    assert worst < 1e-9 * before / len(parts)
