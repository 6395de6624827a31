"""bin/freecad-cone: the command line.

Parsing needs no FreeCAD (so ``--help`` works anywhere); each subcommand imports the
document layer when it runs, inside FreeCAD's Python. Bad input is a one-line message on
stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

from . import __version__
from .errors import ModelError

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit code 2 (argparse's default prints usage too)
        raise ModelError(f"{message} (see '{self.prog} --help')")


def _load(path: str, assembly: str | None, with_brep: bool = False):
    from .fc.document import open_document
    from .fc.reader import read_assembly

    doc = open_document(path)
    return doc, read_assembly(doc, assembly, with_brep=with_brep)


def _fmt_vec(v) -> str:
    return "(" + ", ".join(f"{x:.3f}" for x in v) + ")"


def format_info(m, cone_joints=()) -> str:
    """The text of ``info``: the model's parts, joints and grounded parts, and the cone joints a
    design recorded on them (:func:`freecad_cone.fc.cone_joints.assembly_cone_joints`)."""
    lines = [
        f"Assembly '{m.label}' ({m.name}): {len(m.parts)} parts, {len(m.joints)} joints, "
        f"{len(m.grounded)} grounded"
    ]
    lines.append("Parts:")
    for p in m.parts.values():
        g = "  [grounded]" if p.name in m.grounded else ""
        lines.append(
            f"  {p.name:<16} {p.label:<16} {p.source:<14} volume {p.volume:12.3f} mm^3  "
            f"centroid {_fmt_vec(p.centroid)}  at {_fmt_vec(p.placement.t)}{g}"
        )
    lines.append("Joints:")
    for j in m.joints:
        state = "" if j.activated else "  (suppressed)"
        value = f"  distance {j.distance:g}" if j.type in ("Distance", "Angle") else ""
        lines.append(
            f"  {j.name:<16} {j.type:<13} {j.part1}.{j.ref1.element or '*'} ({j.ref1.kind}) -- "
            f"{j.part2}.{j.ref2.element or '*'} ({j.ref2.kind}){value}{state}"
        )
    lines.append("Grounded: " + (", ".join(m.grounded) if m.grounded else "none"))
    for w in m.warnings:
        lines.append(f"Warning: {w}")
    return "\n".join(lines + _cone_joint_lines(cone_joints))


def _cone_joint_lines(joints) -> list[str]:
    lines = ["Cone joints:"] if joints else []
    for j in joints:
        real = j.get("realized") or {}
        bend = real.get("min_bend_radius")
        lines.append(f"  {' - '.join(j['labels'])}: {j.get('type', '?')}-type, u {_fmt_vec(j.get('u', []))}, "
                     f"cone {real.get('half_angle_deg', float('nan')):.2f} deg"
                     + ("" if bend is None else f", bend radius {bend:.3g} mm"))
    return lines


def cmd_info(args, out) -> int:
    from .fc.cone_joints import assembly_cone_joints

    doc, m = _load(args.file, args.assembly, with_brep=args.brep)
    joints = assembly_cone_joints(doc, m.name)
    if args.json:
        out.write(json.dumps({**m.to_dict(with_brep=args.brep), "cone_joints": joints}, indent=1,
                             default=_json_default) + "\n")
    else:
        out.write(format_info(m, joints) + "\n")
    return 0


def _json_default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)


def cmd_solve(args, out) -> int:
    import os

    from .fc.document import check_fcstd, open_document, save_as
    from .fc.solving import solve_document

    if args.in_place and args.out:
        raise ModelError("give --out or --in-place, not both")
    path = check_fcstd(args.file)
    if args.out and os.path.abspath(args.out) == path:
        raise ModelError("--out is the input file: use --in-place to change it")
    doc = open_document(path)
    result = solve_document(doc, args.assembly, write=True, merge=not args.no_merge)
    saved = None
    if args.in_place:
        saved = save_as(doc, path)
    elif args.out:
        saved = save_as(doc, args.out)
    if args.json:
        d = result.to_dict()
        d["saved"] = saved
        out.write(json.dumps(d, indent=1, default=_json_default) + "\n")
    else:
        out.write(result.summary() + "\n")
        out.write(f"time: {result.time_ms:.1f} ms (read + solve + write)\n")
        if saved:
            out.write(f"saved: {saved}\n")
    return 0


def cmd_dof(args, out) -> int:
    from .fc.document import open_document
    from .fc.solving import solve_document

    doc = open_document(args.file)
    result = solve_document(doc, args.assembly, write=False, merge=not args.no_merge)
    keys = ("status", "dof", "components", "part_dof", "redundant_joints", "conflicting_joints",
            "floating_parts", "unsupported_joints", "suppressed_joints", "limit_violations")
    d = {k: result.to_dict()[k] for k in keys}
    if args.json:
        out.write(json.dumps(d, indent=1, default=_json_default) + "\n")
    else:
        out.write(f"DOF {result.dof} ({result.status})\n")
        for part, k in result.part_dof.items():
            out.write(f"  {part:<20} {k}\n")
        for line in result.summary().splitlines()[2:]:
            out.write(line + "\n")
    return 0


def _floats(text: str, n: int, what: str) -> tuple:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != n:
        raise ModelError(f"{what} must be {n} comma-separated numbers, got '{text}'")
    return values


def _names(text: str | None, model, what: str):
    from .model import parse_part_names  # not at the top: --help runs without numpy

    if text is None:
        return None
    return parse_part_names(text, {p.name: p.label for p in model.parts.values()}, what, model.name)


_PLANAR = {"auto": "auto", "yes": True, "no": False}  # --planar: analyse_stability's planar


def cmd_stability(args, out) -> int:
    from .motion import analyse_stability
    from .motion.analysis import PlanarUnavailable

    _, model = _load(args.file, args.assembly, with_brep=True)
    key = _names(args.key, model, "--key")
    planar = _PLANAR[args.planar]
    try:
        result = analyse_stability(
            model, alpha_deg=args.alpha, sequence=_names(args.sequence, model, "--sequence"), tilt=args.tilt,
            tilt_axis=_floats(args.tilt_axis, 3, "--tilt-axis") if args.tilt_axis else None,
            friction=args.friction, key=key[0] if key else None, support_free=args.support_free, planar=planar,
        )
    except PlanarUnavailable as e:
        raise ModelError(f"--planar yes: {e.reason}; use --planar auto or no") from None
    if args.json:
        out.write(json.dumps(result.to_dict(), indent=1, default=_json_default) + "\n")
    else:
        out.write(result.summary() + "\n")
    return 0


def _interval(lo, hi, lo_open: bool, hi_open: bool) -> str:
    """'(0, 90)', '>= 1', ... for the messages."""
    if hi is None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def _number(what: str, lo=None, hi=None, lo_open=False, hi_open=False, integer=False, none_words=(),
            unitless=False):
    """An argparse type: a finite number (a whole one if ``integer``) in the given range, or None
    for one of ``none_words``. ``what`` is the unit ("a number of mm"), or with ``unitless`` the
    quantity itself ("a non-negative friction coefficient"). Bad values raise ArgumentTypeError,
    which argparse prints as "argument --OPTION: MESSAGE" (any other exception would become its
    generic "invalid ... value")."""
    kind = "a whole number" if integer else "a number"
    rng = _interval(lo, hi, lo_open, hi_open) if lo is not None else ""
    if lo == 0 and not lo_open and hi is None:
        allowed = f"a non-negative {what}" if unitless else f"a non-negative {kind[2:]} of {what}"
    elif hi is not None:
        allowed = f"{kind} of {what} in {rng}"
    else:
        allowed = f"{kind} of {what} {rng}".rstrip()
    if none_words:
        allowed += f", or '{none_words[0]}'"

    def parse(text: str):
        if text.strip().lower() in none_words:
            return None
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not {kind}: give {allowed}") from None
        ok = math.isfinite(value)
        if ok and lo is not None:
            ok = value > lo if lo_open else value >= lo
        if ok and hi is not None:
            ok = value < hi if hi_open else value <= hi
        if not ok:
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text}")
        return value

    parse.__name__ = what  # argparse names the type in some of its own messages
    return parse


_alpha = _number("degrees", 0, 90, lo_open=True, hi_open=True, none_words=("none", "off", "-"))
_lateral = _number("degrees", 0, 90, lo_open=True, hi_open=True)
_iterations = _number("iterations", 1, integer=True)
_min_radius = _number("mm", 0)
_clearance = _number("mm", 0)
_friction = _number("friction coefficient", 0, unitless=True)


def _existing_ancestor(full: str) -> str:
    """The nearest of ``full``'s folders (or itself) that exists."""
    while not os.path.lexists(full) and os.path.dirname(full) != full:
        full = os.path.dirname(full)
    return full


