"""Loader fuzzing, run in a child process (a crash of the interpreter then fails the test
instead of killing pytest): mutated URDFs and closure sidecars through pkm.load.

Usage: python tests/fuzz_loader.py N SEED  -> prints one JSON line with the counts.
Each outcome must be a loaded robot that works (forward + jacobian, or a
pkm.errors exception from them) or a pkm.errors exception from the loader.
"""

from __future__ import annotations

import json
import random
import sys
import tempfile
import time
import traceback
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import yaml

import pkm
from pkm.describe.assets import asset_dir

JUNK_VALUES = ["abc", "nan", "", "1e999", "-1", "0", "inf", "1 2", "-1e-300", "0x10", "\u00e9", "3.14159 0 0 0"]


def _mutate_urdf(text: str, rng: random.Random) -> tuple[str, str]:
    op = rng.choice(["delete", "rename", "value", "truncate", "binary", "empty", "swap", "duplicate"])
    if op == "truncate":
        return op, text[: rng.randrange(len(text))]
    if op == "binary":
        i = rng.randrange(len(text))
        return op, text[:i] + "".join(chr(rng.randrange(0, 256)) for _ in range(rng.randrange(1, 40))) + text[i:]
    if op == "empty":
        return op, rng.choice(["", " ", "<robot/>", "<robot name='x'></robot>", "\x00" * 10])
    root = ET.fromstring(text)
    nodes = list(root.iter())
    if op == "delete":
        parent = rng.choice([n for n in nodes if len(n)])
        parent.remove(rng.choice(list(parent)))
    elif op == "rename":
        cand = [n for n in nodes if "name" in n.attrib or "link" in n.attrib]
        n = rng.choice(cand)
        key = "name" if "name" in n.attrib else "link"
        n.attrib[key] = rng.choice(["nowhere", "base_link", "tool", "rho1", "slider1", ""])
    elif op == "value":
        n = rng.choice([n for n in nodes if n.attrib])
        k = rng.choice(list(n.attrib))
        n.attrib[k] = rng.choice(JUNK_VALUES)
    elif op == "swap":
        joints = [n for n in nodes if n.tag == "joint"]
        j = rng.choice(joints)
        p, c = j.find("parent"), j.find("child")
        if p is not None and c is not None:
            p.attrib["link"], c.attrib["link"] = c.attrib["link"], p.attrib["link"]
    elif op == "duplicate":
        n = rng.choice([n for n in list(root) if n.tag in ("link", "joint")])
        root.append(n)
    return op, ET.tostring(root, encoding="unicode")


def _mutate_sidecar(text: str, rng: random.Random) -> tuple[str, str]:
    op = rng.choice(
        [
            "delete_key",
            "wrong_type",
            "unknown_frame",
            "unknown_joint",
            "lengths",
            "bad_type",
            "junk",
            "binary",
            "empty",
            "design",
        ]
    )
    if op == "junk":
        return op, rng.choice(["closed_loop: [[a, b]", ": : :", "[1, 2", "{a: 1", "closed_loop: *x", "- - -\n  x: ["])
    if op == "binary":
        return op, "".join(chr(rng.randrange(0, 256)) for _ in range(rng.randrange(1, 200)))
    if op == "empty":
        return op, rng.choice(["", "null", "[]", "42", "closed_loop:"])
    doc = yaml.safe_load(text)
    keys = ["closed_loop", "type", "name_mot", "design"]
    if op == "delete_key":
        doc.pop(rng.choice(keys), None)
    elif op == "wrong_type":
        doc[rng.choice(keys)] = rng.choice([1, "x", None, {"a": 1}, [1, 2], [[1, 2]], 3.5, True])
    elif op == "unknown_frame":
        doc["closed_loop"] = [[rng.choice(["tool", "nope"]), rng.choice(["C_BC", "ghost", "tool", "base_link"])]]
    elif op == "unknown_joint":
        doc["name_mot"] = rng.sample(["rho1", "rho2", "rho3", "joint_A", "bogus", "joint_tool"], rng.randrange(0, 5))
    elif op == "lengths":
        doc["type"] = ["3d"] * rng.randrange(0, 4)
    elif op == "bad_type":
        doc["type"] = [rng.choice(["4d", "3D", "6d", "", "point", 3])]
    elif op == "design":
        doc["design"] = rng.choice(
            [
                {"gamma1_deg": 100},
                {"gamma1_deg": "x"},
                [],
                {"gamma1_deg": 45, "theta1_deg": 45, "length": -1, "rho_limits": [[0, 1]] * 3, "table": True},
                None,
            ]
        )
    return op, yaml.safe_dump(doc)


def _exercise(robot) -> str:
    """Use a loaded robot: it must work or refuse with a pkm error."""
    lo = np.where(np.isfinite(robot.lower), robot.lower, -1.0)
    hi = np.where(np.isfinite(robot.upper), robot.upper, 1.0)
    try:
        q = robot.forward((lo + hi) / 2)
        if robot.constraint_models:
            assert np.linalg.norm(robot.constraint_residual(q)) <= 1e-10, "half-closed loop returned"
        J = robot.jacobian(q, frame=robot.model.frames[-1].name, reference="world", rows="xy")
        assert np.all(np.isfinite(J)), "non-finite Jacobian returned"
        return "works"
    except pkm.PkmError:
        return "refuses"


def main(n: int, seed: int) -> dict:
    rng = random.Random(seed)
    base_urdf = (asset_dir() / "assisted_pkm.urdf").read_text()
    base_side = (asset_dir() / "assisted_pkm.closures.yaml").read_text()
    counts = {
        "cases": 0,
        "rejected": 0,
        "loaded_works": 0,
        "loaded_refuses": 0,
        "failures": [],
        "ops": {},
        "max_seconds": 0.0,
    }
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(n):
            which = "urdf" if i % 2 == 0 else "sidecar"
            urdf, side = base_urdf, base_side
            if which == "urdf":
                op, urdf = _mutate_urdf(base_urdf, rng)
            else:
                op, side = _mutate_sidecar(base_side, rng)
            key = f"{which}:{op}"
            counts["ops"][key] = counts["ops"].get(key, 0) + 1
            d = Path(tmp) / f"c{i}"
            d.mkdir()
            (d / "m.urdf").write_bytes(urdf.encode("utf-8", "surrogatepass"))
            (d / "m.closures.yaml").write_bytes(side.encode("utf-8", "surrogatepass"))
            print(f"case {i} {key}", file=sys.stderr, flush=True)
            t0 = time.perf_counter()
            try:
                robot = pkm.load(d / "m.urdf")
                counts["loaded_" + _exercise(robot)] += 1
            except pkm.PkmError as exc:
                msg = str(exc)
                if "m.urdf" not in msg and "m.closures.yaml" not in msg and "name_mot" not in msg:
                    counts["failures"].append({"case": i, "op": key, "error": f"message names no file: {msg}"})
                counts["rejected"] += 1
            except BaseException as exc:  # anything else is a defect
                counts["failures"].append(
                    {
                        "case": i,
                        "op": key,
                        "error": f"{type(exc).__name__}: {exc}",
                        "trace": traceback.format_exc()[-800:],
                    }
                )
            counts["max_seconds"] = max(counts["max_seconds"], time.perf_counter() - t0)
            counts["cases"] += 1
    return counts


if __name__ == "__main__":
    print(json.dumps(main(int(sys.argv[1]), int(sys.argv[2]))))
