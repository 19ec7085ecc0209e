"""Benchmark of the closed loop's re-plans: warm (what the loop reuses) against cold, the same states, one run.

    python benchmarks/bench_replan.py                       # Table 1, dp and collocation
    python benchmarks/bench_replan.py --methods dp --states 20 --json out.json
    python benchmarks/bench_replan.py --methods collocation --policy paper   # where the NLP has no Ds ring to miss

For each method: one closed-loop run of Table 1 (``scenarios/table1.toml``, cv targets, seed 1, the loop's
defaults: A.823 radar errors, colreg policy, collocation at the loop's 40 intervals) records the problem of
every re-plan after the first plan and the warm start the loop gave it. Then, for up to ``--states`` of those
re-plans (evenly spread over the run), in this process and alternating:

- **warm**: the solve as the loop makes it: the DP with its move tables and layout cached (the loop never
  rebuilds them: the re-plan keeps the route's lattice spacing) and the loop's bound from its previous plan
  (``methods/dp/planner.BoundHint``, decision 52), the CasADi methods on their built solver
  (``transcription.cached``) from the shifted previous primal-dual solution (``methods/ocp/warm.py``). The cold
  solves of the state before cleared those caches, so the state is solved once, untimed, before it is timed: the
  loop had the tables of every lattice its DP searched (the wide one of ``Lattice.for_duties`` from its first
  widened re-plan on), and the state's own solve makes the ones it needs;
- **cold**: the same problem solved as a first plan is, twice:
  - reusing nothing (the comparison issue 17 asks for): the DP after its ``move_table`` / ``layout`` /
    ``turn_profile`` caches are cleared, with the disk cache of move tables out of use (it simulates them again);
    the CasADi methods with a new, empty cache folder (``WORKBENCH_CACHE_DIR``: their C libraries are generated
    and compiled again: collocation's whole NLP under the loop's ``jit="nlp"``, about 15 s, and the zone
    constraint's; the DP of their initial guess builds its tables) and the transcription and DP caches cleared
    (the NLP and the IPOPT solver built again);
  - with the per-machine disk caches (a new process on a machine where they were made before, decisions 26, 40
    and 50): the DP's move tables read from disk; the CasADi methods' compiled libraries loaded, the NLP built again,
    the DP guess with its move tables read from disk.

It prints the medians (and the loop's own latencies: problem from the tracks + solve + splice), both ratios, and
the acceptance of issue 17: dp warm median <= 30 ms, collocation <= 300 ms, each >= 10x faster than the cold
re-plan that reuses nothing (the ratio against the disk caches is printed beside it). Wall-clock medians on a
shared machine: the ratio, measured in the same run, is the figure that travels.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from workbench.registry import get_method  # noqa: E402
from workbench.scenario import load_scenario  # noqa: E402
from workbench.sim import simulate_encounter  # noqa: E402
from workbench.sim.cli import SIM_METHOD_DEFAULTS  # noqa: E402

GOALS_MS = {"dp": 30.0, "collocation": 300.0, "shooting": 300.0}
RATIO_GOAL = 10.0


def clear_caches(method_name: str) -> None:
    """Forget what the method reuses between solves (module-level caches of the planners)."""
    if method_name == "dp":
        from methods.dp.layout import layout
        from methods.dp.moves import move_table, turn_profile

        move_table.cache_clear()
        layout.cache_clear()
        turn_profile.cache_clear()
    else:
        from methods.ocp import transcription

        transcription.clear_cache()


@contextlib.contextmanager
def reusing_nothing(method_name: str):
    """Inside the block nothing made before is reused: the DP's disk cache of move tables out of use
    (``moves._folder`` says None); for the CasADi methods a new, empty cache folder (their zone library compiled
    again, the DP guess's tables built) and the DP's caches cleared too."""
    from methods.dp import moves

    if method_name == "dp":
        moves._UNUSABLE.append("bench_replan: a cold re-plan that builds its move tables")
        try:
            yield
        finally:
            moves._UNUSABLE.pop()
        return
    clear_caches("dp")
    old = os.environ.get("WORKBENCH_CACHE_DIR")
    with tempfile.TemporaryDirectory(prefix="bench-replan-") as folder:
        os.chmod(folder, 0o700)
        os.environ["WORKBENCH_CACHE_DIR"] = folder
        try:
            yield
        finally:
            if old is None:
                os.environ.pop("WORKBENCH_CACHE_DIR", None)
            else:
                os.environ["WORKBENCH_CACHE_DIR"] = old
            clear_caches("dp")  # the tables built in the folder are not this machine's cache


def timed(fn) -> tuple[float, object]:
    clock = time.perf_counter()
    out = fn()
    return 1e3 * (time.perf_counter() - clock), out


def bench(method_name: str, scenario: str, states: int, policy: str = "colreg") -> dict:
    options = dict(SIM_METHOD_DEFAULTS.get(method_name, {}))
    method = get_method(method_name, **options)
    record: list = []
    clock = time.perf_counter()
    run = simulate_encounter(load_scenario(scenario), method_name, behaviour="cv", seed=1, method_object=method,
                             record=record, policy=policy)
    run_s = time.perf_counter() - clock
    loop_ms = [1e3 * r.latency_s for r in run.replans[1:]]
    cases = record[1:]  # the re-plans after the first plan
    if len(cases) > states:
        step = len(cases) / states
        cases = [cases[int(i * step)] for i in range(states)]
    warm, cold, built, statuses = [], [], [], []
    warm_capable = hasattr(method, "warm_start")
    for idx, (pb, ws) in enumerate(cases):
        if idx:  # the cold solves before cleared the caches the loop had: this state's solve makes them again,
            # untimed (the DP's move tables of every lattice it searches: a state that widens the lattice would
            # otherwise time the wide lattice's tables, which the loop built once, at its first widened re-plan)
            if warm_capable:
                method.solve_with_details(pb, warm=ws)
            else:
                method.solve(pb)
        if warm_capable:
            w_ms, (plan, _) = timed(lambda pb=pb, ws=ws: method.solve_with_details(pb, warm=ws))
        else:
            w_ms, plan = timed(lambda pb=pb: method.solve(pb))
        clear_caches(method_name)
        with reusing_nothing(method_name):
            b_ms, cold_plan = timed(lambda pb=pb: get_method(method_name, **options).solve(pb))
        clear_caches(method_name)
        c_ms, _ = timed(lambda pb=pb: get_method(method_name, **options).solve(pb))
        warm.append(w_ms)
        cold.append(c_ms)
        built.append(b_ms)
        statuses.append((plan.status.value, cold_plan.status.value))
    w_med, c_med, b_med = statistics.median(warm), statistics.median(cold), statistics.median(built)
    return {"method": method_name, "policy": policy, "scenario": scenario, "run_s": run_s, "replans": len(loop_ms),
            "loop_latency_ms_median": statistics.median(loop_ms) if loop_ms else float("nan"),
            "loop_latency_ms_p95": sorted(loop_ms)[int(0.95 * (len(loop_ms) - 1))] if loop_ms else float("nan"),
            "states": len(cases), "warm_ms_median": w_med, "cold_ms_median": c_med, "ratio": c_med / w_med,
            "cold_built_ms_median": b_med, "ratio_built": b_med / w_med,
            "warm_ms": warm, "cold_ms": cold, "cold_built_ms": built, "statuses": statuses,
            "goal_ms": GOALS_MS.get(method_name), "met": w_med <= GOALS_MS.get(method_name, float("inf"))
            and b_med / w_med >= RATIO_GOAL}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--methods", default="dp,collocation")
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "table1.toml"))
    ap.add_argument("--states", type=int, default=12, help="re-plan states timed warm and cold per method")
    ap.add_argument("--policy", default="colreg", help="the problems' policy: colreg (the loop's default) or paper")
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args()
    out = []
    for m in [x.strip() for x in args.methods.split(",") if x.strip()]:
        r = bench(m, args.scenario, args.states, args.policy)
        out.append(r)
        print(f"{m} ({args.policy} policy): closed-loop run {r['run_s']:.1f} s, {r['replans']} re-plans; loop latency "
              f"median {r['loop_latency_ms_median']:.1f} ms (p95 {r['loop_latency_ms_p95']:.1f} ms)")
        print(f"  {r['states']} states: warm median {r['warm_ms_median']:.1f} ms; cold median reusing nothing "
              f"{r['cold_built_ms_median']:.1f} ms, ratio {r['ratio_built']:.1f}x; with the disk caches "
              f"{r['cold_ms_median']:.1f} ms, {r['ratio']:.1f}x; goal <= {r['goal_ms']:g} ms and >= {RATIO_GOAL:g}x "
              f"(reusing nothing): {'met' if r['met'] else 'NOT met'}")
        bad = [s for s in r["statuses"] if s[0] not in ("optimal", "feasible")]
        if bad:
            print(f"  warm solves not optimal/feasible: {len(bad)} of {len(r['statuses'])} ({bad[:3]}...)")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