def _missing_folder(folder: str) -> str:
    """Why ``folder`` (which is not an existing folder) cannot be written into."""
    found = _existing_ancestor(folder)
    if found != folder and os.path.isdir(found):
        return f"folder '{folder}' does not exist"
    return f"'{found}' is a file, not a folder"


def check_design_outputs(out: str | None, step_dir: str | None) -> None:
    """--out and --step-dir of ``design``, checked before anything is designed or written:
    ModelError saying what is wrong. --step-dir (and missing folders above it) is created later;
    --out must be an .FCStd file name in an existing folder (or in the --step-dir to be created)."""
    created = set()
    if step_dir:
        full = os.path.abspath(step_dir)
        if os.path.lexists(full):
            if not os.path.isdir(full):
                raise ModelError(f"--step-dir {step_dir}: exists and is not a folder")
            if not os.access(full, os.W_OK | os.X_OK):
                raise ModelError(f"--step-dir {step_dir}: folder is not writable")
        else:
            found = _existing_ancestor(full)
            if not os.path.isdir(found):
                raise ModelError(f"--step-dir {step_dir}: '{found}' is a file, not a folder")
            if not os.access(found, os.W_OK | os.X_OK):
                raise ModelError(f"--step-dir {step_dir}: cannot create it, folder '{found}' is not writable")
            while full != found:
                created.add(full)
                full = os.path.dirname(full)
    if out:
        full = os.path.abspath(out)
        if os.path.isdir(full):
            raise ModelError(f"--out {out}: is a folder; give the document to write (a name ending in .FCStd)")
        if not full.lower().endswith(".fcstd"):
            raise ModelError(f"--out {out}: the name must end in .FCStd (FreeCAD would write "
                             f"'{os.path.basename(full)}.FCStd' instead)")
        folder = os.path.dirname(full)
        if folder in created:
            return
        if not os.path.isdir(folder):
            raise ModelError(f"--out {out}: {_missing_folder(folder)}")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise ModelError(f"--out {out}: folder '{folder}' is not writable")
        if os.path.lexists(full) and not (os.path.isfile(full) and os.access(full, os.W_OK)):
            raise ModelError(f"--out {out}: exists and is not a writable file")


