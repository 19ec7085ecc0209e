"""What a closed-loop encounter achieved: distances to the true targets, the COLREG audit, time lost, latencies.

Everything is judged against the TRUE targets as they moved (``SimResult.targets``), never the tracks:

- per target: the minimum distance (exact for relative motion linear between the 1 s samples, as the audit),
  the number of Ds entries (separate intervals with the distance below Ds), near miss and collision (the
  audit's hull-based distances), and the audit's verdict of her encounter;
- the COLREG audit of the whole encounter: ``workbench.colreg.audit_trajectory`` of the executed own
  trajectory against every target's sampled motion (targets that manoeuvre are judged as they moved);
- time and distance lost against the no-traffic run (the same method and loop with no targets): arrival time
  at the stage line and path length (m) to it;
- re-plans: how many, why, how many were taken, failed or over budget, and the wall-clock latency of the
  re-plans after the first plan (p50 / p95 / max, ms).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import units
from ..colreg.audit import audit_trajectory
from ..colreg.params import ColregParams
from ..colreg.targets import TargetMotion
from .run import SimResult


def path_length_m(plan) -> float:
    """Length (m) of a plan's path (polyline of its samples)."""
    if plan.n_samples < 2:
        return math.nan
    return float(np.hypot(np.diff(plan.x_m), np.diff(plan.y_m)).sum())


def ds_entries(distance_m: np.ndarray, ds_m: float) -> int:
    """Number of separate intervals in which a sampled distance (n,) is below ds_m."""
    inside = np.asarray(distance_m) < ds_m
    return int(inside[0]) + int(np.count_nonzero(inside[1:] & ~inside[:-1])) if inside.size else 0


def target_motions(result: SimResult) -> list[TargetMotion]:
    """Each true target's motion at the record times (for the audit)."""
    sc = {t.id: t for t in result.scenario.targets}
    out = []
    for j, tid in enumerate(result.target_ids):
        tr = result.targets[:, j]
        out.append(TargetMotion(id=int(tid), t_s=result.t_s, x_m=tr[:, 0], y_m=tr[:, 1], vx_ms=tr[:, 2],
                                vy_ms=tr[:, 3], length_m=float(sc[tid].length_m), width_m=float(sc[tid].width_m),
                                stationary=bool(sc[tid].speed_kn < 0.1)))
    return out


def latency_ms(values_s) -> dict[str, float]:
    """p50, p95 and max (ms) of wall-clock latencies (s); NaN without any."""
    v = np.asarray(list(values_s), float) * 1e3
    if v.size == 0:
        return {"p50": math.nan, "p95": math.nan, "max": math.nan}
    return {"p50": float(np.percentile(v, 50)), "p95": float(np.percentile(v, 95)), "max": float(v.max())}


