"""Suites of closed-loop encounters: scenarios x behaviours x seeds x methods on the studies' executor.

A suite is a list of frozen ``SimTask`` specs; ``run_sim_task`` (module level, picklable) simulates one and
returns a JSON-safe record (its summary, one row per target, its re-plan latencies). The studies' executor
(``workbench.studies.executor.run_tasks``) runs them in this process, in local processes or on Dask, stores each
record in ``DIR/runs/<key>.json`` with its spec's digest, and ``--resume`` reuses every record whose spec is
unchanged. A worker keeps one planner per (method, options) and the no-traffic reference run per (scenario,
method, options, policy, settings), so a CasADi solver or the DP's move tables are built once per worker.
``write_suite`` writes ``results.csv`` (one row per run), ``targets.csv`` (one per run and target),
``report.md`` / ``report.html`` (``workbench.report.write_report``) with the tables per method and behaviour,
the checks of the issue's acceptance, every failure with its cause, and the figures.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..studies.tasks import TIMING_FIELDS, cached_method, scenario_from_toml

SIM_TIMING_FIELDS = TIMING_FIELDS + ("wall_time_s", "latency_p50_ms", "latency_p95_ms", "latency_max_ms",
                                     "solve_p50_ms", "first_plan_ms", "latencies_ms")
"""Record fields that are wall-clock times (they differ between runs of the same spec)."""

_REFERENCES: dict[str, Any] = {}


@dataclass(frozen=True)
class SimTask:
    """One closed-loop run of a suite (picklable; ``key`` unique within the suite)."""

    scenario_toml: str
    scenario_name: str
    method: str
    options: tuple[tuple[str, Any], ...]
    policy: str
    behaviour: str
    seed: int
    settings: dict = field(default_factory=dict, hash=False, compare=False)
    """``SimSettings`` overrides as a JSON-safe nested dict (``settings_from_dict``)."""
    maneuver: str | None = None

    @property
    def key(self) -> str:
        opts = "".join(f"_{k}={v}" for k, v in self.options)
        safe = "".join(c if c.isalnum() or c in "-_.=" else "-" for c in opts)
        return f"{self.scenario_name}__{self.method}{safe}__{self.policy}__{self.behaviour}__s{self.seed}"

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["scenario_sha256"] = hashlib.sha256(self.scenario_toml.encode()).hexdigest()
        d["options"] = [list(o) for o in self.options]
        return d


def settings_from_dict(data: dict):
    """``SimSettings`` from the JSON-safe overrides of a task (keys: radar, tracker, replan, behaviour, autopilot,
    each a dict of field values, and the scalar fields)."""
    from ..studies.arpa_errors import ArpaErrorModel
    from .run import SimSettings

    base = SimSettings()
    parts: dict[str, Any] = {}
    for name in ("tracker", "replan", "behaviour", "autopilot"):
        if name in data:
            parts[name] = dataclasses.replace(getattr(base, name), **data[name])
    if "radar" in data:
        radar = dict(data["radar"])
        errors = radar.pop("errors", None)
        r = dataclasses.replace(base.radar, **radar)
        if errors is not None:
            r = dataclasses.replace(r, errors=ArpaErrorModel(**errors))
        parts["radar"] = r
    for key in ("shape", "max_time_factor", "audit_deadband_deg"):
        if key in data:
            parts[key] = data[key]
    return dataclasses.replace(base, **parts)


def reference_run(task: SimTask):
    """The no-traffic run of a task's scenario, method, options, policy and settings, once per process."""
    from .run import no_traffic, simulate_encounter

    key = hashlib.sha256(json.dumps([task.scenario_toml, task.method, task.options, task.policy, task.settings,
                                     task.maneuver], sort_keys=True, default=str).encode()).hexdigest()
    ref = _REFERENCES.get(key)
    if ref is None:
        if len(_REFERENCES) > 64:
            _REFERENCES.clear()
        sc = scenario_from_toml(task.scenario_toml)
        ref = _REFERENCES[key] = simulate_encounter(
            no_traffic(sc), task.method, policy=task.policy, seed=0, settings=settings_from_dict(task.settings),
            maneuver=task.maneuver, method_object=cached_method(task.method, task.options), keep_plans=False)
    return ref


