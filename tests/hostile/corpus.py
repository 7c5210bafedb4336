"""Generate the hostile-input corpus: >= 800 distinct inputs over every category of issue 13.

Each case is a JSON-able dict:

- ``id`` (unique), ``cat`` (category, counted in tests/README.md), ``owner`` (the helper whose
  files must handle it: reliability, core-format, core-numerics, planning);
- ``kind``: ``api`` (a Python expression ``code`` evaluated in the child), ``cli`` (``argv`` run
  through ``pkm.cli.main.main`` in the child), ``load`` (``files`` written, ``code`` loads them),
  ``script`` (Python source run in its own process; it must print ``OK`` last and exit 0);
- ``expect``: ``error`` (a PkmError / a one-line CLI error is required) or ``any`` (success is
  allowed too, then the result is validated by ``check``);
- ``files``: files (text) or folders (None) created in the case's work folder ``W`` first; they
  must be unchanged afterwards (a successful writing command may add files, never change them);
- ``isolate``: run in a process of its own (a crash or a hang is the point);
- ``timeout``: seconds.

Deterministic: the same corpus on every run (seeded RNG).
"""

from __future__ import annotations

import hashlib
import json
import random
import xml.etree.ElementTree as ET
from pathlib import Path

__all__ = ["generate", "counts"]

ROOT = Path(__file__).resolve().parents[2]
URDF = (ROOT / "urdf" / "assisted_pkm.urdf").read_text()
SIDECAR = (ROOT / "urdf" / "assisted_pkm.closures.yaml").read_text()
FIVEBAR = (ROOT / "urdf" / "fivebar.urdf").read_text()
FIVEBAR_SC = (ROOT / "urdf" / "fivebar.closures.yaml").read_text()

#: scalar values that are never a valid number (must be refused)
BAD = [
    "None",
    "float('nan')",
    "float('inf')",
    "-float('inf')",
    "'abc'",
    "''",
    "1+2j",
    "complex(0.5, 0)",
    "[0.5]",
    "[[0.5]]",
    "np.ones((2, 2))",
    "{}",
    "object()",
    "b'1'",
    "10**400",
    "np.float64('nan')",
    "np.array([np.nan])",
    "'0.5'",
    "True",
]
#: values that may be valid for some slots (success allowed, then validated)
MAYBE = ["-0.0", "0", "np.float32(0.5)", "np.array(0.5)", "np.int64(1)", "1e-300", "-1", "1e300", "2**63"]

GOOD_RHO = "[0.8, 0.9, 0.1]"


def _c(cat, owner, kind, expect="error", **kw):
    return {"cat": cat, "owner": owner, "kind": kind, "expect": expect, **kw}


# -- API argument types -------------------------------------------------------------------------------
def _api_cases():
    out = []
    slots = [  # (template with {v}, owner, check on success)
        ("pkm.Design(gamma1={v})", "reliability", "design"),
        ("pkm.Design(theta1={v})", "reliability", "design"),
        ("pkm.Design(length={v})", "reliability", "design"),
        ("pkm.Design(rho_limits={v})", "reliability", "design"),
        ("pkm.Design(rho_limits=((0, 1), ({v}, 1), (-1, 1)))", "reliability", "design"),
        ("pkm.Design(table={v})", "reliability", "design", {"True"}),
        ("pkm.Design.from_degrees({v}, 45)", "reliability", "design"),
        ("pkm.Design.from_degrees(45, {v})", "reliability", "design"),
        ("pkm.Design.from_degrees(45, 45, {v})", "reliability", "design"),
        ("pkm.paper.batch.kappa_map({v})", "reliability", "kmap"),
        ("pkm.paper.batch.kappa_map(5, gamma1_deg={v})", "reliability", "kmap"),
        ("pkm.paper.batch.kappa_map(5, length={v})", "reliability", "kmap"),
        ("pkm.paper.batch.kappa_map(5, limits={v})", "reliability", "kmap", {"None"}),
        ("pkm.J_op({v}, 0.5, 0.6)", "reliability", "finite", {"[0.5]", "[[0.5]]", "np.ones((2, 2))"}),
        ("pkm.J_op(0.7, {v}, 0.6)", "reliability", "finite", {"[0.5]", "[[0.5]]", "np.ones((2, 2))"}),
        ("pkm.A_op(0.5, {v})", "reliability", "finite", {"[0.5]", "[[0.5]]", "np.ones((2, 2))"}),
        ("pkm.B_op(0.7, 0.5, {v})", "reliability", "finite", {"[0.5]", "[[0.5]]", "np.ones((2, 2))"}),
        ("pkm.kappa({v})", "reliability", "finite", {"[[0.5]]", "np.ones((2, 2))"}),
        ("pkm.K_matrix({v})", "reliability", "finite", {"[[0.5]]", "np.ones((2, 2))"}),
        ("pkm.reproduction.cases.case({v})", "reliability", None),
        ("pkm.describe.export.export_urdf(D, {v})", "reliability", None, {"'abc'", "'0.5'"}),
        ("pkm.describe.export.export_urdf(D, W / 'o', name={v})", "reliability", None, {"None", "'abc'"}),
        ("pkm.describe.export.export_mjcf({v}, W / 'o')", "reliability", None),
        ("pkm.reproduction.reproduce.reproduce(W / 'o', cell={v}, progress=False)", "reliability", None),
        ("pkm.reproduction.reproduce.reproduce(W / 'o', map_resolution={v}, progress=False)", "reliability", None),
        ("pkm.reproduction.reproduce.reproduce(W / 'o', design={v}, progress=False)", "reliability", None, {"None"}),
        ("R.forward({v})", "core-numerics", "closes"),
        ("R.forward([{v}, 0.9, 0.1])", "core-numerics", "closes"),
        ("R.forward([0.8, 0.9, 0.1], max_iter={v})", "core-numerics", "closes"),
        ("R.forward([0.8, 0.9, 0.1], tol={v})", "core-numerics", "closes"),
        ("R.forward([0.8, 0.9, 0.1], seed={v})", "core-numerics", "closes", {"None"}),
        ("R.jacobian(Q, frame={v})", "core-numerics", "finite", {"None"}),  # None: the robot's default task
        ("R.jacobian(Q, reference={v})", "core-numerics", "finite", {"None"}),
        ("R.jacobian(Q, rows={v})", "core-numerics", "finite", {"None"}),
        ("R.jacobian({v})", "core-numerics", "finite"),
        ("R.frame_position(Q, {v})", "core-numerics", "finite", {"None"}),
        ("R.frame_position({v})", "core-numerics", "finite"),
        ("pkm.reproduction.report_jacobian.jacobian_report(D, {v})", "core-numerics", None),
        ("pkm.reproduction.report_jacobian.jacobian_report(D, [0.8, 0.9, 0.1], {v})", "reliability", None),
        ("pkm.paper.batch.forward_points(D, {v})", "reliability", None, {"np.ones((2, 2))"}),
        ("pkm.paper.batch.generic_jacobians(R, {v})", "core-numerics", "finite"),
        ("pkm.load('assisted_pkm', package_dirs={v})", "core-format", "robot", {"None"}),
        ("pkm.load({v})", "core-format", "robot"),
        ("pkm.planning.toolpath.parse_gcode({v})", "planning", "path"),
        ("pkm.planning.toolpath.from_description({v})", "planning", "path"),
        ("pkm.planning.planner.plan(D, LINE, 'fixed', feed_m_s={v})", "planning", "plan"),
        ("pkm.planning.planner.plan(D, LINE, 'fixed', feed={v})", "planning", "plan"),  # 0.1.0's name, deprecated
        ("pkm.planning.planner.plan(D, LINE, 'fixed', dt={v})", "planning", "plan"),
        ("pkm.planning.planner.plan(D, LINE, 'optimal', levels={v})", "planning", "plan", {"None"}),  # None: 801
        ("pkm.planning.planner.plan(D, LINE, {v})", "planning", "plan"),
    ]
    skip = {"pkm.reproduction.reproduce.reproduce(W / 'o', design=None, progress=False)"}  # valid and slow
    for tpl, owner, check, *valid in slots:
        valid = valid[0] if valid else set()
        for v in BAD:
            code = tpl.format(v=v)
            if code in skip:
                continue
            if v in valid:
                out.append(_c("api_types", owner, "api", "any", code=code, check=check))
            else:
                out.append(_c("api_types", owner, "api", "error", code=code))
        for v in MAYBE:
            out.append(_c("api_types", owner, "api", "any", code=tpl.format(v=v), check=check))
    return out


# -- issue-13 reproductions, by category ------------------------------------------------------------------
def _chain(n: int, joint: str = "fixed") -> str:
    links = "".join(f'<link name="l{i}"/>' for i in range(n + 1))
    lim = '<limit lower="-1" upper="1" effort="1" velocity="1"/>' if joint != "fixed" else ""
    joints = "".join(
        f'<joint name="j{i}" type="{joint}"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<axis xyz="0 0 1"/>{lim}</joint>'
        for i in range(n)
    )
    return f'<robot name="chain">{links}{joints}</robot>'


def _mjcf(pos: str = "0 0 0", mass: str = "1") -> str:
    return (
        f'<mujoco model="m"><worldbody><body name="b" pos="{pos}"><joint name="q1" type="slide" axis="1 0 0" '
        f'range="-1 1"/><geom type="sphere" size="0.1" mass="{mass}"/></body></worldbody></mujoco>'
    )


