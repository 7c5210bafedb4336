"""pkm-kinematics jacobian: output, JSON keys, both methods, errors with status 2."""

import json
import subprocess
import sys

import numpy as np
import pytest

from pkm.cli.main import main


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
        assert main(["jacobian", "--rho", "0.7", "0.9", "-0.2", "--gamma1", "50", "--theta1", "10", "--json", "--method", m]) == 0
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
        (["nope"], "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_one_line(args, needle):
    rc, out, err = run(*args)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pkm-kinematics: error:") and needle in lines[0], err
    assert "Traceback" not in err
