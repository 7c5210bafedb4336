"""``synthesize``: a whole synthesis run and its output folder.

While it runs, every evaluation is appended, as it arrives, to the journal
``designs.journal.jsonl`` in the output folder (one JSON object per line, the
run's settings first), so an interrupted run keeps what it did; ``resume=True``
(``--resume``) replays the seeded optimiser with those evaluations and computes
only the missing ones. When the run ends the results are written all or nothing
(:func:`pkm.util.staging.staged_output`) and the journal is removed:

- ``synthesis.json``: the settings, the best design (one objective) or the Pareto
  set (several), objective values, constraint margins, counts of failed and
  infeasible designs with their reasons;
- ``designs.csv``: every evaluation (parameters, status, objectives, reason);
- ``convergence.png`` (one objective) or ``pareto.png`` (several);
- ``best.urdf`` and ``best.closures.yaml`` (none for a serial robot): the best
  design (the front's knee for several objectives), and its analysis figures
  (``workspace.png``, ``kappa_map.png``, ``best_configuration.png``) when the task
  has two rows;
- ``report.md``.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pkm.core.task import Task, parse_axes
from pkm.errors import PkmError
from pkm.synthesis.engine import Engine, key_of
from pkm.synthesis.evaluate import DEFAULT_GRID, Problem, score
from pkm.synthesis.objectives import SENSE
from pkm.synthesis.optimize import DEFAULT_BUDGET, differential_evolution, nsga2, pareto_mask
from pkm.synthesis.parametric import Parameter, builder_for
from pkm.synthesis.region import Region

__all__ = ["JOURNAL", "SCHEMA", "Result", "synthesize"]

SCHEMA = "pkm-kinematics/synthesis/1"
JOURNAL = "designs.journal.jsonl"
_MAX_BUDGET = 100_000


class Result(dict):
    """The ``synthesis.json`` document (a dict) with the evaluated records in ``.records``."""

    records: list[dict]


def _params(params) -> tuple[Parameter, ...]:
    out = []
    for p in params:
        if isinstance(p, Parameter):
            out.append(p)
        else:
            try:
                name, lo, hi = p
            except (TypeError, ValueError):
                raise PkmError(f"a parameter is (NAME, LO, HI), got {str(p)[:80]}") from None
            out.append(Parameter(str(name), lo, hi))
    return tuple(out)


class _Probe(Exception):
    """Leaves :func:`_probe`'s staging without writing anything."""


def _probe(out, force: bool) -> None:
    """Refuse a blocked or unusable output folder before any evaluation (nothing is written)."""
    from pkm.util.staging import staged_output

    try:
        with staged_output(out, ["synthesis.json", "designs.csv", "report.md"], force=force):
            raise _Probe
    except _Probe:
        pass


def _settings(problem: Problem, budget: int, seed: int) -> dict:
    t = problem.task
    return {
        "robot": problem.builder.describe(),  # type: ignore[attr-defined]
        "parameters": [{"name": p.name, "lo": p.lo, "hi": p.hi} for p in problem.parameters],
        "fixed": dict(problem.fixed),
        "task": {"frame": t.frame, "reference": t.reference, "rows": t.rows},
        "objectives": list(problem.objectives),
        "region": problem.region.as_dict() if problem.region is not None else None,
        "max_kappa": problem.max_kappa,
        "modes": problem.modes,
        "grid": problem.grid,
        "bounds": {k: list(v) for k, v in (problem.bounds or {}).items()},
        "size_expr": problem.size_expr,
        "budget": budget,
        "seed": seed,
        "optimizer": "differential_evolution+nelder_mead" if len(problem.objectives) == 1 else "nsga2",
    }


def _clean(v):
    """JSON-safe: non-finite floats -> None, numpy -> Python."""
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, np.integer):
        return int(v)
    return v