def encounter_metrics(result: SimResult, reference: SimResult | None = None) -> dict[str, Any]:
    """The run's metrics as a JSON-ready dict (units in the keys): "summary" (one row) and "targets" (one row per
    target); ``reference`` is the no-traffic run for time and distance lost."""
    ex = result.executed
    sc = result.scenario
    ds = units.nm_to_m(sc.conditions.safe_distance_nm)
    # the recorded samples at the record times (the executed plan's last sample is moved onto the stage line)
    t, x, y, psi, v = result.t_s, result.own[:, 0], result.own[:, 1], result.own[:, 2], result.own[:, 4]
    audit = None
    audit_error = ""
    motions = target_motions(result)
    if t.size >= 2:
        try:
            params = ColregParams(course_deadband_deg=result.settings.audit_deadband_deg)
            audit = audit_trajectory(t, x, y, psi, v, motions, visibility=sc.conditions.visibility, ds_m=ds,
                                     own_length_m=own_ship_length(result), own_beam_m=own_ship_beam(result),
                                     params=params)
        except Exception as exc:  # noqa: BLE001 - an audit that cannot judge is reported, not a crash
            audit_error = f"{type(exc).__name__}: {exc}"
    rows = []
    for j, tid in enumerate(result.target_ids):
        d = np.hypot(result.targets[:, j, 0] - x, result.targets[:, j, 1] - y)
        verdict = audit.encounter(int(tid)) if audit is not None else None
        rows.append({
            "id": int(tid), "behaviour": result.behaviours[j],
            "min_distance_nm": units.m_to_nm(verdict.min_distance_m) if verdict else units.m_to_nm(float(d.min())),
            "t_min_distance_s": verdict.t_min_distance_s if verdict else float(t[int(np.argmin(d))]),
            "ds_entries": ds_entries(d, ds),
            "closer_than_ds": bool(verdict.closer_than_ds) if verdict else bool(d.min() < ds),
            "near_miss": bool(verdict.near_miss) if verdict else False,
            "collision": bool(verdict.collision) if verdict else False,
            "encounter": verdict.encounter.value if verdict else "", "role": verdict.role.value if verdict else "",
            "pass_side": verdict.pass_side.value if verdict else "",
            "colreg_score": verdict.score if verdict else math.nan,
            "colreg_compliant": bool(verdict.compliant) if verdict else False,
            "rules_broken": " ".join(sorted({f.rule for f in verdict.findings})) if verdict else "",
            "findings": "; ".join(f"rule {f.rule}: {f.reason}" for f in verdict.findings) if verdict else "",
            "behaviour_modes": " > ".join(m for _, m in result.modes[j]),
        })
    replans = result.replans[1:]
    taken = [r for r in replans if r.accepted]
    reasons: dict[str, int] = {}
    for r in replans:
        key = r.reason.split(";")[0]
        key = "acquired" if key.endswith("acquired") else "lost" if key.endswith("lost") else \
            "course/speed change" if "changed course" in key else "zone entry" if key.startswith(("zone", "inside")) \
            else key
        reasons[key] = reasons.get(key, 0) + 1
    lat = latency_ms(r.latency_s for r in replans)
    solve = latency_ms(r.solve_s for r in replans)
    length = path_length_m(ex)
    summary: dict[str, Any] = {
        "scenario": sc.name, "method": result.method, "policy": result.policy, "seed": result.seed,
        "ds_nm": sc.conditions.safe_distance_nm,
        "behaviours": " ".join(sorted(set(result.behaviours))) or "none",
        "reached": bool(result.reached), "arrival_s": ex.t_opt_s, "J_s": ex.J_s, "d_nm": units.m_to_nm(ex.deviation_m),
        "path_nm": units.m_to_nm(length),
        "min_distance_nm": min((r["min_distance_nm"] for r in rows), default=math.inf),
        "ds_entries": sum(r["ds_entries"] for r in rows),
        "targets_closer_than_ds": sum(r["closer_than_ds"] for r in rows),
        "near_misses": sum(r["near_miss"] for r in rows), "collisions": sum(r["collision"] for r in rows),
        "colreg_score": audit.score if audit is not None else math.nan,
        "colreg_compliant": bool(audit.compliant) if audit is not None else False,
        "rules_broken": " ".join(audit.rules_broken) if audit is not None else "",
        "audit_error": audit_error,
        "replans": len(replans), "replans_taken": len(taken),
        "replans_failed": sum(r.status in ("failed", "refused") for r in replans),
        "replans_over_budget": sum("budget" in r.message for r in replans),
        "replans_warm": sum(r.warm for r in replans),
        "replans_close_quarters": sum(r.start == "decision" and r.message.startswith("close quarters")
                                      for r in replans),
        "replan_reasons": " ".join(f"{k}:{v}" for k, v in sorted(reasons.items())),
        "latency_p50_ms": lat["p50"], "latency_p95_ms": lat["p95"], "latency_max_ms": lat["max"],
        "solve_p50_ms": solve["p50"],
        "first_plan_ms": 1e3 * result.replans[0].latency_s if result.replans else math.nan,
        "first_plan_status": result.replans[0].status if result.replans else "",
        "wall_time_s": result.wall_time_s,
    }
    if reference is not None and reference.reached and result.reached:
        summary["time_lost_s"] = float(ex.t_opt_s - reference.executed.t_opt_s)
        summary["distance_lost_nm"] = units.m_to_nm(length - path_length_m(reference.executed))
        summary["J_lost_s"] = float(ex.J_s - reference.executed.J_s)
    else:
        summary["time_lost_s"] = summary["distance_lost_nm"] = summary["J_lost_s"] = math.nan
    summary["failure"] = failure_cause(summary, rows)
    return {"summary": summary, "targets": rows, "audit": audit.to_dict() if audit is not None else None}


def failure_cause(summary: dict, rows: list[dict]) -> str:
    """One line saying what went wrong in a run ("" when nothing did): collisions, near misses, Ds entries,
    COLREG findings, the stage line not reached, with the targets and what they were doing."""
    parts = []
    for key, label in (("collision", "collision"), ("near_miss", "near miss"), ("closer_than_ds", "inside Ds")):
        hit = [r for r in rows if r[key]]
        if hit:
            parts.append(f"{label} with " + ", ".join(
                f"target {r['id']} ({r['behaviour']}: {r['behaviour_modes']}; {r['min_distance_nm']:.2f} nm at "
                f"t = {r['t_min_distance_s']:.0f} s)" for r in hit))
            break
    broken = [r for r in rows if r["findings"]]
    if broken:
        parts.append("COLREG: " + "; ".join(f"target {r['id']}: {r['findings']}" for r in broken))
    if not summary["reached"]:
        parts.append("stage line not reached")
    if summary.get("audit_error"):
        parts.append(f"no audit: {summary['audit_error']}")
    return " | ".join(parts)


def own_ship_length(result: SimResult) -> float:
    from ..ships import get_preset

    return float(get_preset(result.scenario.own_ship.preset).length_m)


def own_ship_beam(result: SimResult) -> float:
    from ..ships import get_preset

    return float(get_preset(result.scenario.own_ship.preset).beam_m)
