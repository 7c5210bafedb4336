"""Run the hostile corpus in child processes, in batches, with timeouts and memory limits.

A child that dies (segfault, abort, out of memory) or stops answering is killed; the case it was
running is recorded as mishandled and the rest of its batch goes on in a new child. ``python -m
tests.hostile.run`` prints the counts and every mishandled case.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

__all__ = ["run_corpus"]

ROOT = Path(__file__).resolve().parents[2]


def _run_batch(cases: list[dict], workroot: Path, results: dict, lock: threading.Lock) -> None:
    todo = list(cases)
    by_id = {c["id"]: c for c in cases}
    while todo:
        with tempfile.TemporaryDirectory(prefix="hostile-batch-") as tmp:
            cf, rf = Path(tmp) / "cases.json", Path(tmp) / "results.jsonl"
            cf.write_text(json.dumps(todo))
            rf.write_text("")
            env = dict(
                os.environ,
                PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
                MPLBACKEND="Agg",
                PYTHONFAULTHANDLER="",
            )
            p = subprocess.Popen(
                [sys.executable, "-m", "tests.hostile.child", str(cf), str(rf), str(workroot)],
                cwd=workroot,
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
            current, started, seen = None, time.monotonic() + 30.0, 0  # 30 s to import
            done_ids = []
            while True:
                lines = rf.read_text().splitlines()
                for ln in lines[seen:]:
                    d = json.loads(ln)
                    if "start" in d:
                        current, started = d["start"], time.monotonic()
                    else:
                        with lock:
                            results[d["id"]] = d
                        done_ids.append(d["id"])
                        current = None
                seen = len(lines)
                rc = p.poll()
                limit = (by_id[current]["timeout"] + 15.0) if current else 30.0
                if rc is not None or time.monotonic() - started > limit:
                    if rc is None:
                        os.killpg(p.pid, 9)
                        p.wait()
                        why = f"hang: killed after {limit:.0f} s"
                    else:
                        why = f"process died (status {rc})"
                    # read what was written before the end
                    lines = rf.read_text().splitlines()
                    for ln in lines[seen:]:
                        d = json.loads(ln)
                        if "start" in d:
                            current = d["start"]
                        else:
                            with lock:
                                results[d["id"]] = d
                            done_ids.append(d["id"])
                            current = None
                    break
                time.sleep(0.05)
            done = set(done_ids)
            if current is not None and current not in done:
                with lock:
                    results[current] = {
                        "id": current,
                        "ok": False,
                        "why": why if rc != 0 else "process ended early",
                        "seconds": None,
                    }
                done.add(current)
            elif rc == 0:
                pass
            elif current is None and len(done) < len(todo):  # died before starting anything: count the first
                first = todo[0]["id"]
                with lock:
                    results[first] = {"id": first, "ok": False, "why": why, "seconds": None}
                done.add(first)
            todo = [c for c in todo if c["id"] not in done]
            # kill anything the child left in its session
            try:
                os.killpg(p.pid, 9)
            except (ProcessLookupError, PermissionError):
                pass


def run_corpus(cases: list[dict], jobs: int = 2, batch: int = 300) -> dict:
    """Run every case; returns ``{id: {"ok", "why", "seconds"}}``."""
    with tempfile.TemporaryDirectory(prefix="hostile-work-") as work:
        work = Path(work)
        shared = [c for c in cases if not c["isolate"]]
        big = [shared[i : i + batch] for i in range(0, len(shared), batch)]
        iso = sorted(([c] for c in cases if c["isolate"]), key=lambda b: -b[0]["timeout"])
        batches = []  # interleaved: the slow isolated cases run beside the batches
        for i in range(max(len(big), len(iso))):
            batches += big[i : i + 1] + iso[i : i + 1]
        results: dict = {}
        lock = threading.Lock()
        queue = list(batches)

        def worker():
            while True:
                with lock:
                    if not queue:
                        return
                    b = queue.pop(0)
                _run_batch(b, work, results, lock)

        threads = [threading.Thread(target=worker) for _ in range(jobs)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    missing = [c["id"] for c in cases if c["id"] not in results]
    for m in missing:
        results[m] = {"id": m, "ok": False, "why": "never ran", "seconds": None}
    return results


def summary(cases, results) -> dict:
    by = {}
    for c in cases:
        k = (c["cat"], c["owner"])
        d = by.setdefault(k, [0, 0])
        d[0] += 1
        d[1] += 0 if results[c["id"]]["ok"] else 1
    return by


if __name__ == "__main__":
    from tests.hostile.corpus import generate

    t0 = time.monotonic()
    cases = generate()
    only = sys.argv[1] if len(sys.argv) > 1 else None
    if only:
        cases = [c for c in cases if only in c["id"] or only == c["owner"] or only == c["cat"]]
    res = run_corpus(cases)
    if os.environ.get("HOSTILE_RESULTS"):
        Path(os.environ["HOSTILE_RESULTS"]).write_text(json.dumps(res))
    by = summary(cases, res)
    for (cat, owner), (n, bad) in sorted(by.items()):
        print(f"{cat:18s} {owner:14s} {n:5d} cases, {bad:4d} mishandled")
    print(
        f"total {len(cases)} cases, {sum(not r['ok'] for r in res.values())} mishandled, {time.monotonic() - t0:.1f} s"
    )
    slow = sorted((r for r in res.values() if r.get("seconds")), key=lambda r: -r["seconds"])[:8]
    print("slowest:", ", ".join(f"{r['id']} {r['seconds']:.1f}s" for r in slow))
    for c in cases:
        r = res[c["id"]]
        if not r["ok"]:
            what = c.get("code") or c.get("argv") or c.get("script")
            print(f"MISHANDLED {c['id']} [{c['owner']}] {str(what)[:150]!r}: {r['why'][:250]}")