def _progress_lines(err):
    """design_assembly's progress as lines on stderr, each with the seconds since the start."""
    import time

    t0 = time.perf_counter()

    def step(message: str) -> None:
        err.write(f"[{time.perf_counter() - t0:7.1f} s] {message}\n")
        err.flush()

    return step


def cmd_design(args, out) -> int:
    from .design.pipeline import design_assembly

    check_design_outputs(args.out, args.step_dir)  # before the design, which can take minutes
    doc, model = _load(args.file, args.assembly, with_brep=True)
    result = design_assembly(
        model, alpha_deg=args.alpha, joint_type=args.joint_type, sequence=_names(args.sequence, model, "--sequence"),
        lateral_deg=args.lateral, support_free=args.support_free, max_iterations=args.iterations,
        min_radius=args.min_radius, key=(_names(args.key, model, "--key") or [None])[0],
        mortise_tenon=args.mortise_tenon, progress=_progress_lines(args.err) if args.progress else None)
    d = result.to_dict()
    if args.out or args.step_dir:
        from .fc.cone_joints import write_cone_joints

        d["document"] = write_cone_joints(doc, doc.getObject(model.name), result)
    if args.step_dir:  # the designed document's parts, as export-step writes them
        from .fc.cone_joints import export_step

        os.makedirs(args.step_dir, exist_ok=True)
        d["step"] = export_step(doc, args.step_dir, model.name)
        d["step_files"] = {label: f["path"] for label, f in d["step"]["files"].items()}
    if args.out:
        from .fc.document import save_as

        save_as(doc, args.out)
        d["saved"] = args.out
    if args.json:
        out.write(json.dumps(d, indent=1, default=_json_default) + "\n")
    else:
        out.write(result.summary() + "\n")
        if "document" in d:
            from .fc.cone_joints import format_written

            out.write("".join(line + "\n" for line in format_written(d["document"])))
        if args.step_dir:
            from .fc.cone_joints import format_export

            out.write(format_export(d["step"]) + "\n")
        if args.out:
            out.write(f"saved {args.out}\n")
    return 3 if args.strict and d["unmet_goals"] else 0