_OPEN_LOOP: dict[str, dict] = {}


def open_loop(task: SimTask) -> dict[str, Any]:
    """The method's own plan of the scenario from the exact initial data (the open loop), verified and audited:
    status, safety, COLREG score and compliance; once per process per (scenario, method, options, policy)."""
    from ..pipeline import solve_and_verify
    from ..problem import compile_problem

    key = hashlib.sha256(json.dumps([task.scenario_toml, task.method, task.options, task.policy, task.maneuver,
                                     task.settings.get("shape", "ellipse")], default=str).encode()).hexdigest()
    out = _OPEN_LOOP.get(key)
    if out is None:
        sc = scenario_from_toml(task.scenario_toml)
        pb = compile_problem(sc, task.settings.get("shape", "ellipse"), maneuver=task.maneuver, policy=task.policy)
        plan = solve_and_verify(pb, cached_method(task.method, task.options))
        a = plan.verification.colreg if plan.verification is not None else None
        out = _OPEN_LOOP[key] = {"open_loop_status": plan.status.value,
                                 "open_loop_safe": bool(plan.verification.safe) if plan.verification else False,
                                 "open_loop_colreg_score": a.score if a is not None else math.nan,
                                 "open_loop_compliant": bool(a.compliant) if a is not None else False}
    return dict(out)


def run_sim_task(task: SimTask) -> dict[str, Any]:
    """Simulate one task and return its JSON-safe record (summary, targets, latencies)."""
    from .metrics import encounter_metrics
    from .run import simulate_encounter

    clock = time.perf_counter()
    sc = scenario_from_toml(task.scenario_toml)
    result = simulate_encounter(sc, task.method, policy=task.policy, behaviour=task.behaviour, seed=task.seed,
                                settings=settings_from_dict(task.settings), maneuver=task.maneuver,
                                method_object=cached_method(task.method, task.options), keep_plans=False)
    metrics = encounter_metrics(result, reference_run(task))
    summary = dict(metrics["summary"])
    summary.update(open_loop(task))
    summary.update(behaviour=task.behaviour, task_time_s=time.perf_counter() - clock)
    return {"summary": summary, "targets": metrics["targets"],
            "latencies_ms": [1e3 * r.latency_s for r in result.replans[1:]],
            "latency_starts": [r.start for r in result.replans[1:]],
            "latency_warm": [bool(r.warm) for r in result.replans[1:]]}


def build_tasks(scenario_files: list[str], methods: list[str], options: dict[str, dict], policy: str,
                behaviours: list[str], seeds: list[int], settings: dict, maneuver: str | None = None) -> list[SimTask]:
    """Every (scenario, method, behaviour, seed) task, scenario outermost, seed innermost."""
    from ..scenario import load_scenario

    out = []
    for path in scenario_files:
        sc = load_scenario(path)
        text = Path(path).read_text(encoding="utf-8-sig")
        for m in methods:
            opts = tuple(sorted((k, v) for k, v in options.get(m, {}).items()))
            for b in behaviours:
                for s in seeds:
                    out.append(SimTask(text, sc.name, m, opts, policy, b, int(s), settings, maneuver))
    return out


# ----------------------------------------------------------------------------------------------- tables
def results_frame(records: list[dict]):
    """One row per run (the records' summaries) as a pandas DataFrame."""
    import pandas as pd

    return pd.DataFrame([r["summary"] for r in records])


def targets_frame(records: list[dict]):
    import pandas as pd

    rows = []
    for r in records:
        s = r["summary"]
        for t in r["targets"]:
            rows.append({"scenario": s["scenario"], "method": s["method"], "policy": s["policy"],
                         "behaviour": s["behaviour"], "seed": s["seed"], **t})
    return pd.DataFrame(rows)


def _pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else math.nan