def _read_journal(path: Path, settings: dict) -> list[tuple[list, dict]]:
    lines = path.read_text(encoding="utf-8").splitlines()
    try:
        head = json.loads(lines[0]) if lines else {}
    except ValueError:
        head = {}
    if head.get("settings") != _clean(settings):
        raise PkmError(
            f"{path} is the journal of a run with other settings; resume it with the same options, "
            "or start over with --force"
        )
    out = []
    for line in lines[1:]:
        try:
            d = json.loads(line)
            out.append((d["x"], d["record"]))
        except (ValueError, KeyError):
            break  # the line being written when the run was interrupted
    return out


def _csv(problem: Problem, records: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["index", *problem.names, "status", *problem.objectives, "score", "mode", "seconds", "reason"])
    for i, r in enumerate(records):
        w.writerow(
            [
                i,
                *(repr(float(r["params"][n])) for n in problem.names),
                r["status"],
                *(
                    "" if r["objectives"].get(k) is None else repr(float(r["objectives"][k]))
                    for k in problem.objectives
                ),
                repr(score(problem, r)[0]),
                "" if r.get("mode") is None else " ".join(map(str, r["mode"])),
                r.get("seconds", ""),
                r.get("reason") or "",
            ]
        )
    return buf.getvalue()


def _figure(problem: Problem, records: list[dict], front: list[int], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    ok = [i for i, r in enumerate(records) if r["status"] == "ok"]
    objs = problem.objectives
    if len(objs) == 1:
        k = objs[0]
        vals = np.array([records[i]["objectives"][k] for i in ok], float)
        ax.scatter(ok, vals, s=8, color="0.6", label="evaluated designs")
        best, run = [], math.inf
        for i in range(len(records)):
            s = score(problem, records[i])[0]
            run = min(run, s)
            best.append(SENSE[k] * run if run < 1e5 else np.nan)
        ax.plot(range(len(records)), best, color="C0", label="best so far")
        ax.set_xlabel("evaluation")
        ax.set_ylabel(k)
        if k in ("isotropy", "kappa_max") and vals.size and np.nanmin(vals) > 0:
            ax.set_yscale("log")
        ax.set_title(f"convergence: {k} ({'min' if SENSE[k] > 0 else 'max'}imised)")
    else:
        a, b = objs[0], objs[1]
        X = np.array([[records[i]["objectives"][a], records[i]["objectives"][b]] for i in ok], float)
        if X.size:
            ax.scatter(X[:, 0], X[:, 1], s=8, color="0.6", label="evaluated designs")
        P = np.array([[records[i]["objectives"][a], records[i]["objectives"][b]] for i in front], float)
        if P.size:
            o = np.argsort(P[:, 0])
            ax.plot(P[o, 0], P[o, 1], "o-", color="C3", ms=4, label="Pareto front")
        ax.set_xlabel(a)
        ax.set_ylabel(b)
        ax.set_title("Pareto front" + (f" (first two of {len(objs)} objectives)" if len(objs) > 2 else ""))
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _report(doc: dict, files: list[str]) -> str:
    s = doc["settings"]
    lines = [
        "# Synthesis report",
        "",
        f"Robot: {s['robot']}; task: `{s['task']['frame']}` in `{s['task']['reference']}`, rows {s['task']['rows']}.",
        f"Objectives: {', '.join(s['objectives'])}; optimiser {s['optimizer']}, budget {s['budget']}, "
        f"seed {s['seed']}; modes {s['modes']}.",
        "",
        "| parameter | lo | hi |",
        "|---|---|---|",
        *(f"| {p['name']} | {p['lo']:.6g} | {p['hi']:.6g} |" for p in s["parameters"]),
        "",
    ]
    if s["region"]:
        r = s["region"]
        lines += [
            f"Region: {r['kind']} {r['values']} m, {r['points']} points checked "
            f"(resolution {r['resolution_m']:.4g} m), the worst point refined by Nelder-Mead"
            + (f"; kappa <= {s['max_kappa']:g} required." if s["max_kappa"] else "."),
            "",
        ]
    c = doc["counts"]
    lines += [
        f"Evaluations: {c['evaluations']} ({c['ok']} ok, {c['infeasible']} infeasible, {c['failed']} failed) "
        f"in {doc['seconds']:.1f} s on {doc['engine']}.",
        "",
    ]
    if doc["reasons"]:
        lines += ["| reason (numbers left out) | designs |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in doc["reasons"].items()]
        lines.append("")
    best = doc.get("best")
    if best:
        lines += ["## Best design" if len(s["objectives"]) == 1 else "## Exported design (the front's knee)", ""]
        lines += [f"- {k} = {v:.9g}" for k, v in best["params"].items()]
        lines += [f"- **{k}** = {v:.9g}" for k, v in best["objectives"].items() if v is not None]
        lines.append("")
    if doc.get("pareto"):
        objs = s["objectives"]
        lines += [
            f"## Pareto set ({len(doc['pareto'])} designs)",
            "",
            "| " + " | ".join([*doc["pareto"][0]["params"], *objs]) + " |",
            "|" + "---|" * (len(doc["pareto"][0]["params"]) + len(objs)),
        ]
        for d in doc["pareto"]:
            vals = [*d["params"].values(), *(d["objectives"][k] for k in objs)]
            lines.append("| " + " | ".join(f"{v:.6g}" for v in vals) + " |")
        lines.append("")
    lines += ["Files: " + ", ".join(f"`{f}`" for f in files), ""]
    return "\n".join(lines)


def synthesize(
    robot,
    params: Sequence,
    frame: str | None = None,
    reference: str | None = None,
    rows: str = "xy",
    objectives=("isotropy",),
    region: Region | None = None,
    max_kappa: float | None = None,
    modes: str = "home",
    out=None,
    budget: int = DEFAULT_BUDGET,
    seed: int = 0,
    workers: int | None = None,
    scheduler: str | None = None,
    grid: int = DEFAULT_GRID,
    bounds=None,
    fixed=None,
    size_expr: str | None = None,
    closures=None,
    resume: bool = False,
    force: bool = False,
    progress: bool = False,
) -> Result:
    """Dimensional synthesis of a parametric robot.

    Args:
        robot: A parametric robot: a xacro file (``<xacro:arg>`` are the parameters),
            ``"paper"`` (the assisted PKM: gamma1, theta1 in rad, length in m), a
            builder of :mod:`pkm.synthesis.parametric`, or a callable ``params -> robot``.
        params: The searched parameters: :class:`Parameter` or ``(name, lo, hi)`` (m or rad).
        frame: Task frame (default ``tool``).
        reference: Frame the task is measured in (default ``table`` for the paper's
            machine, else ``world``).
        rows: Task rows (``xy``, ``xyz`` or ``full``).
        objectives: One or more of isotropy, kappa_max, gci, workspace, size.
        region: The task region (:func:`pkm.synthesis.region.parse_region`), or None.
        max_kappa: Largest kappa allowed over the region.
        modes: ``"home"`` or ``"any"`` (the best mode of each design at the region).
        out: Output folder, or None to write nothing.
        budget: About how many designs to evaluate (the polish adds up to half as many again).
        seed: Seed of the optimiser (same inputs and seed: same designs).
        workers: Local Dask worker processes (default the CPU count; 0: this process).
        scheduler: Address of an existing Dask scheduler instead.
        grid: Samples per actuated joint of the workspace analyses.
        bounds: ``{joint: (lo, hi)}`` sampling bounds of the analyses (m or rad).
        fixed: Values of other parameters of the robot (default theirs).
        size_expr: Expression of the parameters for ``size`` (default the link lengths).
        closures: Sidecar of a xacro file (default found beside it).
        resume: Continue the interrupted run whose journal is in ``out``.
        force: Replace files of the same name in ``out`` (and a journal of other settings).
        progress: Draw a tqdm progress bar (designs/s) on stderr.

    Returns:
        The :class:`Result` (the ``synthesis.json`` document).

    Raises:
        PkmError: bad input (named), before any evaluation; nothing written then.
    """
    from pkm.paper.design import Design  # noqa: F401 - the paper's machine loads its seed with it
    from pkm.synthesis.parametric import PaperMachine

    builder = builder_for(robot, closures)
    paper = isinstance(builder, PaperMachine)
    task = Task(frame or "tool", reference or ("table" if paper else "world"), parse_axes(rows))
    if isinstance(budget, bool) or not isinstance(budget, int) or not 1 <= budget <= _MAX_BUDGET:
        raise PkmError(f"--budget must be an integer in [1, {_MAX_BUDGET}] evaluations, got {budget!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise PkmError(f"--seed must be an integer >= 0, got {seed!r}")
    problem = Problem(
        builder,
        _params(params),
        task,
        tuple(objectives) if not isinstance(objectives, str) else (objectives,),
        region,
        max_kappa,
        modes,
        grid,
        dict(bounds) if bounds else None,
        dict(fixed or {}),
        size_expr,
    )
    settings = _settings(problem, budget, seed)
    journal = Path(out) / JOURNAL if out is not None else None
    earlier: list[tuple[list, dict]] = []
    if journal is not None and journal.exists():
        if resume:
            earlier = _read_journal(journal, settings)
        elif not force:
            raise PkmError(f"{journal} holds an interrupted run: continue it with --resume, or start over with --force")
    elif resume:
        raise PkmError(f"--resume: no journal of an interrupted run in {out}")
    if out is not None:
        _probe(out, force)
    state: dict = {"fh": None, "new": 0}
    created = out is not None and not Path(out).exists()

    def on_record(x, rec):
        fh = state["fh"]
        if fh is not None:
            fh.write(json.dumps({"x": list(map(float, x)), "record": _clean(rec)}) + "\n")
            fh.flush()
            state["new"] += 1

    t0 = time.perf_counter()
    try:
        with Engine(workers, scheduler, progress, on_record) as engine:
            if journal is not None:  # opened once the engine runs: a cluster that fails leaves nothing
                journal.parent.mkdir(parents=True, exist_ok=True)
                fh = state["fh"] = open(journal, "w", encoding="utf-8")  # noqa: SIM115 - closed in finally
                fh.write(json.dumps({"settings": _clean(settings)}) + "\n")
                for x, r in earlier:
                    fh.write(json.dumps({"x": x, "record": _clean(r)}) + "\n")
                fh.flush()
            for x, r in earlier:
                engine.preload(x, r)
            where = engine.where
            if len(problem.objectives) == 1:
                opt = differential_evolution(problem, engine, budget, seed)
            else:
                opt = nsga2(problem, engine, budget, seed)
            cache = dict(engine.cache)
            asked = list(engine.order)
    except BaseException:
        if state["fh"] is not None:
            state["fh"].close()
            state["fh"] = None
            if journal is not None and not earlier and not state["new"]:  # nothing done: nothing kept
                journal.unlink(missing_ok=True)
                if created:
                    try:
                        Path(out).rmdir()
                    except OSError:
                        pass
        raise
    finally:
        if state["fh"] is not None:
            state["fh"].close()
    seconds = time.perf_counter() - t0
    # every distinct design, in the order the optimiser first asked for it (whatever the workers' order)
    records = [cache[k] for k in asked]
    doc = _document(problem, settings, records, opt, cache, seconds, where)
    if out is not None:
        _write(problem, doc, records, Path(out), force)
        assert journal is not None
        journal.unlink(missing_ok=True)
    res = Result(doc)
    res.records = records
    return res


def _kind(reason: str) -> str:
    """A reason without its numbers (``kappa # over the region exceeds --max-kappa #``): groups alike failures."""
    text = re.sub(r"\[[^\]]*\]", "[...]", str(reason))
    text = re.sub(r"(?<![\w-])[-+]?\d[\d.eE+-]*", "#", text)
    return " ".join(text.split()[:10])


def _document(problem, settings, records, opt, cache, seconds, where) -> dict:
    st = Counter(r["status"] for r in records)
    reasons = Counter(_kind(r["reason"]) for r in records if r["status"] != "ok" and r["reason"])
    doc: dict = {
        "schema": SCHEMA,
        "settings": _clean(settings),
        "counts": {
            "evaluations": len(records),
            "ok": st.get("ok", 0),
            "infeasible": st.get("infeasible", 0),
            "failed": st.get("failed", 0),
        },
        "reasons": dict(reasons.most_common(20)),
        "seconds": round(seconds, 3),
        "engine": where,
    }

    def entry(r):
        return _clean(
            {
                "params": r["params"],
                "objectives": r["objectives"],
                "margins": r.get("margins", {}),
                "mode": r.get("mode"),
                "status": r["status"],
            }
        )

    if len(problem.objectives) == 1:
        r = cache.get(key_of(opt["x"]))
        doc["optimizer"] = {k: v for k, v in opt.items() if k != "x"} | {"x": [float(v) for v in opt["x"]]}
        doc["best"] = entry(r) if r is not None and r["status"] == "ok" else None
        doc["pareto"] = None
    else:
        ok = [i for i, r in enumerate(records) if r["status"] == "ok"]
        F = np.array([score(problem, records[i]) for i in ok], float).reshape(len(ok), -1)
        front = [ok[i] for i in np.flatnonzero(pareto_mask(F))] if ok else []
        front.sort(key=lambda i: score(problem, records[i]))
        doc["optimizer"] = _clean(opt)
        doc["pareto"] = [entry(records[i]) | {"index": i} for i in front]
        if front:
            P = np.array([score(problem, records[i]) for i in front], float)
            span = np.ptp(P, axis=0)
            span[span == 0] = 1.0
            knee = int(np.argmin(np.linalg.norm((P - P.min(axis=0)) / span, axis=1)))
            doc["best"] = doc["pareto"][knee]
        else:
            doc["best"] = None
    return doc


def _write(problem: Problem, doc: dict, records: list[dict], out: Path, force: bool) -> None:
    from pkm.util.staging import staged_output

    fig = "convergence.png" if len(problem.objectives) == 1 else "pareto.png"
    names = ["designs.csv", fig]
    with staged_output(out, [*names, "synthesis.json", "report.md"], force=force) as stage:
        stage = Path(stage)
        (stage / "designs.csv").write_text(_csv(problem, records), encoding="utf-8")
        front = [d["index"] for d in doc["pareto"]] if doc.get("pareto") else []
        _figure(problem, records, front, stage / fig)
        files = ["synthesis.json", "designs.csv", fig]
        best = doc.get("best")
        if best:
            for fname, text in problem.builder.files(best["params"], "best").items():  # type: ignore[attr-defined]
                (stage / fname).write_text(text, encoding="utf-8")
                files.append(fname)
            files += _best_figures(problem, best["params"], stage, doc)
        files.append("report.md")
        doc["files"] = files
        (stage / "synthesis.json").write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n", encoding="utf-8")
        (stage / "report.md").write_text(_report(doc, files), encoding="utf-8")


def _best_figures(problem: Problem, params: dict, stage: Path, doc: dict) -> list[str]:
    """The analysis figures of the best design (rows xy), or [] saying why not in ``doc``."""
    if problem.task.rows != "xy":
        return []
    from pkm.analysis.figures import FIGURES, write_figures
    from pkm.analysis.pipeline import analyze

    t = problem.task
    try:
        robot = problem.builder.build({**dict(problem.fixed), **params})  # type: ignore[attr-defined]
        n = max(problem.grid, int(4000 ** (1 / max(1, len(robot.actuated)))))  # about 4000 samples
        a = analyze(robot, t.frame, t.reference, t.rows, grid=n, bounds=problem.bounds)
        write_figures(a, robot, stage)
    except Exception as exc:  # noqa: BLE001 - the figures are extras: say why, keep the results
        doc["best_figures_error"] = f"{type(exc).__name__}: {str(exc)[:200]}"
        return []
    return list(FIGURES)