def format_rigidity(d: dict) -> str:
    lines = [
        f"rigid: {d['rigid']}   lambda1 (paper's Rayleigh quotient, N/mm): {d['lambda1']:.4g}   "
        f"lambda1_mass (1/s^2): {d.get('lambda1_mass', 0):.4g}",
        f"lambda1_substructure: {d['lambda1_substructure']:.4g}   nodes: {d['n_nodes']}   "
        f"mechanism modes: {len(d['zero_modes'])}   trivial modes: {d['trivial_modes']}   "
        f"rigid-body modes: {d['rigid_body_modes']}",
    ]
    if d.get("moving_parts"):
        lines.append("moving parts: " + ", ".join(d["moving_parts"]))
    for s in d.get("suggestions", []):
        lines.append(f"suggestion: {s}")
    for c in d.get("contacts", []):
        lines.append(f"contact: {c['parts'][0]}–{c['parts'][1]} ({c['kind']}, {c['area']:.4g} mm², "
                     f"{c['springs']} springs)")
    opt = d.get("optimization")
    if opt:
        for nb in opt.get("not_bars", []):
            lines.append(f"optimize: part {nb['part']} is not a bar: {nb['reason']}")
        if "lambda1_before" in opt:
            lines.append(f"optimize: lambda1 {opt['lambda1_before']:.4g} -> {opt['lambda1_after']:.4g}")
        if "error" in opt:
            lines.append(f"optimize: {opt['error']}")
    lines.append("time: " + ", ".join(f"{k} {v:.2f} s" for k, v in d["time_s"].items()))
    return "\n".join(lines)


def cmd_rigidity(args, out) -> int:
    from .rigidity import analyse_rigidity

    _, model = _load(args.file, args.assembly, with_brep=True)
    result = analyse_rigidity(model, modes=args.modes, suggest=args.suggest, optimize=args.optimize,
                              element_size=args.element_size, contacts=args.contacts,
                              contact_stiffness=args.contact_stiffness)
    d = result.to_dict()
    out.write((json.dumps(d, indent=1, default=_json_default) if args.json else format_rigidity(d)) + "\n")
    return 0


def cmd_export_step(args, out) -> int:
    from .fc.cone_joints import export_step, format_export
    from .fc.document import open_document

    d = export_step(open_document(args.file), args.outdir, args.assembly, clearance=args.clearance)
    for w in d["warnings"]:
        args.err.write(f"freecad-cone: warning: {w}\n")
    out.write((json.dumps(d, indent=1, default=_json_default) if args.json else format_export(d)) + "\n")
    return 0