def method_table(df, records) -> tuple[list[str], list[list[str]]]:
    """Per method and behaviour: runs, reached, collisions, near misses, runs with a Ds entry, audit compliant,
    mean score, median time and distance lost, re-plans, runs with a close-quarters decision, pooled latency
    percentiles."""
    from ..report import fmt

    head = ["method", "behaviour", "runs", "reached", "collisions", "near misses", "runs inside Ds",
            "audit compliant", "mean COLREG score", "time lost (s, median)", "distance lost (nm, median)",
            "re-plans (median)", "runs with close-quarters decisions", "latency p50 / p95 / max (ms)"]
    rows = []
    for (m, b), g in df.groupby(["method", "behaviour"], sort=False):
        lat = [x for r in records if r["summary"]["method"] == m and r["summary"]["behaviour"] == b
               for x in r["latencies_ms"]]
        rows.append([m, b, str(len(g)), str(int(g["reached"].sum())), str(int(g["collisions"].sum())),
                     str(int(g["near_misses"].sum())), str(int((g["ds_entries"] > 0).sum())),
                     f"{int(g['colreg_compliant'].sum())} of {len(g)}", fmt(float(g["colreg_score"].mean()), 3),
                     fmt(float(g["time_lost_s"].median()), 1), fmt(float(g["distance_lost_nm"].median()), 3),
                     fmt(float(g["replans"].median()), 0),
                     str(int((g["replans_close_quarters"] > 0).sum())) if "replans_close_quarters" in g else "-",
                     f"{fmt(_pct(lat, 50), 0)} / {fmt(_pct(lat, 95), 0)} / {fmt(max(lat) if lat else math.nan, 0)}"])
    return head, rows


def scenario_table(df) -> tuple[list[str], list[list[str]]]:
    """Per scenario, method and behaviour: the smallest distance over the seeds and how many runs were
    compliant."""
    from ..report import fmt

    head = ["scenario", "method", "behaviour", "min distance (nm)", "compliant", "open loop compliant", "collisions",
            "mean time lost (s)"]
    rows = []
    for (s, m, b), g in df.groupby(["scenario", "method", "behaviour"], sort=False):
        ol = "-" if "open_loop_compliant" not in g else ("yes" if bool(g["open_loop_compliant"].iloc[0]) else
                                                       f"no ({g['open_loop_status'].iloc[0]})")
        rows.append([s, m, b, fmt(float(g["min_distance_nm"].min()), 3), f"{int(g['colreg_compliant'].sum())}/{len(g)}",
                     ol, str(int(g["collisions"].sum())), fmt(float(g["time_lost_s"].mean()), 1)])
    return head, rows


def failure_table(df) -> tuple[list[str], list[list[str]]]:
    head = ["scenario", "method", "behaviour", "seed", "min distance (nm)", "cause"]
    rows = [[r["scenario"], r["method"], r["behaviour"], str(r["seed"]), f"{r['min_distance_nm']:.3f}", r["failure"]]
            for _, r in df.iterrows() if r["failure"]]
    return head, rows


def acceptance_lines(df) -> list[str]:
    """The issue's acceptance on the suite: zero collisions and zero Ds entries for dp and collocation under
    colreg (Imazu scenarios), the audit passed on every cv / colreg encounter; random failures listed below."""
    lines = []
    sub = df[df["scenario"].str.startswith("imazu") & (df["policy"] == "colreg")]
    for m in ("dp", "collocation"):
        g = sub[sub["method"] == m]
        if not len(g):
            continue
        coll, inside = int(g["collisions"].sum()), int((g["ds_entries"] > 0).sum())
        rule = g[g["behaviour"].isin(["cv", "colreg"])]
        ok = int(rule["colreg_compliant"].sum())
        verdict = "met" if coll == 0 and inside == 0 and ok == len(rule) else "NOT met"
        lines.append(f"{m}: {len(g)} Imazu runs under colreg: {coll} collisions, {inside} runs inside Ds of a true "
                     f"target; the audit passed {ok} of {len(rule)} cv/colreg encounters: {verdict}.")
        if "open_loop_compliant" in g:
            ol = g.drop_duplicates("scenario")
            bad = sorted(ol.loc[~ol["open_loop_compliant"].astype(bool), "scenario"])
            on_good = rule[rule["scenario"].isin(set(ol["scenario"]) - set(bad))]
            not_ok = f" (not: {', '.join(bad)})" if bad else ""
            lines.append(f"{m}'s own plan from the exact initial data (open loop) passes the audit on "
                         f"{len(ol) - len(bad)} of {len(ol)} Imazu scenarios{not_ok}"
                         f"; on those the closed loop passed {int(on_good['colreg_compliant'].sum())} of "
                         f"{len(on_good)} cv/colreg encounters.")
    return lines