def _issue_cases():
    out = []
    # crashes (one process each)
    out.append(
        _c(
            "crash",
            "core-format",
            "load",
            "any",
            isolate=True,
            timeout=30,
            check="robot",
            files={"c.urdf": _chain(5000)},
            code="pkm.load(W / 'c.urdf')",
        )
    )
    out.append(
        _c(
            "crash",
            "core-numerics",
            "load",
            "any",
            isolate=True,
            timeout=30,
            check="finite",
            files={"r.urdf": '<robot name="r"><link name="a"/></robot>'},
            code="(lambda r: r.jacobian(r.forward([]), frame='a', reference='world'))(pkm.load(W / 'r.urdf'))",
        )
    )
    out.append(
        _c(
            "crash",
            "core-format",
            "load",
            "any",
            isolate=True,
            timeout=30,
            check="robot",
            files={"c.urdf": _chain(20000)},
            code="pkm.load(W / 'c.urdf')",
        )
    )
    # memory
    out.append(
        _c(
            "memory",
            "core-format",
            "load",
            "any",
            isolate=True,
            timeout=30,
            check="robot",
            files={"c.urdf": _chain(500, "revolute")},
            code="pkm.load(W / 'c.urdf')",
        )
    )
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, "
        f"*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}]\n"
        for i in range(8)
    )
    bomb += "polyline: *i\n"
    out.append(
        _c(
            "memory",
            "planning",
            "cli",
            "error",
            isolate=True,
            timeout=15,
            files={"p.yaml": bomb},
            argv=["plan", "{W}/p.yaml", "--out", "{W}/o"],
        )
    )
    out.append(
        _c(
            "memory",
            "planning",
            "api",
            "error",
            isolate=True,
            timeout=15,
            files={"p.yaml": bomb},
            code="pkm.planning.toolpath.from_description(yaml.safe_load((W / 'p.yaml').read_text()))",
        )
    )
    for argv in (["--dt", "1e-5"], ["--feed", "1e-6"], ["--dt", "1e-9", "--strategy", "fixed"]):
        out.append(
            _c(
                "memory",
                "planning",
                "cli",
                "any",
                isolate=True,
                timeout=20,
                files={"p.nc": "G1 X10 Y0 F600\n"},
                argv=["plan", "{W}/p.nc", *argv, "--out", "{W}/o", "--no-animation"],
            )
        )
    for v in ("10**5", "10**9", "2**40"):
        out.append(
            _c(
                "memory",
                "reliability",
                "api",
                "error",
                isolate=True,
                timeout=30,
                code=f"pkm.paper.batch.kappa_map(resolution={v})",
            )
        )
    out.append(
        _c(
            "memory",
            "reliability",
            "api",
            "error",
            isolate=True,
            timeout=30,
            code="pkm.J_op(np.zeros((100000, 1)), np.zeros((1, 100000)), 0.5)",
        )
    )
    # silent wrong answers
    for attr in ("pos", "mass"):
        for v in ("nan 0 0", "inf 0 0", "abc 0 0", "1 2", "1e309 0 0", "0x10 0 0", "- 0 0", "1,2,3"):
            val = v if attr == "pos" else v.replace(" 0 0", "")
            out.append(
                _c(
                    "silent_wrong",
                    "core-format",
                    "load",
                    "error",
                    files={"m.xml": _mjcf(**{attr: val})},
                    code="pkm.load(W / 'm.xml')",
                )
            )
    sc = SIDECAR.replace("name_mot: [rho1, rho2, rho3]", "name_mot: [rho1, universe, rho3]")
    out.append(
        _c(
            "silent_wrong",
            "core-format",
            "load",
            "error",
            files={"a.urdf": URDF, "a.closures.yaml": sc},
            code="pkm.load(W / 'a.urdf')",
        )
    )
    for bad in ("[rho1, rho1, rho3]", "[rho1, tool, rho3]", "[rho1, rho2, universe]", "[rho1, rho2, C_BC]"):
        sc = SIDECAR.replace("name_mot: [rho1, rho2, rho3]", f"name_mot: {bad}")
        out.append(
            _c(
                "silent_wrong",
                "core-format",
                "load",
                "error",
                files={"a.urdf": URDF, "a.closures.yaml": sc},
                code="pkm.load(W / 'a.urdf')",
            )
        )
    mimic = _chain(2, "revolute").replace(
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>',
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
        '<mimic joint="j0" multiplier="2"/></joint></robot>',
    )
    out.append(
        _c(
            "silent_wrong",
            "core-format",
            "load",
            "any",
            files={"m.urdf": mimic},
            check="no_mimic_actuator",
            code="pkm.load(W / 'm.urdf')",
        )
    )
    for m in ("nan", "inf", "-inf", "1e400"):
        u = URDF.replace('<mass value="', f'<mass value="{m}" old="', 1)
        out.append(
            _c(
                "silent_wrong",
                "core-format",
                "load",
                "error",
                files={"a.urdf": u, "a.closures.yaml": SIDECAR},
                code="pkm.load(W / 'a.urdf')",
            )
        )
    for v in ("complex(0.8, 1)", "np.array([0.8, 0.9, 0.1]) + 1j", "[0.8 + 0j, 0.9, 0.1]"):
        out.append(_c("silent_wrong", "core-numerics", "api", "error", code=f"R.forward({v})"))
        out.append(
            _c(
                "silent_wrong",
                "core-numerics",
                "api",
                "error",
                code=f"R.jacobian(np.asarray(Q) + 0j * {v!s:.1}1)"
                if False
                else "R.jacobian(np.asarray(Q, complex) + 1e-3j)",
            )
        )
    for g in (
        "G1 X1e400 Y0",
        "G1 X0 Y-1e999",
        "G2 X1 Y0 I0 J0",
        "G2 X0 Y0 R0",
        "G2 X1 Y1 R1 I1 J0",
        "G3 X1 Y1 R0.5 I0.5",
        "G2 X1 Y0 I1e400 J0",
        "G1 X" + "9" * 400,
    ):
        out.append(_c("silent_wrong", "planning", "api", "error", code=f"pkm.planning.toolpath.parse_gcode({g!r})"))
    # tracebacks instead of a message (CLI)
    for argv in (
        ["jacobian", "--rho", "1", "1", "0", "--length", "1e200"],
        ["jacobian", "--rho", "1e200", "1", "0"],
        ["jacobian", "--rho", "1", "1", "0", "--gamma1", "1e308"],
        ["jacobian", "--rho", "1", "1", "0", "--theta1", "1e300"],
        ["urdf", "--length", "1e200", "--out", "{W}/o"],
        ["mjcf", "--rho1-limits", "0", "1e300", "--out", "{W}/o"],
        ["reproduce", "--length", "1e-300", "--out", "{W}/o"],
    ):
        out.append(_c("traceback", "reliability", "cli", "error", argv=argv))
    descs = {
        "feed_string": "feed: 1e-2\npolyline: [[0, 0], [0.01, 0]]\n",
        "line3": "segments:\n- line: [[0, 0], [0.01, 0], [0.02, 0]]\n",
        "polyline5": "polyline: 5\n",
        "arc_inf": "segments:\n- arc: {center: [0, 0], radius: 0.01, start: 0, end: .inf}\n",
        "arc_nan": "segments:\n- arc: {center: [0, 0], radius: 0.01, start: .nan, end: 1}\n",
        "deep": "polyline: " + "[" * 5000 + "]" * 5000 + "\n",
        "deep_map": "polyline: [" + "{a: " * 3000 + "1" + "}" * 3000 + "]\n",
        "radius_str": "segments:\n- circle: {center: [0, 0], radius: abc}\n",
        "center3": "segments:\n- circle: {center: [0, 0, 0], radius: 0.01}\n",
        "feed_neg": "feed: -1\npolyline: [[0, 0], [0.01, 0]]\n",
        "feed_zero": "feed: 0\npolyline: [[0, 0], [0.01, 0]]\n",
        "pt_str": "polyline: [[a, b], [0, 0]]\n",
        "pt_inf": "polyline: [[.inf, 0], [0, 0]]\n",
        "empty": "",
        "null": "null\n",
        "list_of_str": "- a\n- b\n",
        "binary": "\x00\x01\x02",
        "segments_map": "segments: {line: 1}\n",
        "ccw_str": "segments:\n- arc: {center: [0,0], radius: 0.01, end: 1, ccw: maybe}\n",
    }
    for name, text in descs.items():
        out.append(
            _c(
                "traceback",
                "planning",
                "cli",
                "any",
                files={f"{name}.yaml": text},
                argv=["plan", f"{{W}}/{name}.yaml", "--strategy", "fixed", "--no-animation", "--out", "{W}/o"],
                timeout=60,
            )
        )
    out.append(_c("traceback", "reliability", "script", "error", isolate=True, timeout=30, script="ctrl_c_reproduce"))
    out.append(
        _c("traceback", "reliability", "script", "error", isolate=True, timeout=30, script="full_disk_reproduce")
    )
    out.append(_c("traceback", "reliability", "script", "error", isolate=True, timeout=30, script="full_disk_urdf"))
    # plain exceptions from the API
    one = (
        '<robot name="one"><link name="a"/><link name="b"/><joint name="p" type="prismatic"><parent link="a"/>'
        '<child link="b"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    for ref in ("world", "a"):
        out.append(
            _c(
                "plain_exception",
                "core-numerics",
                "load",
                "any",
                files={"one.urdf": one},
                check="matrix",
                code=f"(lambda r: r.jacobian(r.forward([0.1]), frame='b', reference={ref!r}, rows='x'))"
                "(pkm.load(W / 'one.urdf'))",
            )
        )
    for code in (
        "R.jacobian(Q, rows=['q'])",  # a list of names is a valid spelling; an unknown name is not
        "R.jacobian(Q, frame=['tool'])",
        "R.forward([0.8, 0.9, 0.1], max_iter=2.5)",
        "pkm.paper.batch.kappa_map('abc')",
        "pkm.paper.batch.kappa_map(float('nan'))",
        "pkm.paper.batch.kappa_map(None)",
        "pkm.Design(rho_limits=5)",
        "pkm.planning.planner.plan(D, LINE, 'optimal', levels=-3)",
        "pkm.load('assisted_pkm', package_dirs=5)",
        "R.jacobian(Q, reference=5)",
        "R.frame_position(Q, frame=5)",
        "pkm.reproduction.cases.case(2.5)",
    ):
        out.append(
            _c(
                "plain_exception",
                "reliability"
                if "kappa_map" in code or "Design" in code or "case(" in code
                else ("planning" if "plan(" in code else "core-numerics" if "R." in code else "core-format"),
                "api",
                "error",
                code=code,
            )
        )
    out.append(
        _c(
            "plain_exception",
            "core-format",
            "api",
            "any",
            check="robot",
            code="pkm.load('assisted_pkm', package_dirs='abc')",
        )
    )
    # ignored arguments
    for argv in (
        ["jacobian", "--case", "3", "--gamma1", "50"],
        ["jacobian", "--case", "1", "--length", "2"],
        ["jacobian", "--case", "2", "--rho3-limits", "-1", "1"],
        ["view", "--case", "3", "--gamma1", "50"],
        ["view", "--theta1", "10"],
        ["view", "--static", ""],
        ["view", "--force"],
        ["urdf", "--out", ""],
        ["mjcf", "--out", ""],
        ["reproduce", "--out", ""],
        ["reproduce", "--out", "  "],
        ["plan", "{W}/p.nc", "--out", ""],
    ):
        out.append(
            _c(
                "ignored_argument",
                "reliability" if argv[0] != "plan" else "planning",
                "cli",
                "error",
                argv=argv,
                files={"p.nc": "G1 X10 Y0\n"},
            )
        )
    out.append(
        _c(
            "ignored_argument",
            "planning",
            "cli",
            "error",
            files={"p.nc": "G1 X10 Y0\n"},
            timeout=60,
            argv=["plan", "{W}/p.nc", "--rho3-start", "nan", "--strategy", "optimal", "--out", "{W}/o"],
        )
    )
    out.append(
        _c(
            "ignored_argument",
            "planning",
            "cli",
            "error",
            files={"p.nc": "G1 X10 Y0\n"},
            timeout=60,
            argv=["plan", "{W}/p.nc", "--rho3-start", "inf", "--strategy", "optimal", "--out", "{W}/o"],
        )
    )
    return out


# -- MJCF that Pinocchio's parser misread (issue 18): now read by MuJoCo's compiler -----------------------------
_CHAIN = (
    '<joint name="h1" type="hinge" axis="0 1 0"/><geom size="0.05"/>'
    '<body name="b2" pos="0.3 0 0"><joint name="h2" type="hinge" axis="0 0 1" range="-30 30"/><geom size="0.05"/>'
    '<site name="tip" pos="0.2 0 0"/></body>'
)


def _mj(body: str, head: str = "", tail: str = "") -> str:
    return f'<mujoco model="m">{head}<worldbody>{body}</worldbody>{tail}</mujoco>'


def _mjcf_misread_cases():
    """Each loads, and every body and site is where MuJoCo's mj_kinematics puts it (check
    ``mujoco``), or MuJoCo's refusal is a ClosureSpecError."""
    unlimited = _CHAIN.replace("range", 'limited="false" range')
    ok = {
        "defaults": _mj(
            f'<body name="b1" childclass="c2">{_CHAIN}</body>',
            head='<default><geom size="0.01"/></default><default><default class="c2"><joint pos="0.02 0.01 0"/>'
            '</default></default><default><default class="c3"/></default>',
        ),
        "static_pos": _mj(f'<body name="root" pos="1 3 3"><body name="b1">{_CHAIN}</body></body>'),
        "second_top": _mj(f'<body name="b0" pos="0 0 1"/><body name="b1" pos="0.5 0 0">{_CHAIN}</body>'),
        "frame": _mj(f'<frame pos="0.1 0.2 0.3" euler="10 20 30"><body name="b1">{_CHAIN}</body></frame>'),
        "radian_limited": _mj(
            f'<body name="b1" euler="0.1 0.2 0.3">{unlimited}</body>',
            head='<compiler angle="radian"/>',
        ),
        "sites_of_second_body": _mj(
            f'<body name="b0" pos="0.5 0 0"><joint name="h0" type="hinge" axis="0 1 0"/><geom size="0.05"/>'
            f'<site name="s0" pos="-0.2 0 0"/></body><body name="b1">{_CHAIN}</body>',
            tail='<equality><connect site1="tip" site2="s0"/></equality><actuator><motor joint="h1"/></actuator>',
        ),
    }
    for orient in ('quat="0.8 0.2 0.5 0.2"', 'axisangle="1 1 0 60"', 'xyaxes="0 1 0 -1 0 1"', 'zaxis="0 1 1"'):
        ok[orient] = _mj(f'<body name="root" pos="1 3 3" {orient}><body name="b1">{_CHAIN}</body></body>')
    for seq in ("xyz", "ZYX", "zxz", "XYX"):
        ok[seq] = _mj(
            f'<body name="root" pos="1 3 3" euler="60 20 -30"><body name="b1">{_CHAIN}</body></body>',
            head=f'<compiler eulerseq="{seq}"/>',
        )
    out = [
        _c(
            "silent_wrong",
            "core-format",
            "load",
            "any",
            check="mujoco",
            files={"m.xml": t},
            code="pkm.load(W / 'm.xml')",
        )
        for t in ok.values()
    ]
    out.append(
        _c(
            "silent_wrong",
            "core-format",
            "load",
            "any",
            check="mujoco",
            files={
                "m.xml": _mj("", head='<include file="part.xml"/>'),
                "part.xml": _mj(f'<body name="b1">{_CHAIN}</body>'),
            },
            code="pkm.load(W / 'm.xml')",
        )
    )
    for inc in ("missing.xml", "m.xml", "/dev/zero"):
        out.append(
            _c(
                "silent_wrong",
                "core-format",
                "load",
                "error",
                files={"m.xml": _mj(f'<body name="b1">{_CHAIN}</body>', head=f'<include file="{inc}"/>')},
                code="pkm.load(W / 'm.xml')",
            )
        )
    tendon = (
        '<tendon><fixed name="t1"><joint joint="h1" coef="1"/></fixed><fixed name="t2"><joint joint="h2" coef="1"/>'
        '</fixed></tendon><equality><tendon tendon1="t1" tendon2="t2"/></equality>'
    )
    out.append(
        _c(
            "silent_wrong",
            "core-format",
            "load",
            "error",
            files={"m.xml": _mj(f'<body name="b1">{_CHAIN}</body>', tail=tendon)},
            code="pkm.load(W / 'm.xml')",
        )
    )
    return out


# -- lost files ------------------------------------------------------------------------------------------------
def _lost_file_cases():
    out = []
    writers = {
        "urdf": (["urdf", "--out", "{W}/o"], ["assisted_pkm.urdf", "assisted_pkm.closures.yaml", "package.xml"]),
        "urdf_sym": (["urdf", "--design", "symmetric", "--out", "{W}/o"], ["package.xml"]),
        "mjcf": (["mjcf", "--out", "{W}/o"], ["assisted_pkm.xml"]),
        "reproduce": (
            ["reproduce", "--quiet", "--out", "{W}/o"],
            ["report.json", "report.md", "case1.png", "kappa_o_map.png"],
        ),
        "plan": (["plan", "{W}/p.nc", "--strategy", "fixed", "--no-animation", "--out", "{W}/o"], ["summary.json"]),
    }
    for argv, names in writers.values():
        owner = "reliability"
        for n in names:
            for content in ("user's own data\n", ""):
                out.append(
                    _c(
                        "lost_files",
                        owner,
                        "cli",
                        "error",
                        argv=argv,
                        timeout=60,
                        files={"p.nc": "G1 X5 Y0 F600\n", f"o/{n}": content, "o/keep.txt": "k"},
                    )
                )
            out.append(
                _c(
                    "lost_files",
                    owner,
                    "cli",
                    "error",
                    argv=argv,
                    timeout=60,
                    files={"p.nc": "G1 X5 Y0 F600\n", f"o/{n}": None, f"o/{n}/inside.txt": "x"},
                )
            )
        # out is a file, or below a file
        out.append(
            _c(
                "lost_files",
                owner,
                "cli",
                "error",
                argv=[a.replace("{W}/o", "{W}/f") for a in argv],
                files={"p.nc": "G1 X5 Y0 F600\n", "f": "a file"},
                timeout=60,
            )
        )
        out.append(
            _c(
                "lost_files",
                owner,
                "cli",
                "error",
                argv=[a.replace("{W}/o", "{W}/f/sub") for a in argv],
                files={"p.nc": "G1 X5 Y0 F600\n", "f": "a file"},
                timeout=60,
            )
        )
        # a forged manifest does not grant replacement
        out.append(
            _c(
                "lost_files",
                owner,
                "cli",
                "error",
                argv=argv,
                timeout=60,
                files={
                    "p.nc": "G1 X5 Y0 F600\n",
                    f"o/{names[0]}": "mine",
                    "o/.pkm-outputs.json": json.dumps({"files": {names[0]: "0" * 64}}),
                },
            )
        )
    # a plan that fails leaves an earlier run's summary.json alone (planning's plan CLI, our staging)
    out.append(
        _c("lost_files", "planning", "script", "error", isolate=True, timeout=120, script="failed_plan_keeps_summary")
    )
    out.append(_c("lost_files", "reliability", "script", "error", isolate=True, timeout=120, script="rerun_and_force"))
    return out


# -- fuzzed descriptions -------------------------------------------------------------------------------------
JUNK = [
    "abc",
    "nan",
    "",
    "1e999",
    "-1",
    "0",
    "inf",
    "1 2",
    "-1e-300",
    "0x10",
    "\u00e9",
    "3.14159 0 0 0",
    "-nan",
    "1e308 1e308 1e308",
    "0 0 0 0 0 0 0",
]


def _mutate_xml(text: str, rng: random.Random) -> str:
    op = rng.choice(["value", "value", "delete", "truncate", "duplicate", "ctrl", "entity", "tag", "deep"])
    if op == "truncate":
        return text[: rng.randrange(1, len(text))]
    if op == "ctrl":
        i = rng.randrange(len(text))
        return text[:i] + rng.choice(["\x00", "\x1b", "\ufffe", "&amp;", "&bogus;", "<", "]]>"]) + text[i:]
    if op == "entity":
        return (
            '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY e SYSTEM "file:///etc/hostname">'
            '<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>'
            + text.replace('name="', 'name="&e;', 1)
            if rng.random() < 0.5
            else text.replace('name="', 'name="&b;', 1)
        )
    if op == "deep":
        n = rng.choice([50, 500, 3000, 20000])
        i = text.index(">", text.index("<robot" if "<robot" in text else "<mujoco")) + 1
        return text[:i] + "<x>" * n + "</x>" * n + text[i:]
    root = ET.fromstring(text)
    nodes = list(root.iter())
    if op == "value":
        n = rng.choice([n for n in nodes if n.attrib])
        k = rng.choice(list(n.attrib))
        n.attrib[k] = rng.choice(JUNK)
    elif op == "delete":
        parent = rng.choice([n for n in nodes if len(n)])
        parent.remove(rng.choice(list(parent)))
    elif op == "duplicate":
        n = rng.choice(list(root))
        root.append(n)
    elif op == "tag":
        n = rng.choice(nodes[1:])
        n.tag = rng.choice(["mimic", "transmission", "gazebo", "xacro:macro", "loop", "joint", "link"])
    return ET.tostring(root, encoding="unicode")


def _mutate_yaml(text: str, rng: random.Random) -> str:
    op = rng.choice(["line", "value", "junk", "tag", "alias", "truncate"])
    lines = text.splitlines()
    if op == "line":
        del lines[rng.randrange(len(lines))]
    elif op == "value":
        i = rng.randrange(len(lines))
        if ":" in lines[i]:
            lines[i] = (
                lines[i].split(":", 1)[0]
                + ": "
                + rng.choice(
                    [
                        "[]",
                        "{}",
                        "null",
                        "-1",
                        ".nan",
                        ".inf",
                        "abc",
                        "[a, b]",
                        "[[tool, tool]]",
                        "[6d]",
                        "1e400",
                        "[rho1]",
                        "[rho3, rho2, rho1]",
                        "~",
                        "'",
                        "[0, 1]",
                        "yes",
                    ]
                )
            )
    elif op == "junk":
        lines.insert(rng.randrange(len(lines) + 1), rng.choice([": :", "- [", "{", "\t", "key: &a *a", "%TAG ! x"]))
    elif op == "tag":
        lines.append(
            rng.choice(
                [
                    "x: !!python/object/apply:os.system ['touch pwned']",
                    "x: !!python/name:os.system",
                    "x: !!binary aGVsbG8=",
                    "x: !!set {a, b}",
                    "x: !!timestamp 2001-12-14",
                    "x: !custom 1",
                ]
            )
        )
    elif op == "alias":
        lines.append("y: &y [1, 2]\nz: [*y, *y, *y]")
    else:
        return text[: rng.randrange(len(text))]
    return "\n".join(lines) + "\n"


def _fuzz_cases():
    rng = random.Random(20261213)
    out = []
    for _ in range(170):
        out.append(
            _c(
                "fuzz_urdf",
                "core-format",
                "load",
                "any",
                check="robot",
                files={"a.urdf": _mutate_xml(URDF, rng), "a.closures.yaml": SIDECAR},
                code="pkm.load(W / 'a.urdf')",
            )
        )
    for _ in range(40):
        out.append(
            _c(
                "fuzz_urdf",
                "core-format",
                "load",
                "any",
                check="robot",
                files={"f.urdf": _mutate_xml(FIVEBAR, rng), "f.closures.yaml": FIVEBAR_SC},
                code="pkm.load(W / 'f.urdf')",
            )
        )
    for _ in range(120):
        out.append(
            _c(
                "fuzz_sidecar",
                "core-format",
                "load",
                "any",
                check="robot",
                files={"a.urdf": URDF, "a.closures.yaml": _mutate_yaml(SIDECAR, rng)},
                code="pkm.load(W / 'a.urdf')",
            )
        )
    mj = _MJCF_BASE
    for _ in range(80):
        out.append(
            _c(
                "fuzz_mjcf",
                "core-format",
                "load",
                "any",
                check="robot",
                files={"m.xml": _mutate_xml(mj, rng)},
                code="pkm.load(W / 'm.xml')",
            )
        )
    g_base = ["G21", "G90", "G0 X0 Y0", "G1 X10 Y0 F600", "G2 X20 Y0 I5 J0", "G1 X20 Y5", "G3 X10 Y5 R5", "M30"]
    words = ["X", "Y", "I", "J", "R", "F", "G", "M", "Z", "N", "T", "S"]
    nums = [
        "1e400",
        "-0",
        "nan",
        "inf",
        "0",
        "1e-400",
        "99999999999999999999",
        "--1",
        "1.2.3",
        "",
        ".",
        "+",
        "0x1F",
        "1e5",
        "-1e5",
        "5",
        "1_0",
    ]
    for _ in range(130):
        lines = list(g_base)
        for _k in range(rng.randint(1, 3)):
            i = rng.randrange(len(lines))
            op = rng.random()
            if op < 0.5:
                lines[i] = lines[i] + f" {rng.choice(words)}{rng.choice(nums)}"
            elif op < 0.7:
                lines.insert(
                    i,
                    rng.choice(
                        [
                            "G2 X1 Y1",
                            "G3 R0",
                            "G1",
                            "G4 P1",
                            "G81 X1 Y1",
                            "G41 D1",
                            "(comment",
                            "; c",
                            "%",
                            "O1000",
                            "\x00",
                            "\u00e9",
                            "G1 X1 Y1 " * 200,
                            "G17 G91 G1 X-5",
                            "G20 G1 X1",
                            "N10 G1 X1 Y1 F0",
                            "G1 F-5 X1",
                            "M98 P1",
                        ]
                    ),
                )
            else:
                del lines[i]
        out.append(
            _c(
                "fuzz_gcode",
                "planning",
                "api",
                "any",
                check="path",
                code=f"pkm.planning.toolpath.parse_gcode({chr(10).join(lines)!r})",
            )
        )
    return out


_MJCF_BASE = None  # filled in generate() (needs pkm to render the MJCF of the paper's design)


# -- what must keep holding ---------------------------------------------------------------------------------------
def _holds_cases():
    out = []
    for y in (
        "!!python/object/apply:os.system ['touch {W}/pwned']",
        "!!python/object/new:os.system ['touch {W}/pwned']",
        "!!python/name:os.system",
        "!!python/module:os",
    ):
        sc = SIDECAR + f"evil: {y}\n"
        out.append(
            _c(
                "holds",
                "core-format",
                "load",
                "error",
                files={"a.urdf": URDF, "a.closures.yaml": sc},
                code="pkm.load(W / 'a.urdf')",
                absent=["pwned"],
            )
        )
        out.append(
            _c(
                "holds",
                "planning",
                "cli",
                "error",
                files={"p.yaml": f"polyline: {y}\n"},
                absent=["pwned"],
                argv=["plan", "{W}/p.yaml", "--out", "{W}/o"],
            )
        )
    for ent in (
        '<!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]>',
        '<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">'
        '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;"><!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;">]>',
        '<!DOCTYPE robot SYSTEM "http://127.0.0.1:9/x.dtd">',
    ):
        u = URDF.replace("<robot ", ent + "<robot ", 1)
        u = u.replace('<link name="', '<link name="&x;&d;', 1) if "ENTITY" in ent else u
        out.append(
            _c(
                "holds",
                "core-format",
                "load",
                "any",
                check="robot_no_entities",
                isolate=True,
                timeout=30,
                files={"a.urdf": u, "a.closures.yaml": SIDECAR},
                code="pkm.load(W / 'a.urdf')",
            )
        )
    out.append(_c("holds", "reliability", "script", "error", isolate=True, timeout=120, script="view_loopback_signals"))
    out.append(_c("holds", "reliability", "script", "error", isolate=True, timeout=120, script="threads"))
    for argv in (["--version"], ["--help"], ["jacobian", "--help"], ["jacobian", "--case", "3", "--json"]):
        out.append(_c("holds", "reliability", "cli", "any", argv=argv))
    return out


def _cli_cases():
    """Bad options for every subcommand (one-line error, status 2; --json errors as JSON)."""
    out = []
    nums = ["nan", "inf", "-inf", "1e200", "abc", "", "1e-400", "0x10", "1,5", "--", "-0", "95", "-1e9"]
    for opt in ("--gamma1", "--theta1", "--length"):
        for v in nums:
            for json_ in ([], ["--json"]):
                out.append(
                    _c(
                        "cli_options",
                        "reliability",
                        "cli",
                        "any",
                        argv=["jacobian", "--rho", "0.8", "0.9", "0.1", f"{opt}={v}", *json_],
                    )
                )
    # analyze: sizes, bounds, frames and outputs (the generic analysis of issue 12)
    base = ["analyze", "orthoglide_2dof", "--frame", "tool", "--quiet"]
    for extra in (
        ["--grid", "100000"],
        ["--grid", "501"],
        ["--grid", "1"],
        ["--grid", "-3"],
        ["--grid", "1e3"],
        ["--grid", str(10**400)],
        ["--grid=--"],
        ["--bounds", "rho1", "nan", "1"],
        ["--bounds", "rho1", "0", "inf"],
        ["--bounds", "rho1", "1", "0.5"],
        ["--bounds", "rho9", "0", "1"],
        ["--bounds", "rho1", "0", "9"],
        ["--bounds", "rho1", "1e400", "2"],
        ["--reference", "x" * 5000],
        ["--reference", "tool"],
        ["--rows", "xz"],
        ["--frame", ""],
        ["--out", ""],
        ["--json", "--grid", "0"],
    ):
        out.append(
            _c(
                "cli_options",
                "reliability",
                "cli",
                "error",
                timeout=60,
                argv=[*base, *extra, "--out", "{W}/o"] if "--out" not in extra else [*base, *extra],
            )
        )
    for robot in ("nosuchrobot", "{W}/none.urdf", "{W}/p.nc", ""):
        out.append(
            _c(
                "cli_options",
                "reliability",
                "cli",
                "error",
                files={"p.nc": "G1 X5 Y0\n"},
                argv=["analyze", robot, "--frame", "tool", "--quiet", "--out", "{W}/o"],
            )
        )
    for i in (1, 2, 3):
        for lo, hi in (("nan", "1"), ("1", "0"), ("0", "inf"), ("-1e300", "1e300"), ("a", "b")):
            out.append(
                _c(
                    "cli_options",
                    "reliability",
                    "cli",
                    "any",
                    argv=["urdf", f"--rho{i}-limits", lo, hi, "--out", "{W}/o"],
                )
            )
    for v in nums:
        out.append(_c("cli_options", "reliability", "cli", "any", argv=["jacobian", "--rho", v, "0.9", "0.1"]))
        out.append(
            _c("cli_options", "reliability", "cli", "any", argv=["jacobian", "--rho", "0.8", "0.9", v, "--json"])
        )
        out.append(
            _c(
                "cli_options",
                "planning",
                "cli",
                "any",
                files={"p.nc": "G1 X5 Y0\n"},
                timeout=60,
                argv=["plan", "{W}/p.nc", "--strategy", "fixed", "--no-animation", f"--feed={v}", "--out", "{W}/o"],
            )
        )
        out.append(
            _c(
                "cli_options",
                "planning",
                "cli",
                "any",
                files={"p.nc": "G1 X5 Y0\n"},
                timeout=60,
                argv=["plan", "{W}/p.nc", "--strategy", "fixed", "--no-animation", f"--dt={v}", "--out", "{W}/o"],
            )
        )
    for argv in (
        ["jacobian", "--frobnicate"],
        ["jacobian", "--case"],
        ["jacobian", "--case", "1", "--rho", "1", "1", "1"],
        ["jacobian", "--case", "1", "--method", "magic"],
        ["jacobian", "--case", "1", "--json", "--method", "x"],
        ["reproduce", "--gamma1", "95", "--out", "{W}/o"],
        ["reproduce", "--gamma1", "0", "--out", "{W}/o"],
        ["reproduce", "--length", "-1", "--out", "{W}/o"],
        ["reproduce", "--rho1-limits", "1", "0", "--out", "{W}/o"],
        ["urdf"],
        ["mjcf"],
        ["urdf", "--out", "{W}/o", "--design", "nope"],
        ["plan"],
        ["plan", "{W}/missing.nc", "--out", "{W}/o"],
        ["plan", "{W}", "--out", "{W}/o"],
        ["plan", "{W}/p.nc", "--strategy", "teleport", "--out", "{W}/o"],
        ["plan", "{W}/p.nc", "--vmax", "nan", "1", "1", "--out", "{W}/o"],
        ["plan", "{W}/p.nc", "--kappa-max", "nan", "--out", "{W}/o"],
        ["plan", "{W}/p.nc", "--kappa-max", "-5", "--out", "{W}/o"],
        ["plan", "{W}/p.nc", "--vmax", "0", "0", "0", "--out", "{W}/o"],
        [],
        ["--json"],
        ["nope"],
        ["jacobian", "--rho", "1.5", "1.5", "0", "--json"],
        ["jacobian", "--rho", "1.6", "1", "0", "--json"],
        ["view", "--rho", "nan", "0", "0"],
        ["view", "--rho", "1.5", "1.5", "0"],
        ["view", "--static", "{W}/f", "--case", "1"],
        ["view", "--static", "{W}/missing/x.html"],
        ["view", "--static", "{W}"],
    ):
        owner = "planning" if argv[:1] == ["plan"] else "reliability"
        out.append(
            _c(
                "cli_options",
                owner,
                "cli",
                "error",
                argv=argv,
                timeout=60,
                files={"p.nc": "G1 X5 Y0\n", "f": "user's file"},
            )
        )
    return out


# -- issue 21 (reliability, round 3) ------------------------------------------------------------------------
FIFO = {"fifo": True}
ZERO = {"symlink": "/dev/zero"}
GONE = {"symlink": "{W}/gone"}
#: a special file of each kind where a regular file belongs (a folder is None)
SPECIAL = {"fifo": FIFO, "zero": ZERO, "dir": None, "dangling": GONE}
ONE_JOINT = (
    '<robot name="one"><link name="a"/><link name="b"/><joint name="p" type="prismatic"><parent link="a"/>'
    '<child link="b"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
)


def _round3_cases():
    out = []
    # 1. special files: every reader, API and CLI; isolated (a hang is the point), short timeouts
    for f in SPECIAL.values():
        for code, name in (
            ("pkm.parse_sidecar(str(W / 'x.yaml'))", "x.yaml"),
            ("pkm.parse_sidecar(W / 'x.yaml')", "x.yaml"),
            ("pkm.planning.path_file.read_path(W / 'p.nc')", "p.nc"),
            ("pkm.planning.path_file.read_path(W / 'p.yaml')", "p.yaml"),
            ("pkm.planning.path_file.read_path(str(W / 'p.json'))", "p.json"),
            ("pkm.load(W / 'r.urdf')", "r.urdf"),
            ("pkm.load(W / 'm.xml')", "m.xml"),
            ("pkm.load('assisted_pkm', closures=W / 'c.yaml')", "c.yaml"),
        ):
            out.append(
                _c("special_files", "reliability", "api", "error", files={name: f}, code=code, timeout=10, isolate=True)
            )
        # the sidecar beside a URDF is special: a clear error, not a serial robot
        for side in ("a.closures.yaml", "a.yaml"):
            out.append(
                _c(
                    "special_files",
                    "reliability",
                    "load",
                    "error",
                    files={"a.urdf": URDF, side: f},
                    code="pkm.load(W / 'a.urdf')",
                    timeout=10,
                    isolate=True,
                )
            )
        for name, argv in (
            ("p.nc", ["plan", "{W}/p.nc", "--out", "{W}/o"]),
            ("p.yaml", ["plan", "{W}/p.yaml", "--out", "{W}/o"]),
            ("r.urdf", ["analyze", "{W}/r.urdf", "--frame", "tool", "--quiet", "--out", "{W}/o"]),
        ):
            out.append(
                _c("special_files", "reliability", "cli", "error", files={name: f}, argv=argv, timeout=10, isolate=True)
            )
    # 2. interrupted writes: SIGTERM/SIGHUP/SIGKILL at the commit's renames, stale leftovers
    # (SIGTERM/SIGHUP/SIGKILL at each rename of `urdf`'s commit: tests/test_interrupted_writes.py)
    out.append(_c("interrupted", "reliability", "script", "error", isolate=True, timeout=120, script="stale_leftovers"))
    out.append(
        _c("interrupted", "reliability", "script", "error", isolate=True, timeout=120, script="sigterm_reproduce")
    )
    # 3. sizes at load: deep sidecars, many closures, a single joint
    for n in (33, 3000, 100_000):
        deep = SIDECAR + "x: " + "[" * n + "]" * n + "\n"
        out.append(
            _c(
                "sizes",
                "reliability",
                "load",
                "error",
                files={"a.urdf": URDF, "a.closures.yaml": deep},
                code="pkm.load(W / 'a.urdf')",
                timeout=20,
                isolate=n > 3000,
            )
        )
        out.append(
            _c("sizes", "reliability", "api", "error", code=f"pkm.parse_sidecar('x: ' + '{{a: ' * {n} + '}}' * {n})")
        )
    for n, t in ((1001, "3d"), (3000, "3d"), (10_000, "6d")):
        doc = f"{{'closed_loop': [['a', 'b']] * {n}, 'type': ['{t}'] * {n}, 'name_mot': []}}"
        out.append(_c("sizes", "reliability", "api", "error", code=f"pkm.parse_sidecar({doc})", timeout=20))
        out.append(
            _c(
                "sizes",
                "reliability",
                "load",
                "error",
                files={"one.urdf": ONE_JOINT},
                code=f"pkm.load(W / 'one.urdf', closures={doc})",
                timeout=20,
            )
        )
    for t in ("3d", "6d"):
        for mot in ("[p]", "[]"):
            out.append(
                _c(
                    "sizes",
                    "reliability",
                    "load",
                    "any",
                    check="robot",
                    files={
                        "one.urdf": ONE_JOINT,
                        "one.closures.yaml": f"closed_loop: [[a, b]]\ntype: [{t}]\nname_mot: {mot}\n",
                    },
                    code="pkm.load(W / 'one.urdf')",
                )
            )
    # 4. valid tiny paths plan
    for name, text in (
        ("p.nc", "G1 X1 F600\n"),
        ("q.nc", "G1 X0.5 Y0.5 F600\n"),
        ("c.nc", "G2 X0 Y0 I0.15 J0 F600\n"),
        ("d.yaml", "polyline: [[0, 0], [0.0008, 0]]\n"),
        ("e.yaml", "segments:\n- circle: {center: [0, 0], radius: 0.00015}\n"),
    ):
        for strategy in ("fixed", "least_norm", "optimal"):
            out.append(
                _c(
                    "tiny_paths",
                    "reliability",
                    "cli",
                    "any",
                    files={name: text},
                    timeout=60,
                    argv=["plan", f"{{W}}/{name}", "--strategy", strategy, "--no-animation", "--out", "{W}/o"],
                )
            )
    for desc in ("[[0, 0], [0.001, 0]]", "{'segments': [{'circle': {'center': [0, 0], 'radius': 0.00015}}]}"):
        out.append(
            _c(
                "tiny_paths",
                "reliability",
                "api",
                "any",
                check="plan",
                timeout=60,
                code=f"pkm.planning.planner.plan(D, pkm.planning.toolpath.from_description({desc}), 'fixed')",
            )
        )
    # 5. silently changed: arcs of more than a turn keep their length, YAML 1.1 sexagesimal, non-ASCII digits
    for end, turns in (("3 * math.pi", 1.5), ("4 * math.pi", 2.0), ("2.5 * math.pi", 1.25)):
        out.append(
            _c(
                "silent_wrong",
                "reliability",
                "api",
                "any",
                check="finite",
                code=f"(lambda math: (lambda p: p.length if abs(p.length - {turns} * 2 * math.pi * 0.01) < 1e-12 "
                "else float('nan'))(pkm.planning.toolpath.from_description({'segments': [{'arc': "
                f"{{'center': [0, 0], 'radius': 0.01, 'start': 0, 'end': {end}}}}}]}})))(__import__('math'))",
            )
        )
    for text in ("polyline: [[0, 0], [1:30, 0]]\n", "polyline: [[0, 0], [0.01, 0]]\nfeed: 1:30\n"):
        out.append(
            _c(
                "silent_wrong",
                "reliability",
                "api",
                "error",
                files={"p.yaml": text},
                code="pkm.planning.path_file.read_path(W / 'p.yaml')",
            )
        )
    for g in ("G1 X\uff11 Y0", "G1 X\u0661 Y0", "G1 X1 Y\u0663\u0660", "G\uff11 X1", "G1 X1 F\u0966\u0966"):
        out.append(_c("silent_wrong", "reliability", "api", "error", code=f"pkm.planning.toolpath.parse_gcode({g!r})"))
    # 6. API arguments (planning and robots)
    for v in (
        "(float('nan'), 0)",
        "(float('inf'), 0)",
        "(0, -float('inf'))",
        "'ab'",
        "None",
        "(1, 2, 3)",
        "(1j, 0)",
        "(True, 0)",
        "np.zeros((2, 2))",
        "('0', 0)",
    ):
        out.append(
            _c(
                "plain_exception",
                "reliability",
                "api",
                "error",
                code=f"pkm.planning.toolpath.parse_gcode('G1 X1', start={v})",
            )
        )
    for code in (
        "pkm.planning.planner.plan(D, pkm.planning.toolpath.ToolPath('abc'))",
        "pkm.planning.planner.plan(D, pkm.planning.toolpath.ToolPath(None))",
        "pkm.planning.planner.plan(D, pkm.planning.toolpath.ToolPath((1, 2)))",
        "pkm.planning.toolpath.Segment('line', (0, 0), (0.01, 0), feed_m_s=-1)",
        "pkm.planning.toolpath.Segment('line', (0, 0), (0.01, 0), feed_m_s=float('nan'))",
        "pkm.planning.toolpath.Segment('line', (0, 0, 0), (0.01, 0, 0))",
        "pkm.planning.toolpath.Segment('line', ('a', 'b'), (0.01, 0))",
        "pkm.planning.toolpath.Segment('line', 'ab', (0.01, 0))",
        "pkm.planning.toolpath.Segment('spline', (0, 0), (0.01, 0))",
        "pkm.planning.toolpath.Segment('arc', (0, 0), (0.01, 0))",
        "LINE.sample(0.01, 0.01, max_samples='x')",
        "LINE.sample(0.01, 0.01, max_samples=2.5)",
        "LINE.sample(0.01, 0.01, max_samples=-1)",
        "pkm.load('assisted_pkm', closures=5)",
    ):
        out.append(_c("plain_exception", "reliability", "api", "error", code=code))
    for code in (
        "(lambda r: r.forward([0.8, 0.9, 0.1]))(__import__('pickle').loads(__import__('pickle').dumps(R)))",
        "(lambda r: r.forward([0.8, 0.9, 0.1]))(__import__('copy').deepcopy(R))",
        "(lambda r: r.forward([0.2, 0.3]))"
        "(__import__('pickle').loads(__import__('pickle').dumps(pkm.load('fivebar'))))",
    ):
        out.append(_c("plain_exception", "reliability", "api", "any", check="finite", code=code))
    # 7. exit statuses: system errors exit 2 like the others
    long = "n" * 300
    for argv in (
        ["urdf", "--out", "{W}/" + long],
        ["mjcf", "--out", "{W}/" + long],
        ["reproduce", "--quiet", "--out", "{W}/" + long],
        ["plan", "{W}/" + long + ".nc", "--out", "{W}/o"],
        ["view", "--static", "{W}/" + long + ".html", "--case", "1"],
        ["view", "--static", "/proc/self/x.html", "--case", "1"],
        ["urdf", "--out", "/proc/self/o"],
        ["analyze", "orthoglide_2dof", "--frame", "tool", "--quiet", "--grid", "5", "--out", "{W}/" + long],
    ):
        out.append(_c("exit_status", "reliability", "cli", "error", argv=argv, timeout=60))
    return out


# -- round 4: the new surfaces (inverse kinematics, batch API, home and task, MJCF via MuJoCo, pickling) ---
_BIGLIDE = (ROOT / "examples" / "biglide.urdf").read_text()
_BIGLIDE_SC = (ROOT / "examples" / "biglide.closures.yaml").read_text()
_KI = '<inertial pos="0 0 0" mass="0.1" diaginertia="1e-3 1e-3 1e-3"/>'


def _fourbar_mj(before="", head="", key="", eq=None, act='<actuator><motor joint="j_crank"/></actuator>', crank=""):
    """A four-bar MJCF (crank, coupler, rocker) for the round-4 cases."""
    eq = '<equality><connect body1="coupler" body2="rocker" anchor="0.3 0.4 0"/></equality>' if eq is None else eq
    return (
        f'<mujoco model="fourbar">{head}<worldbody>{before}<body name="base">{_KI}'
        f'<body name="crank"><joint name="j_crank" type="hinge" axis="0 0 1"{crank}/>{_KI}'
        f'<body name="coupler" pos="0.2 0 0"><joint name="j_coupler" type="hinge" axis="0 0 1"/>{_KI}'
        f'<site name="tip" pos="0.1 0 0"/></body></body>'
        f'<body name="rocker" pos="0.6 0 0"><joint name="j_rocker" type="hinge" axis="0 0 1"/>{_KI}</body>'
        f"</body></worldbody>{eq}{act}{key}</mujoco>"
    )


def _round4_inverse():
    out = []
    E, A = "error", "any"

    def api(cat, owner, code, expect=E, **kw):
        out.append(_c(cat, owner, "api", expect, code=code, check="round4" if expect == A else None, **kw))

    # targets of every wrong type and shape (fivebar, rows xy)
    bad_targets = [
        "None",
        "float('nan')",
        "[float('nan'), 0]",
        "[float('inf'), 0]",
        "[0, -float('inf')]",
        "'ab'",
        "''",
        "[1+2j, 0]",
        "np.array([0.1, 0.2]) + 0j",
        "[True, 0]",
        "[0.5, False]",
        "10**400",
        "[10**400, 0]",
        "[0.1]",
        "[0.1, 0.2, 0.3]",
        "np.zeros((2, 2))",
        "{}",
        "object()",
        "b'12'",
        "np.array(['a', 'b'])",
        "pin.SE3.Identity()",
        "(x for x in [0.1, 0.2])",
        "[[0.1], [0.2, 0.3]]",
        "np.array([np.nan, 0.0])",
        "np.full(2, 1e300)",
        "[1e300, 1e300]",
        "[10.0, 10.0]",
        "[0.0, 0.0]",
        "[-0.25, 1.4]",
        "[0.0, -0.9]",
    ]
    for v in bad_targets:
        api("inverse", "core-numerics", f"ik(F, {v})")
    for v in (
        "XF",
        "XF.tolist()",
        "tuple(XF)",
        "XF.astype(np.float32)",
        "np.array([XF])",
        "[np.float64(XF[0]), XF[1]]",
        "[0.3, 0.5]",
        "XF + 1e-300",
    ):
        api("inverse", "core-numerics", f"ik(F, {v})", A)
    # frames, references, rows the robot does not have or cannot move
    for kw in (
        "frame='nope'",
        "reference='nope'",
        "frame=5",
        "frame=True",
        "frame=['tool']",
        "reference=3.0",
        "frame='tool', reference='tool'",
        "frame='tip_2', reference='tip_2'",
        "frame='world'",
        "reference=''",
        "rows='q'",
        "rows=''",
        "rows='xx'",
        "rows=5",
        "rows=True",
        "rows=['x', 'x']",
        "rows=[1, 2]",
        "rows=np.array(['x', 'y'])",
        "rows={'x', 'y'}",
        "rows='xyzrxryrz'",
        "rows='xyz'",
        "rows='full'",
        "rows='rz'",
        "frame=pkm.core.task.Task('tool', 'world', 'xy'), rows='xy'",
        "frame=pkm.core.task.Task('tool', 'world', 'xy'), reference='world'",
    ):
        api("inverse", "core-numerics", f"ik(F, XF, {kw})")
    for kw in (
        "rows='y,x'",
        "rows=('x', 'y')",
        "reference='world'",
        "frame='tool', reference='base_link'",
        "frame=pkm.core.task.Task('tool', 'world', 'xy')",
        "reference='universe'",
    ):
        tgt = "XF[::-1]" if "y,x" in kw else "XF"
        api("inverse", "core-numerics", f"ik(F, {tgt}, {kw})", A)
    for tgt, kw in (
        ("[0.1]", "rows='z'"),
        ("[0.5]", "rows='rx'"),
        ("[0.6, 0.8, 3.0]", "rows='x,y,rz'"),
        ("[0.6, 0.8, 0, 0, 0, math.pi]", "rows='full'"),
        ("pin.SE3.Identity()", "rows='full'"),
        ("[0.1, 0.1, 1.0]", "rows='xyz'"),
    ):
        api("inverse", "core-numerics", f"ik(F, {tgt}, {kw})")
    for tgt, kw in (
        ("[0.0]", "rows='z'"),
        ("[0.0]", "rows='rx'"),
        ("F.task_coordinates(F.home, rows='full')", "rows='full'"),
        (
            "pin.SE3(pin.exp3(np.array([0, 0, F.task_coordinates(F.home, rows='full')[5]])), "
            "F.task_coordinates(F.home, rows='full')[:3])",
            "rows='full'",
        ),
    ):
        api("inverse", "core-numerics", f"ik(F, {tgt}, {kw})", A)
    # placements that are not placements
    for M in (
        "np.eye(3), np.array([np.nan, 0.0, 0.0])",
        "np.eye(3), np.array([0.0, np.inf, 0.0])",
        "np.full((3, 3), np.nan), np.zeros(3)",
        "2.0 * np.eye(3), np.zeros(3)",
        "np.diag([1.0, 1.0, -1.0]), np.zeros(3)",
        "np.zeros((3, 3)), np.zeros(3)",
    ):
        api("inverse", "core-numerics", f"ik(F, pin.SE3({M}), rows='full')")
        api("inverse", "core-numerics", f"ik_path(F, [pin.SE3({M})], rows='full')")
    # seeds: wrong types, not closed, of another robot, outside the limits
    for v in (
        "'a'",
        "[0] * 3",
        "np.zeros(100)",
        "np.full(4, np.nan)",
        "R.home",
        "[True] * 4",
        "np.zeros(4) + 1j",
        "np.full(4, 100.0)",
        "np.full(4, 1e12)",
        "[10**400] * 4",
        "np.zeros((1, 4))",
        "{}",
        "F",
    ):
        api("inverse", "core-numerics", f"ik(F, XF, seed={v})")
    for v in (
        "np.zeros(4)",
        "B.home",
        "F.home",
        "np.array([0.2, 1.2, 0.3, 1.7])",
        "F.home.tolist()",
        "np.array([0.2, -1.3, 0.3, -2.0])",
    ):
        api("inverse", "core-numerics", f"ik(F, XF, seed={v})", A)
    for v in ("0", "-1", "float('nan')", "float('inf')", "True", "'x'", "None", "1j", "[1e-9]"):
        api("inverse", "core-numerics", f"ik(F, XF, tol={v})")
    for v in ("1e300", "1e-300", "5e-324", "np.float64(1e-9)", "1"):
        api("inverse", "core-numerics", f"ik(F, XF, tol={v})", A)
    # other robots: the assisted PKM (reference 'table'), the biglide, an under-actuated five-bar
    for code in (
        "ik(R, [0.0, 0.0])",
        "ik(R, [0.1, 0.1], reference='world')",
        "ik(R, [0.1, 0.1], frame='table', reference='tool')",
        "ik(B, B.task_coordinates(B.forward([0.1, -0.1])))",
        "ik(R, R.task_coordinates(Q))",
        "ik(B, [0.0, 0.2])",
    ):
        api("inverse", "core-numerics", code, A)
    for code in (
        "ik(R, [5.0, 5.0])",
        "ik(B, [0.0, 5.0])",
        "ik(R, [0.0, 0.0], reference='tool')",
        "ik(R, [0.0, 0.0, 0.0], rows='xyz', reference='world', seed=F.home)",
    ):
        api("inverse", "core-numerics", code)
    under = {"f.urdf": FIVEBAR, "f.closures.yaml": "closed_loop: [[tool, tip_2]]\ntype: [3d]\nname_mot: [q1]\n"}
    for code, expect in (
        ("(lambda U: ik(U, U.task_coordinates(U.home) + [0.01, 0.0]))(pkm.load(W / 'f.urdf'))", A),
        ("(lambda U: ik(U, [0.3, 0.9]))(pkm.load(W / 'f.urdf'))", A),
        ("(lambda U: ik(U, [9.0, 9.0]))(pkm.load(W / 'f.urdf'))", E),
        ("(lambda U: fmany(U, [[0.1], [0.2], [3.0]]))(pkm.load(W / 'f.urdf'))", A),
        ("(lambda U: jmany(U, U.forward_many([[0.1], [0.2]])[0]))(pkm.load(W / 'f.urdf'))", A),
    ):
        out.append(
            _c(
                "inverse",
                "core-numerics",
                "load",
                expect,
                files=under,
                code=code,
                check="round4" if expect == A else None,
            )
        )
    # task_coordinates
    for v in (
        "None",
        "'a'",
        "np.zeros(3)",
        "np.full(4, np.nan)",
        "[True] * 4",
        "np.zeros((1, 4))",
        "np.zeros(4, dtype=complex)",
        "[10**400] * 4",
    ):
        api("inverse", "core-numerics", f"guard(F, lambda: F.task_coordinates({v}))")
    api("inverse", "core-numerics", "guard(F, lambda: F.task_coordinates(F.home, frame='nope'))")
    # inverse_path
    X = "np.array([F.task_coordinates(F.forward([0.05 * k, 0.05 * k])) for k in range(4)])"
    for v in (
        "None",
        "[]",
        "'ab'",
        f"{X}[:, :1]",
        f"{X}[0]",
        f"[{X}[0], {X}[1][:1]]",
        "np.full((2, 2), np.nan)",
        "[[1+1j, 0]]",
        "[[True, 0]]",
        "np.zeros((2, 2, 2))",
        "[pin.SE3.Identity(), [1, 2]]",
        "[pin.SE3.Identity()] * 2",
        "[[10**400, 0]]",
        "{'a': 1}",
    ):
        api("inverse", "core-numerics", f"ik_path(F, {v})")
    for kw in ("seed='x'", "tol=0", "rows='full'", "frame='nope'", "frame='tool', reference='tool'"):
        api("inverse", "core-numerics", f"ik_path(F, {X}, {kw})")
    for v in (
        X,
        f"{X}.tolist()",
        f"{X}[::-1]",
        "np.zeros((0, 2))",
        f"{X}.astype(np.float32)",
        "[[10.0, 10.0], [0.3, 0.5]]",
        f"np.vstack([{X}, [[10.0, 10.0]], {X}])",
        "np.ones((5000, 2)) * 10",
        "[F.task_coordinates(F.home)]",
    ):
        api("inverse", "core-numerics", f"ik_path(F, {v})", A)
    api("inverse", "core-numerics", "ik_path(F, [pin.SE3.Identity()] * 2, rows='full')", A)
    return out


def _round4_batch():
    out = []
    E, A = "error", "any"
    AA = "np.array([[0.1, 0.2], [0.2, 0.3]])"
    for v in (
        "None",
        "[]",
        f"{AA}[:, :1]",
        f"{AA}[0]",
        "np.full((2, 2), np.nan)",
        "[[1+1j, 0]]",
        "[[True, 0]]",
        "'ab'",
        "np.zeros((2, 2, 2))",
        "[[10, 10]]",
        "[[0.1, 0.2], [0.3]]",
        "[[10**400, 0]]",
        "np.array([[0.1, 0.2]]) + 0j",
        "[[float('inf'), 0]]",
        "{}",
        "object()",
        "np.array([['a', 'b']])",
    ):
        out.append(_c("batch", "core-numerics", "api", E, code=f"fmany(F, {v})"))
    for v in (
        AA,
        f"{AA}.tolist()",
        "np.zeros((0, 2))",
        f"{AA}.astype(np.float32)",
        "np.array([[0.1, 0.2]], dtype=object)",
        "[[3.1, -3.1], [0.0, 0.0]]",
        "np.array([[1, 0]])",
        "[[-3.14159, 3.14159]]",
    ):
        out.append(_c("batch", "core-numerics", "api", A, code=f"fmany(F, {v})", check="round4"))
    for kw in (
        "seeds='a'",
        "seeds=np.zeros((3, 4))",
        "seeds=np.full(4, np.nan)",
        "seeds=R.home",
        "seeds=np.zeros((2, 4, 1))",
        "seeds=[[True] * 4] * 2",
        "seeds=np.zeros(4) + 1j",
        "tol=0",
        "tol=np.nan",
        "tol='x'",
        "max_iter=0",
        "max_iter=1.5",
        "max_iter=True",
        "max_iter=10**100",
        "base_pose=[0] * 7",
        "base_pose='a'",
    ):
        out.append(_c("batch", "core-numerics", "api", E, code=f"fmany(F, {AA}, {kw})"))
    for kw in (
        "seeds=np.zeros(4)",
        "seeds=np.zeros((2, 4))",
        "seeds=[F.home, F.home]",
        "seeds=np.full(4, 100.0)",
        "seeds=B.home",
        "tol=1e-300",
        "max_iter=1",
        "seeds=F.home.tolist()",
    ):
        out.append(_c("batch", "core-numerics", "api", A, code=f"fmany(F, {AA}, {kw})", check="round4"))
    QQ = f"F.forward_many({AA})[0]"
    for v in (
        "None",
        "[]",
        f"{QQ}[0]",
        "np.full((2, 4), np.nan)",
        "np.zeros((2, 3))",
        "[[True] * 4]",
        "np.zeros((2, 4), dtype=complex)",
        "np.zeros((2, 4))",
        "np.full((2, 4), 1e300)",
        "'ab'",
        "[[10**400] * 4]",
        f"np.vstack([{QQ}, np.zeros((1, 4))])",
    ):
        out.append(_c("batch", "core-numerics", "api", E, code=f"jmany(F, {v})"))
    for kw in ("frame='nope'", "rows='q'", "rows=5", "reference='nope'", "frame=3"):
        out.append(_c("batch", "core-numerics", "api", E, code=f"jmany(F, {QQ}, {kw})"))
    for v, kw in (
        (QQ, ""),
        (f"{QQ}.tolist()", ""),
        ("np.zeros((0, 4))", ""),
        (QQ, "rows='full'"),
        (QQ, "rows='y,x'"),
        (QQ, "frame='tool', reference='tool'"),
        (QQ, "frame='tip_2', reference='base_link', rows='xyz'"),
        ("B.forward_many([[0.0, 0.0], [0.1, -0.1]])[0]", "B"),
        ("R.forward_many([[0.8, 0.9, 0.1]])[0]", "R"),
    ):
        robot = kw if kw in ("B", "R") else "F"
        kws = "" if kw in ("", "B", "R") else f", {kw}"
        out.append(_c("batch", "core-numerics", "api", A, code=f"jmany({robot}, {v}{kws})", check="round4"))
    return out


def _round4_home_task():
    out = []
    sides = {
        "home: [10, 0]": "error",
        "home: [0.1]": "error",
        "home: ['a', 0]": "error",
        "home: [true, 0]": "error",
        "home: [.nan, 0]": "error",
        "home: [.inf, 0]": "error",
        "home: [1" + "0" * 400 + ", 0]": "error",
        "home: {q1: 0}": "error",
        "home: 0": "error",
        "home: [[0], [0]]": "error",
        "home: []": "error",
        "home: [0.1, 0.2, 0.3]": "error",
        "home: '0 0'": "error",
        "home: [0x10, 0]": "error",
        "home: [1e400, 0]": "error",
        "effector: nope": "error",
        "effector: 5": "error",
        "effector: ''": "error",
        "effector: [tool]": "error",
        "effector: world": "error",
        "reference: nope": "error",
        "reference: tool": "error",
        "reference: true": "error",
        "effector: tip_2\nreference: tip_2": "error",
        "effector: {a: 1}": "error",
        "reference: [world]": "error",
        "effector: null\nreference: tool": "error",
        "home: [0.2, 0.3]": "any",
        "home: null": "any",
        "home: [3.1, -3.1]": "any",
        "home: [1.5707963, 1.5707963]": "any",
        "home: [-3.14159, 3.14159]": "any",
        "reference: world": "any",
        "effector: joint_tool": "any",
        "effector: q1": "any",
        "effector: universe": "any",
        "effector: base_link\nreference: tool": "any",
        "home: [0, 0]\neffector: tip_2\nreference: base_link": "any",
        "home: [3, 3]": "any",
    }
    for extra, expect in sides.items():
        files = {"f.urdf": FIVEBAR, "f.closures.yaml": FIVEBAR_SC + extra + "\n"}
        code = (
            "(lambda r: (r.task, r._home_or_none(), r.forward([0.2, 0.3]) if r._home_or_none() is not None else 0, "
            "r.jacobian(r.forward([0.2, 0.3], seed=np.array([0.2, 1.18, 0.3, 1.7]))), r.forward_many([[0.2, 0.3]]), "
            "pkm.load(W / 'f.urdf', closures=W / 'f.closures.yaml').task == r.task) and True)(pkm.load(W / 'f.urdf'))"
        )
        out.append(
            _c(
                "home_task",
                "core-format",
                "load",
                expect,
                files=files,
                code=code,
                check="true" if expect == "any" else None,
            )
        )
    # the same keys given as a mapping
    base = "{'closed_loop': [['tool', 'tip_2']], 'type': ['3d'], 'name_mot': ['q1', 'q2']"
    for extra in (
        "'home': [10**400, 0]",
        "'home': [complex(1, 0), 0]",
        "'home': (0.1, 0.2)",
        "'home': np.array([0.1, 0.2])",
        "'effector': b'tool'",
        "'effector': pkm.core.task.Task('tool', 'world', 'xy')",
        "'reference': None, 'effector': 'world'",
        "'home': [np.float64('nan'), 0]",
    ):
        out.append(
            _c(
                "home_task",
                "core-format",
                "api",
                "error",
                code=f"pkm.load(str(pkm.describe.assets.asset_path('fivebar')), closures={base}, {extra}}})",
            )
        )
    # robot.home and robot.task can be neither set nor changed through what they return
    out.append(
        _c(
            "home_task",
            "core-format",
            "api",
            "any",
            check="true",
            code="guard(F, lambda: (lambda h: (h.__setitem__(0, 7.0), bool(F.home[0] != 7.0))[1])(F.home))",
        )
    )
    return out


def _round4_mjcf():
    out = []
    ball = f'<body name="bb" pos="0 0 -1"><joint name="ball" class="b"/>{_KI}</body>'
    ball_head = '<default><default class="b"><joint type="ball"/></default></default>'
    key = '<keyframe><key name="home" qpos="{}"/></keyframe>'
    homed = "(lambda r: bool(abs(r.actuated_values(r.home)[0] - 0.3) < 1e-12) or None)"
    cases = [
        # keyframes named home, read as MuJoCo compiles them (the crank at 0.3 rad)
        (_fourbar_mj(key=key.format("0.3 0 0")), {}, homed, "true"),
        (_fourbar_mj(key=key.format("0.3")), {}, homed, "true"),  # shorter than qpos: qpos0 fills it
        (
            _fourbar_mj(key='<include file="k.xml"/>'),
            {"k.xml": "<mujoco>" + key.format("0.3 0 0") + "</mujoco>"},
            homed,
            "true",
        ),
        (_fourbar_mj(before=ball, head=ball_head, key=key.format("1 0 0 0 0.3 0 0")), {}, homed, "true"),
        (
            _fourbar_mj(before=ball, head=ball_head, key=key.format("0.3 0 0 0 0 0 0")),
            {},
            "(lambda r: r.home)",
            "finite",
        ),
        (_fourbar_mj(key=key.format("9 0 0"), crank=' range="-60 60"'), {}, "(lambda r: r.home)", "finite"),
        (_fourbar_mj(key=key.format("nan 0 0")), {}, "(lambda r: r.home)", "finite"),
        (_fourbar_mj(key=key.format("0.3 0 0 0 0")), {}, "(lambda r: r.home)", "error"),  # longer than qpos
        (_fourbar_mj(key=key.format("a b c")), {}, "(lambda r: r.home)", "error"),
        (
            _fourbar_mj(key=key.format("0.3 0 0") + key.format("0.5 0 0").replace("keyframe", "keyframe ")),
            {},
            "(lambda r: r.home)",
            "error",
        ),
        (_fourbar_mj(key=key.format("3.0 0 0")), {}, "(lambda r: (r.home, r.forward([2.9])))", "any"),
        (_fourbar_mj(key='<keyframe><key name="home" ctrl="0.3"/></keyframe>'), {}, "(lambda r: r.home)", "finite"),
        (_fourbar_mj(key=key.format("0.3 0 0").replace('name="home" ', "")), {}, "(lambda r: r.home)", "finite"),
        # equality on missing bodies or sites, actuators on tendons and sites, none at all
        (
            _fourbar_mj(eq='<equality><connect body1="coupler" body2="nope" anchor="0 0 0"/></equality>'),
            {},
            None,
            "error",
        ),
        (_fourbar_mj(eq='<equality><connect site1="tip" site2="nope"/></equality>'), {}, None, "error"),
        (_fourbar_mj(eq='<equality><weld body1="nope"/></equality>'), {}, None, "error"),
        (
            _fourbar_mj(
                head='<tendon><fixed name="t"><joint joint="j_crank" coef="1"/></fixed></tendon>',
                act='<actuator><motor tendon="t"/></actuator>',
            ),
            {},
            None,
            "error",
        ),
        (_fourbar_mj(act='<actuator><motor site="tip"/></actuator>'), {}, None, "error"),
        (_fourbar_mj(act=""), {}, None, "error"),
        (_fourbar_mj(act='<actuator><motor joint="j_crank"/><motor joint="j_crank"/></actuator>'), {}, None, "any"),
        (_fourbar_mj(act='<actuator><motor joint="j_crank"/><motor joint="j_rocker"/></actuator>'), {}, None, "error"),
        # springs, free joints, zero masses, include loops
        (_fourbar_mj(crank=' stiffness="10" springref="0.5"'), {}, None, "any"),
        (
            _fourbar_mj(
                crank=' stiffness="10" springref="50" range="-10 10" limited="true"',
                act='<actuator><motor joint="j_rocker"/></actuator>',
            ),
            {},
            None,
            "error",
        ),
        (_fourbar_mj(before=f'<body name="fl"><freejoint/>{_KI}</body>'), {}, None, "any"),
        (
            _fourbar_mj()
            .replace('mass="0.1"', 'mass="0"')
            .replace('diaginertia="1e-3 1e-3 1e-3"', 'diaginertia="0 0 0"'),
            {},
            None,
            "any",
        ),
        ('<mujoco><include file="m.xml"/></mujoco>', {}, None, "error"),
        (
            '<mujoco><include file="a.xml"/></mujoco>',
            {"a.xml": '<mujoco><include file="b.xml"/></mujoco>', "b.xml": '<mujoco><include file="a.xml"/></mujoco>'},
            None,
            "error",
        ),
        (_fourbar_mj(key='<include file="nope.xml"/>'), {}, None, "error"),
    ]
    # a huge model: a chain of 600 hinges (beyond the joint limit) and 2000 bodies without joints
    chain = "".join(f'<body name="c{i}" pos="0.01 0 0"><joint name="h{i}" axis="0 0 1"/>{_KI}' for i in range(600))
    cases.append((f"<mujoco><worldbody>{chain}{'</body>' * 600}</worldbody></mujoco>", {}, None, "error"))
    flat = "".join(f'<body name="s{i}" pos="{i * 0.001} 0 0">{_KI}</body>' for i in range(2000))
    cases.append((_fourbar_mj(before=flat), {}, None, "any"))
    for xml, extra, then, expect in cases:
        files = {"m.xml": xml, **extra}
        call = "pkm.load(W / 'm.xml')"
        code = f"{then}({call})" if then else call
        check = {"true": "true", "finite": "finite", "any": "robot" if not then else None}.get(expect)
        exp = "any" if expect in ("true", "finite", "any") else "error"
        out.append(_c("mjcf_mujoco", "core-format", "load", exp, files=files, code=code, check=check, timeout=30))
    # actuated= / free= of every wrong kind (MJCF only) and a sidecar's home/effector on an MJCF
    plain = _fourbar_mj(act="")
    for kw in (
        "actuated='j_crank'",
        "actuated=[1]",
        "actuated=['nope']",
        "actuated=['j_crank', 'j_crank']",
        "actuated=[]",
        "actuated=['j_crank', 'j_rocker']",
        "actuated=None",
        "actuated=5",
        "free='j_rocker'",
        "free=['nope']",
        "free=None",
        "free=[1]",
        "actuated=['universe']",
        "actuated=[b'j_crank']",
    ):
        out.append(
            _c(
                "mjcf_mujoco",
                "core-format",
                "load",
                "error",
                files={"m.xml": plain},
                code=f"pkm.load(W / 'm.xml', {kw})",
            )
        )
    for kw in ("actuated=['j_crank']", "actuated=('j_rocker',)", "actuated=['j_coupler']"):
        out.append(
            _c(
                "mjcf_mujoco",
                "core-format",
                "load",
                "any",
                check="robot",
                files={"m.xml": plain},
                code=f"pkm.load(W / 'm.xml', {kw})",
            )
        )
    side = "{'closed_loop': [], 'type': [], 'name_mot': ['j_crank'], 'effector': 'tip', 'reference': 'base', "
    side += "'home': [0.3]}"
    out.append(
        _c(
            "mjcf_mujoco",
            "core-format",
            "load",
            "any",
            check="true",
            files={"m.xml": plain},
            code=f"(lambda r: (r.task.frame, r.task.reference) == ('tip', 'base') and {homed}(r))"
            f"(pkm.load(W / 'm.xml', closures={side}))",
        )
    )
    for bad in (
        "'effector': 'nope'",
        "'reference': 'nope'",
        "'home': [9.0]",
        "'home': [0.1, 0.2]",
        "'effector': 'tip', 'reference': 'tip'",
    ):
        doc = f"{{'closed_loop': [], 'type': [], 'name_mot': ['j_crank'], {bad}}}"
        out.append(
            _c(
                "mjcf_mujoco",
                "core-format",
                "load",
                "error",
                files={"m.xml": _fourbar_mj(act="", crank=' range="-60 60"')},
                code=f"pkm.load(W / 'm.xml', closures={doc})",
            )
        )
    return out


def _round4_pickle_threads():
    out = []
    fb = {"f.urdf": FIVEBAR, "f.closures.yaml": FIVEBAR_SC}
    fb_home = {"f.urdf": FIVEBAR, "f.closures.yaml": FIVEBAR_SC + "home: [0.2, 0.3]\neffector: tip_2\n"}
    fb_ref = {"f.urdf": FIVEBAR, "f.closures.yaml": FIVEBAR_SC + "reference: base_link\n"}
    under = {"f.urdf": FIVEBAR, "f.closures.yaml": "closed_loop: [[tool, tip_2]]\ntype: [3d]\nname_mot: [q1]\n"}
    mesh = FIVEBAR.replace(
        '<link name="prox_1">',
        '<link name="prox_1"><visual><geometry><mesh filename="package://pk/meshes/m.stl"/></geometry></visual>',
        1,
    )
    meshes = {"f.urdf": mesh, "f.closures.yaml": FIVEBAR_SC, "pk/meshes/m.stl": "solid x\nendsolid x\n"}
    bg = {"b.urdf": _BIGLIDE, "b.closures.yaml": _BIGLIDE_SC}
    sources = [
        ("{}", "'assisted_pkm'", ""),
        ("{}", "'assisted_pkm'", ", gamma1_deg=60, theta1_deg=30"),
        ("{}", "'orthoglide_2dof'", ", length=0.8"),
        ("{}", "'fivebar'", ""),
        (repr(fb), "'f.urdf'", ""),
        (repr(fb_home), "'f.urdf'", ""),
        (repr(fb_ref), "'f.urdf'", ""),
        (repr(under), "'f.urdf'", ""),
        (repr(bg), "'b.urdf'", ""),
        (repr(meshes), "'f.urdf'", ", package_dirs=None"),
    ]
    for files, main, kw in sources:
        for gone in (False, True):
            for how in ("pickle", "deepcopy"):
                if how == "deepcopy" and gone:
                    continue
                out.append(
                    _c(
                        "pickling",
                        "reliability",
                        "api",
                        "any",
                        check="true",
                        code=f"round_trip({files}, {main}, {gone}, {how!r}{kw})",
                    )
                )
    # the same with package_dirs pointing into the private folder is covered by 'meshes'; MJCF refuses
    mj = repr({"m.xml": _fourbar_mj()})
    mj_plain = repr({"m.xml": _fourbar_mj(act="")})
    for files, kw in (
        (mj, ""),
        (mj_plain, ", actuated=['j_crank']"),
        (mj_plain, ", actuated=['j_rocker']"),
        (repr({"m.xml": _fourbar_mj(crank=' stiffness="10" springref="0.5"')}), ", free=['j_crank']"),
    ):
        for gone in (False, True):
            for how in ("pickle", "deepcopy"):
                out.append(
                    _c(
                        "pickling",
                        "reliability",
                        "api",
                        "error",
                        code=f"round_trip({files}, 'm.xml', {gone}, {how!r}{kw})",
                    )
                )
    # threads on one robot: inverse, inverse_path, forward_many, jacobians
    X = "[F.task_coordinates(F.forward([0.03 * k, 0.04 * k])) for k in range(6)]"
    out.append(_c("threads", "core-numerics", "api", "any", check="true", timeout=60, code=f"threads_agree(F, {X})"))
    out.append(
        _c(
            "threads",
            "core-numerics",
            "api",
            "any",
            check="true",
            timeout=60,
            code=f"(lambda G: threads_agree(G, {X.replace('F.', 'G.')}))(pkm.load('fivebar'))",
        )
    )
    out.append(
        _c(
            "threads",
            "core-numerics",
            "api",
            "any",
            check="true",
            timeout=60,
            code="threads_agree(R, [R.task_coordinates(R.forward([0.8 - 0.02 * k, 0.9, 0.1])) for k in range(4)])",
        )
    )
    out.append(
        _c(
            "threads",
            "core-numerics",
            "load",
            "any",
            check="true",
            timeout=60,
            code="(lambda G: threads_agree(G, [[0.0, 0.1 + 0.01 * k] for k in range(5)], 6, 3))"
            "(pkm.load(W / 'b.urdf'))",
            files=bg,
        )
    )
    return out


def _dedupe(cases):
    seen, out = set(), []
    for c in cases:
        key = json.dumps({k: c.get(k) for k in ("kind", "code", "argv", "files", "script", "check")}, sort_keys=True)
        h = hashlib.sha256(key.encode()).hexdigest()[:12]
        if h in seen:
            continue
        seen.add(h)
        c["id"] = f"{c['cat']}-{h}"
        out.append(c)
    return out


def generate() -> list[dict]:
    """The corpus (deterministic)."""
    global _MJCF_BASE
    from pkm.describe.mjcf_gen import mjcf_text
    from pkm.paper.design import Design

    _MJCF_BASE = mjcf_text(Design())
    cases = (
        _api_cases()
        + _issue_cases()
        + _mjcf_misread_cases()
        + _lost_file_cases()
        + _fuzz_cases()
        + _holds_cases()
        + _cli_cases()
        + _round3_cases()
        + _round4_inverse()
        + _round4_batch()
        + _round4_home_task()
        + _round4_mjcf()
        + _round4_pickle_threads()
    )
    for c in cases:
        c.setdefault("timeout", 20)
        c.setdefault("isolate", False)
        c.setdefault("files", {})
    return _dedupe(cases)


def counts(cases) -> dict:
    """``{category: number of cases}``."""
    out: dict = {}
    for c in cases:
        out[c["cat"]] = out.get(c["cat"], 0) + 1
    return dict(sorted(out.items()))


if __name__ == "__main__":
    cs = generate()
    print(len(cs), counts(cs))