_EXIT_STATUS = ("exit status: 0 the command ran (for design, the summary or JSON says whether the goals were "
                "met); 3 with --strict, the design ran but missed a goal (its outputs are still written); "
                "2 bad input, with a one-line message; 1 internal error")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="freecad-cone",
        description="Assemblies that go together easily and then stay put: incremental mate "
        "solving, cone-joint design and worst-case rigidity for FreeCAD 1.x assemblies.",
    )
    p.add_argument("--version", action="version", version=f"freecad-cone {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    info = sub.add_parser("info", help="list the parts, joints and grounded parts of an assembly")
    info.add_argument("file", metavar="FILE.FCStd")
    info.add_argument("--assembly", metavar="NAME", help="assembly object name or label (when there are several)")
    info.add_argument("--json", action="store_true", help="print JSON")
    info.add_argument("--brep", action="store_true", help="include each part's shape as BREP text in --json")
    info.set_defaults(func=cmd_info)

    solve = sub.add_parser("solve", help="solve the joints incrementally and write the placements")
    solve.add_argument("file", metavar="FILE.FCStd")
    solve.add_argument("--assembly", metavar="NAME")
    solve.add_argument("--out", metavar="SOLVED.FCStd", help="save the solved document here")
    solve.add_argument("--in-place", action="store_true", help="overwrite FILE (otherwise it is never changed)")
    solve.add_argument("--json", action="store_true")
    solve.add_argument("--no-merge", action="store_true", help="do not merge parallel joints (the paper's baseline)")
    solve.set_defaults(func=cmd_solve)

    dof = sub.add_parser("dof", help="degrees of freedom, redundant and conflicting joints, without moving anything")
    dof.add_argument("file", metavar="FILE.FCStd")
    dof.add_argument("--assembly", metavar="NAME")
    dof.add_argument("--json", action="store_true")
    dof.add_argument("--no-merge", action="store_true")
    dof.set_defaults(func=cmd_dof)

    st = sub.add_parser("stability", help="contacts, equilibrium, assemblability, tilt and interlocking (MOCCA)")
    st.add_argument("file", metavar="FILE.FCStd")
    st.add_argument("--assembly", metavar="NAME")
    st.add_argument("--alpha", type=_alpha, default=5.0, metavar="DEG",
                    help="disassembly cone half-angle each part must have, in (0, 90) degrees (default 5; "
                         "'none': removable along some direction)")
    st.add_argument("--sequence", metavar="A,B,C",
                    help="assembly order (default: grounded parts, then the parts' order); parts left out go in "
                         "after the listed ones, grounded ones before them")
    st.add_argument("--tilt", action="store_true", help="smallest tilt (over azimuths) that breaks equilibrium")
    st.add_argument("--tilt-axis", metavar="X,Y,Z", help="tilt about this axis only")
    st.add_argument("--friction", type=_friction, metavar="MU",
                    help="Coulomb friction coefficient, >= 0 (default none)")
    st.add_argument("--key", metavar="PART", help="test single-key interlocking with this key part")
    st.add_argument("--support-free", action="store_true", help="every stage of the sequence in equilibrium?")
    st.add_argument("--planar", choices=tuple(_PLANAR), default="auto",
                    help="3 DOF per part in the plane of prisms along one axis: auto (default) when the parts "
                    "are such prisms, gravity is in their plane and any tilt is about their axis (in 3D every "
                    "prism is free to slide along its axis), yes (error if not possible), no (always 3D)")
    st.add_argument("--json", action="store_true")
    st.set_defaults(func=cmd_stability)

    ds = sub.add_parser("design", help="design cone joints: stable and assemblable (MOCCA §5-6)", epilog=_EXIT_STATUS)
    ds.add_argument("file", metavar="FILE.FCStd")
    ds.add_argument("--assembly", metavar="NAME")
    ds.add_argument("--alpha", type=_alpha, default=5.0, metavar="DEG",
                    help="removal cone half-angle every part must keep, in (0, 90) degrees (default 5; "
                         "'none': no assemblability goal)")
    ds.add_argument("--joint-type", choices=("n", "z", "auto"), default="auto",
                    help="n: one bump; z: a bump and a hollow (in 3D a ridge and a valley); auto: n, "
                         "then z where n does not hold, then a free-form s-type spline where neither "
                         "carries the load (2D; in 3D auto is n)")
    ds.add_argument("--sequence", metavar="A,B,C",
                    help="assembly order (default: grounded parts, then the parts' order); parts left out go "
                         "in after the listed ones (before the --key), grounded ones before them")
    ds.add_argument("--lateral", type=_lateral, metavar="DEG",
                    help="also stand when tilted by DEG in any direction, in (0, 90) degrees")
    ds.add_argument("--support-free", action="store_true", help="every stage of the sequence in equilibrium")
    ds.add_argument("--mortise-tenon", action="store_true",
                    help="build each joint as its tilted mortise-and-tenon variant "
                         "(MOCCA Fig. 16d; 3D: a block over the patch)")
    ds.add_argument("--key", metavar="PART", help="design for single-key interlocking with this key (goes in last)")
    ds.add_argument("--strict", action="store_true",
                    help="exit with status 3 when the design misses a goal (for scripts)")
    ds.add_argument("--iterations", type=_iterations, default=4, metavar="N",
                    help="kinematic/geometric iterations, >= 1 (default 4)")
    ds.add_argument("--min-radius", type=_min_radius, default=0.0, metavar="MM",
                    help="smallest bend radius of a 2D joint, >= 0 (tool radius; keep it above a later --clearance; "
                         "3D patches are not bounded)")
    ds.add_argument("--out", metavar="OUT.FCStd",
                    help="save the document with the ConeJoints group here (a name ending in .FCStd, in an "
                         "existing folder)")
    ds.add_argument("--step-dir", metavar="DIR", help="write the designed parts here as export-step does (one STEP "
                    "file per part, in its own coordinates, named by label, and assembly.step; created if missing)")
    ds.add_argument("--progress", action="store_true", help="print each step of the design to stderr as it goes")
    ds.add_argument("--json", action="store_true",
                    help="print the result as JSON (verdicts before/after, joints, energy history, files)")
    ds.set_defaults(func=cmd_design)

    rg = sub.add_parser("rigidity", help="worst-case rigidity, worst load, mechanisms, reinforcement")
    rg.add_argument("file", metavar="FILE.FCStd")
    rg.add_argument("--assembly", metavar="NAME")
    rg.add_argument("--modes", type=int, default=4, metavar="K")
    rg.add_argument("--suggest", type=int, default=0, metavar="N", help="propose N reinforcing bars")
    rg.add_argument("--optimize", action="store_true", help="optimise a linkage's joint positions (§5.1)")
    rg.add_argument("--element-size", type=float, metavar="MM")
    rg.add_argument("--contacts", action=argparse.BooleanOptionalAction, default=True,
                    help="springs at contacts between parts not joined by a joint (default: on)")
    rg.add_argument("--contact-stiffness", type=float, metavar="N/MM3",
                    help="normal contact stiffness per contact area (default: E/h of the parts)")
    rg.add_argument("--json", action="store_true")
    rg.set_defaults(func=cmd_rigidity)

    ex = sub.add_parser("export-step", help="one STEP file per part and one for the assembly (mm, by label)",
                        epilog=_EXIT_STATUS)
    ex.add_argument("file", metavar="FILE.FCStd")
    ex.add_argument("outdir", metavar="OUTDIR", help="folder for the files (created if its parent exists)")
    ex.add_argument("--assembly", metavar="NAME")
    ex.add_argument("--clearance", type=_clearance, default=0.0, metavar="MM",
                    help="inset one side of every cone joint (from a ConeJoints group) by this gap, >= 0 "
                         "(a warning if there is no cone joint)")
    ex.add_argument("--json", action="store_true",
                    help="print the files, volumes, joined pairs and warnings as JSON")
    ex.set_defaults(func=cmd_export_step)
    return p


def main(argv=None, out=None, err=None) -> int:
    out = out or sys.stdout
    err = err or sys.stderr
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        args.err = err
        if not getattr(args, "func", None):
            parser.print_help(out)
            return 0 if not argv else EXIT_BAD_INPUT
        return int(args.func(args, out) or 0)
    except ModelError as e:
        err.write(f"freecad-cone: {e}\n")
        return EXIT_BAD_INPUT
