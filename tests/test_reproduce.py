"""pkm-kinematics reproduce: every file, the report's keys, the paper's numbers, bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from pkm.reproduction.reproduce import FIGURES


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("paper")
    r = subprocess.run([sys.executable, "-m", "pkm.cli", "reproduce", "--out", str(d)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "20/20 agree" in r.stdout
    return d


def test_every_file_written(out):
    for f in (*FIGURES, "report.json", "report.md"):
        p = out / f
        assert p.is_file() and p.stat().st_size > 0, f
    for f in FIGURES:
        assert (out / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob(".partial-*"))


def test_report_keys_and_values(out):
    r = json.loads((out / "report.json").read_text())
    for k in ("1", "2", "3"):
        c = r["cases"][k]
        assert {"gamma_deg", "rho", "J_op", "kappa_op", "kappa_o"} <= set(c)
        assert np.array(c["J_op"]).shape == (2, 3)
        e = r["error_study"][k]
        assert {"abs_error_min", "abs_error_max", "ratio_min", "ratio_max"} <= set(e)
    assert {"gamma2_max_deg", "gamma2_deg", "gamma1_plus_deg", "gamma1_minus_deg"} <= set(r["isotropy"])
    assert {"area_Wo", "area_Wop", "l_t", "delta_rho3", "formula_area"} <= set(r["workspace"])
    assert r["cases"]["1"]["kappa_op"] == pytest.approx(2**0.5)
    assert r["cases"]["2"]["gamma_deg"][1] == pytest.approx(32.3049, abs=5e-5)
    assert r["isotropy"]["gamma2_max_deg"] == pytest.approx(32.765, abs=5e-4)
    assert r["all_agree"] is True
    md = (out / "report.md").read_text()
    assert "| J_op of case 2 (eq. 20)" in md and "**no**" not in md


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--gamma1", "95"], "gamma1"),
        (["--length", "0"], "L = 0"),
        (["--rho3-limits", "1", "-1"], "rho3: lower limit"),
    ],
)
def test_bad_design_exits_2_and_writes_nothing(tmp_path, extra, needle):
    d = tmp_path / "o"
    r = subprocess.run([sys.executable, "-m", "pkm.cli", "reproduce", "--out", str(d), *extra],
                       capture_output=True, text=True)
    assert r.returncode == 2 and needle in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not d.exists() or not any(d.iterdir())


def test_unwritable_out_exits_2(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    r = subprocess.run([sys.executable, "-m", "pkm.cli", "reproduce", "--out", str(f / "sub")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "cannot write to output folder" in r.stderr
    assert "Traceback" not in r.stderr


def test_failure_midway_leaves_no_report(tmp_path, monkeypatch):
    from pkm.reproduction import figures, reproduce

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(figures, "plot_case", boom)
    with pytest.raises(RuntimeError):
        reproduce.reproduce(tmp_path, progress=False, cell=0.04, map_resolution=51)
    assert list(tmp_path.iterdir()) == []
