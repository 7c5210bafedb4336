"""Loader fuzzing: >= 500 mutated URDFs and sidecars give only pkm.errors, never a crash,
a hang or a half-built robot (see tests/fuzz_loader.py; run in a child process)."""

import json
import subprocess
import sys
from pathlib import Path


def test_mutated_inputs_only_raise_pkm_errors():
    script = Path(__file__).with_name("fuzz_loader.py")
    r = subprocess.run([sys.executable, str(script), "600", "20261212"], capture_output=True, text=True, timeout=600)
    last = r.stderr.strip().splitlines()[-1:] if r.stderr else []
    assert r.returncode == 0, f"fuzzer died (rc {r.returncode}) at {last}: {r.stderr[-2000:]}"
    res = json.loads(r.stdout.strip().splitlines()[-1])
    print(json.dumps({k: v for k, v in res.items() if k != "failures"}, indent=1))
    assert res["cases"] == 600
    assert not res["failures"], json.dumps(res["failures"][:5], indent=1)
    assert res["max_seconds"] < 10, "a case took too long (hang?)"
    assert res["rejected"] > 100 and res["loaded_works"] > 10
