"""pkm-kinematics jacobian: output, JSON keys, both methods, errors with status 2."""

import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest

from pkm.cli.main import Interrupted, main

_NEEDS_VIEW = pytest.mark.skipif(
    importlib.util.find_spec("meshcat") is None, reason="the view command needs the [viz] extra (meshcat)"
)


def run(*args):
    r = subprocess.run([sys.executable, "-m", "pkm.cli", *args], capture_output=True, text=True)
    return r.returncode, r.stdout, r.stderr


def test_case3_text():
    rc, out, err = run("jacobian", "--case", "3")
    assert rc == 0, err
    assert "kappa_op = 1.0000" in out and "-0.8660" in out and "-1.0000" in out


@pytest.mark.parametrize("method", ["generic", "closed_form"])
def test_json_keys_and_values(method, capsys):
    assert main(["jacobian", "--case", "1", "--json", "--method", method]) == 0
    d = json.loads(capsys.readouterr().out)
    assert {"J_op", "kappa_op", "kappa_o", "rho", "gamma_deg", "method"} <= set(d)
    assert d["method"] == method
    np.testing.assert_allclose(d["J_op"], [[-0.70710678, 0.70710678, 0], [-0.70710678, -0.70710678, -1]], atol=1e-8)
    assert d["kappa_op"] == pytest.approx(2**0.5)
    assert d["kappa_o"] == pytest.approx(1.0)


def test_methods_agree_on_rho(capsys):
    outs = []
    for m in ("generic", "closed_form"):
        assert (
            main(
                ["jacobian", "--rho", "0.7", "0.9", "-0.2", "--gamma1", "50", "--theta1", "10", "--json", "--method", m]
            )
            == 0
        )
        outs.append(json.loads(capsys.readouterr().out))
    np.testing.assert_allclose(outs[0]["J_op"], outs[1]["J_op"], atol=1e-10)
    np.testing.assert_allclose(outs[0]["gamma_deg"], outs[1]["gamma_deg"], atol=1e-8)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["jacobian", "--rho", "1.5", "1.5", "0"], "cannot close"),
        (["jacobian", "--rho", "1.6", "1", "0"], "rho1"),
        (["jacobian", "--rho", "1", "1", "0", "--gamma1", "95"], "gamma1"),
        (["jacobian", "--rho", "1", "1"], "expected 3 argument"),
        (["jacobian"], "required"),
        (["jacobian", "--case", "4"], "invalid choice"),
        (["jacobian", "--rho", "a", "1", "0"], "invalid float"),
        # argparse drops a "--" given as the value and hands over []: a missing value, said so
        (["jacobian", "--rho", "1", "1", "0", "--gamma1=--"], "argument --gamma1: expected one argument"),
        (["nope"], "invalid choice"),
        ([], "required: COMMAND"),
        (["jacobian", "--rho", "nan", "1", "0"], "argument --rho: length must be a finite number"),
        (["jacobian", "--case", "2", "--method", "magic"], "argument --method: invalid choice"),
        (["jacobian", "--rho", "1", "1", "0", "--length=1e200"], "--length"),
        (["jacobian", "--rho", "1", "1", "0", "--gamma1=nan"], "--gamma1"),
        (["jacobian", "--rho", "1", "1", "0", "--theta1=inf"], "--theta1"),
        (["jacobian", "--rho", "1", "1", "0", "--length=-inf"], "--length"),
        (["reproduce", "--length", "-1", "--out", "/tmp/pkm-never"], "link length L = -1 m"),
        (["urdf", "--gamma1", "inf", "--out", "/tmp/pkm-never"], "argument --gamma1"),
        (["mjcf", "--rho2-limits", "2", "1", "--out", "/tmp/pkm-never"], "rho2: lower limit 2.0 m is above"),
        (["plan", "/no/such/path.nc", "--out", "/tmp/pkm-never"], "path.nc': no such file"),
        (["urdf"], "required: --out"),
        pytest.param(["view", "--rho", "1.5", "1.5", "0"], "the loop cannot close", marks=_NEEDS_VIEW),
        pytest.param(["view", "--case", "9"], "argument --case: invalid choice", marks=_NEEDS_VIEW),
    ],
)
def test_bad_input_exits_2_with_one_line(args, needle):
    """Every command's bad arguments: status 2, one line naming what is wrong (the needle), nothing
    written (the hostile corpus sweeps many more values, in-process)."""
    rc, out, err = run(*args)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pkm-kinematics: error:") and needle in lines[0], err
    assert "Traceback" not in err


# -- never a traceback: every failure is one line with a documented status ----------------------------------
def test_version_from_metadata(capsys):
    from importlib.metadata import version

    import pkm

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"pkm-kinematics {version('pkm-kinematics')}"
    assert pkm.__version__ == version("pkm-kinematics")


@pytest.mark.parametrize(
    "argv",
    [
        ["jacobian", "--case", "3", "--gamma1", "50", "--json"],
        ["jacobian", "--rho", "1.5", "1.5", "0", "--json"],
        ["jacobian", "--rho", "a", "1", "0", "--json"],
    ],
)
def test_json_errors_are_one_object_on_stdout(argv, capsys):
    assert main(argv) == 2
    cap = capsys.readouterr()
    d = json.loads(cap.out)
    assert set(d) == {"error", "type"} and d["error"] and cap.err == ""