def figures(df, records) -> list:
    """The suite's figures (``workbench.plots.sim_plots.plot_metric_by_group``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..plots.sim_plots import plot_metric_by_group
    from ..report import Figure, fig_bytes

    out = []
    groups = {f"{m}/{b}": g["min_distance_nm"].to_numpy(float) for (m, b), g in df.groupby(["method", "behaviour"],
                                                                                             sort=False)}
    ds = float(df["ds_nm"].iloc[0]) if "ds_nm" in df and df["ds_nm"].nunique() == 1 else None
    fig, ax = plt.subplots(figsize=(8, 4))
    plot_metric_by_group(ax, groups, ylabel="closest approach to a true target (nm)", line=ds, line_label="Ds")
    fig.tight_layout()
    out.append(Figure("min_distance", "Closest approach to any true target per run, by method and behaviour",
                      fig_bytes(fig)))
    fig, ax = plt.subplots(figsize=(8, 4))
    plot_metric_by_group(ax, {k: df.loc[(df["method"] + "/" + df["behaviour"]) == k, "time_lost_s"].to_numpy(float)
                              for k in groups}, ylabel="time lost against the no-traffic run (s)")
    fig.tight_layout()
    out.append(Figure("time_lost", "Time lost at the stage line against the no-traffic run", fig_bytes(fig)))
    fig, ax = plt.subplots(figsize=(8, 4))
    lat: dict[str, list[float]] = {}
    for r in records:
        lat.setdefault(r["summary"]["method"], []).extend(r["latencies_ms"])
    plot_metric_by_group(ax, {k: np.asarray(v) for k, v in lat.items()}, ylabel="re-plan latency (ms)")
    ax.set_yscale("log")
    fig.tight_layout()
    out.append(Figure("latency", "Wall-clock latency of every re-plan after the first plan, by method",
                      fig_bytes(fig)))
    return out


def write_suite(records: list[dict], out: Path, title: str, command: str, elapsed_s: float, stats: dict) -> tuple:
    """results.csv, targets.csv, report.md / report.html and study.json of a finished suite."""
    from ..fileio import jsonable, write_json_atomic, write_text_atomic
    from ..report import Section, write_report

    df = results_frame(records)
    write_text_atomic(out / "results.csv", df.drop(columns=[c for c in ("wall_time_s", "task_time_s")
                                                            if c in df.columns]).to_csv(index=False))
    write_text_atomic(out / "targets.csv", targets_frame(records).to_csv(index=False))
    fails = failure_table(df)
    sections = [
        Section("Summary", [f"{len(df)} closed-loop runs: {df['scenario'].nunique()} scenarios x "
                            f"{df['behaviour'].nunique()} behaviours x {df['seed'].nunique()} seeds x "
                            f"{df['method'].nunique()} methods ({', '.join(sorted(df['method'].unique()))}), policy "
                            f"{', '.join(sorted(df['policy'].unique()))}. Distances, Ds entries, near misses and "
                            "collisions are against the TRUE targets; the COLREG audit judges the executed track "
                            "against the targets as they moved; time and distance are lost against the same loop "
                            "without traffic. Latencies are wall-clock times of the re-plans after the first plan "
                            "(problem from the tracks, the method, the splice).",
                            f"Command: `{command}`", f"Wall time {elapsed_s:.0f} s ({stats.get('computed', 0)} runs "
                            f"computed, {stats.get('reused', 0)} reused, {stats.get('jobs', 1)} workers)."],
                [method_table(df, records)], figures(df, records)),
        Section("Acceptance (issue 17)", acceptance_lines(df), [], []),
        Section("Failures and their causes", ["Every run with a collision, a near miss, a pass inside Ds, a COLREG "
                                              "finding or no arrival, with the targets and what they did."
                                              if fails[1] else "None."], [fails] if fails[1] else [], []),
        Section("Per scenario", [], [scenario_table(df)], []),
    ]
    html_path, md_path = write_report(out, title, sections)
    write_json_atomic(out / "study.json", jsonable({"kind": "simulate", "runs": len(df), "command": command,
                                                    "elapsed_s": elapsed_s, **stats}))
    return html_path, md_path