def _raising(exc):
    def cmd(args):
        raise exc

    return cmd


@pytest.mark.parametrize(
    "exc, status, needle",
    [
        (RuntimeError("boom"), 1, "internal error: RuntimeError: boom"),
        (KeyboardInterrupt(), 130, "interrupted"),
        (OSError(28, "No space left on device"), 2, "No space left on device"),
        (OSError(36, "File name too long"), 2, "File name too long"),
        (MemoryError(), 2, "out of memory"),
        (Interrupted(15), 143, "ended by SIGTERM"),
        (Interrupted(1), 129, "ended by SIGHUP"),
        (RecursionError("deep"), 1, "internal error: RecursionError"),
    ],
)
def test_every_exception_is_one_line(monkeypatch, capsys, exc, status, needle):
    from pkm.cli import jacobian as jac

    monkeypatch.setattr(jac, "_cmd_jacobian", _raising(exc))
    assert main(["jacobian", "--case", "1"]) == status
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and needle in err and "Traceback" not in err, err


@pytest.mark.parametrize(
    "args",
    [["--case", "3", "--gamma1", "50"], ["--case", "1", "--length", "2"], ["--case", "2", "--rho1-limits", "0", "1"]],
)
def test_design_options_with_a_case_are_refused(args):
    rc, out, err = run("jacobian", *args)
    assert rc == 2 and "cannot apply with --case" in err and out == ""


def _c_world(r1: float, r2: float, length: float = 1.0) -> np.ndarray:
    """Point C of the paper's design from the test's own geometry: slider A at (-rho1, 0), B at
    (0, -rho2) (axes 90 deg apart, gamma1 = 45 deg), |AC| = |BC| = L, the working mode's branch
    (the intersection farther along x + y)."""
    a, b = np.array([-r1, 0.0]), np.array([0.0, -r2])
    d = b - a
    n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
    h = np.sqrt(length**2 - d @ d / 4)
    return max(((a + b) / 2 + h * n, (a + b) / 2 - h * n), key=lambda c: c.sum())


def test_json_kappa_o_is_the_condition_number_of_dC_drho(capsys):
    """kappa_o of `jacobian --json` vs the condition number of dC/d(rho1, rho2), central finite
    differences of the test's own circle intersection (kappa is invariant to the frame's rotation)."""
    rho1, rho2, e = 0.6, 0.2, 1e-6
    assert main(["jacobian", "--rho", str(rho1), str(rho2), "0", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(d["c_world"], _c_world(rho1, rho2), atol=1e-12)
    J = np.column_stack(
        [
            (_c_world(rho1 + e, rho2) - _c_world(rho1 - e, rho2)) / (2 * e),
            (_c_world(rho1, rho2 + e) - _c_world(rho1, rho2 - e)) / (2 * e),
        ]
    )
    s = np.linalg.svd(J, compute_uv=False)
    assert abs(d["kappa_o"] - s[0] / s[-1]) < 1e-6 * s[0] / s[-1]


def test_json_is_strict_when_kappa_o_is_infinite(monkeypatch, capsys):
    """At a serial singularity kappa_o = inf (not reachable in the paper's working mode within its
    limits, so the report is replaced): strict JSON prints null, never Infinity."""
    import pkm.reproduction.report_jacobian as rj

    real = rj.jacobian_report

    def singular(*a, **k):
        rep = real(*a, **k)
        return {**rep, "kappa_o": float("inf")}

    monkeypatch.setattr(rj, "jacobian_report", singular)
    assert main(["jacobian", "--rho", "0.6", "0.2", "0", "--json"]) == 0
    out = capsys.readouterr().out
    assert "Infinity" not in out and json.loads(out)["kappa_o"] is None


def test_every_option_has_help_and_every_command_an_example():
    from pkm.cli.main import build_parser

    p = build_parser()
    sub = next(a for a in p._actions if a.dest == "command")
    for name, sp in sub.choices.items():
        assert "Example: pkm-kinematics " + name in (sp.description or ""), name
        for a in sp._actions:
            if a.dest != "help":
                assert a.help, (name, a.dest)


def test_package_warnings_print_as_one_line_without_python_source(tmp_path):
    """A PkmWarning (here the idle motion of a coaxial five-bar) is one line on stderr, not Python's
    'file:line: PkmWarning' with the source line under it."""
    from . import closed_fixtures as F

    path = F.write(tmp_path, "coax", *F.coaxial_fivebar())
    argv = ["analyze", str(path), "--frame", "end_1", "--bounds", "nope", "0", "1", "--out", str(tmp_path / "o")]
    r = subprocess.run([sys.executable, "-m", "pkm.cli", *argv], capture_output=True, text=True, timeout=120)
    lines = r.stderr.splitlines()
    assert r.returncode == 2 and len(lines) == 2, r.stderr
    assert lines[0].startswith("pkm-kinematics: warning: ") and "idle motion" in lines[0] and "e1, e2" in lines[0]
    assert lines[1].startswith("pkm-kinematics: error: ") and "nope" in lines[1]
    assert "PkmWarning" not in r.stderr and ".py:" not in r.stderr
