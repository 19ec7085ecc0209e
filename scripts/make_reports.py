"""Regenerate the committed comparison reports in reports/, or check that they are up to date.

    python scripts/make_reports.py            # rewrite every report in reports/
    python scripts/make_reports.py --check    # regenerate into a temporary folder and compare results.csv
    python scripts/make_reports.py --only table1_good

Each report is one `workbench compare` run (the command is printed and recorded in the report's
folder as COMMAND). ``--check`` compares every non-timing column of results.csv: strings, booleans
and integers exactly, floats within the tolerances below. The committed reports keep what people read
(results.csv, targets.csv, report.md, report.html, figures/, COMMAND); each run's plan and track JSON
under runs/ is removed after the report is written (the command regenerates it; .gitignore has runs/).
The study reports (``STUDIES``: the Monte Carlo reports under the three policies, ``workbench montecarlo``, and
the closed-loop suite reports/sim_imazu, ``workbench simulate``) are rewritten with ``--only NAME``; ``--check``
leaves them out (tests/test_studies_montecarlo.py and tests/test_sim_*.py check their machinery). ``--check``
also leaves out the two Imazu comparison suites (``UNCHECKED``: 528 runs, about as long as every other report
together; the five paper reports it checks run the same methods and policies) unless they are named with
``--only``.
"""

from __future__ import annotations

import argparse
import math
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIM_METHODS = "dp,collocation,sbmpc,vo"
"""Methods of the committed closed-loop suite (issues 17 and 18): the DP and collocation re-planning, the reactive
baselines deciding at least every 30 s. Shooting is left out: its re-plans are slower than collocation's, which took
126 s a run before decision 44 and the loop's IPOPT limits, and about 15 s after (12 Imazu runs in 189 s on 2
workers, the hard imazu12 and imazu19 among them; docs/simulation.md, *Measured*)."""

POLICIES = ["--policy", "paper,colreg,colreg+a823"]
"""Every comparison report shows the cost of compliance: the paper's policy (the paper's figures), the navigator's,
and the navigator's with the zones grown for the A.823 ARPA errors (issue 16)."""

REPORTS = {
    # the paper's Fig. 7: Table 1 in good visibility, all four shape policies, course manoeuvres
    "table1_good": ["scenarios/table1.toml", "--shapes", "all", "--maneuver", "course", *POLICIES],
    # Fig. 8a and 8b: restricted visibility (every target a circle), course only and course and speed
    "table1_restricted_course": ["scenarios/table1_restricted.toml", "--shapes", "circle", "--maneuver", "course",
                                 *POLICIES],
    "table1_restricted_course_speed": ["scenarios/table1_restricted.toml", "--shapes", "circle",
                                       "--maneuver", "course+speed", "--methods", "dp", *POLICIES],
    # Fig. 9a and 9b: 34 targets at Ds = 0.3 nm (good visibility) and 1.5 nm (restricted)
    "many34_ds03": ["scenarios/many34_ds03.toml", "--shapes", "ellipse,circle", "--maneuver", "course", *POLICIES],
    "many34_ds15": ["scenarios/many34_ds15.toml", "--shapes", "circle", "--maneuver", "course", *POLICIES],
    # the Imazu (1987) suite, good and restricted visibility: the planners under the three policies
    "imazu_good": [*(f"scenarios/imazu/imazu{i:02d}.toml" for i in range(1, 23)), "--shapes", "ellipse",
                   "--methods", "dp,collocation,sbmpc,vo", *POLICIES],
    "imazu_restricted": [*(f"scenarios/imazu_restricted/imazu{i:02d}_restricted.toml" for i in range(1, 23)),
                         "--shapes", "circle", "--methods", "dp,collocation,sbmpc,vo", *POLICIES],
}

UNCHECKED = {"imazu_good", "imazu_restricted"}
"""Comparison reports ``--check`` regenerates only when named with ``--only`` (see the module doc)."""

IMAZU = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "scenarios" / "imazu").glob("imazu*.toml"))

MONTECARLO = ["workbench", "montecarlo", "scenarios/table1.toml", "--samples", "1000", "--seed", "20240936",
              "--method", "dp", "--shapes", "ellipse"]
STUDIES = {
    # P(enter a true zone) of Table 1 plans made from ARPA data with IMO A.823 errors (docs/studies.md), under the
    # paper's policy, the navigator's, and the navigator's with the zones grown for those errors
    "montecarlo_table1": [*MONTECARLO, "--policy", "paper"],
    "montecarlo_table1_colreg": [*MONTECARLO, "--policy", "colreg"],
    # the 1,000 samples issue 16 asks for; a robust colreg DP plan takes seconds (the grown zones send most samples
    # through the restriction cascade and the wider lattice): tens of minutes on 2 cores
    "montecarlo_table1_robust": [*MONTECARLO, "--policy", "colreg", "--robust", "a823", "--jobs", "2"],
    # closed-loop encounters (issues 17, 18, docs/simulation.md): the Imazu suite and Table 1, three behaviours, seed 1
    "sim_imazu": ["workbench", "simulate", *IMAZU, "scenarios/table1.toml", "scenarios/table1_restricted.toml",
                  "--method", SIM_METHODS, "--policy", "colreg", "--behaviour", "cv,colreg,random", "--seed", "1",
                  "--replan-every", "120", "--title", "Closed-loop encounters: the Imazu suite and Table 1"],
    # the same suite over five seeds (the radar's errors and the random targets' draws) for the two re-planning
    # methods of issue 17's acceptance: how much of sim_imazu's rows one seed decides (720 runs; it replaced the DP-only
    # sim_imazu_dp_seeds, which kept `git ls-files reports` within decision 41's 150)
    "sim_imazu_seeds": ["workbench", "simulate", *IMAZU, "scenarios/table1.toml", "scenarios/table1_restricted.toml",
                        "--method", "dp,collocation", "--policy", "colreg", "--behaviour", "cv,colreg,random",
                        "--seed", "1-5", "--replan-every", "120",
                        "--title", "Closed-loop encounters over five seeds: dp and collocation on the Imazu suite and "
                                   "Table 1"],
}
"""Reports made by a study command; rewritten on request (``--only``), not checked."""

TIMING = {"solve_time_s", "build_time_s", "jit_time_s", "track_time_s"}
ABS_TOL = {
    # Solvers are deterministic here; the tolerances absorb floating-point differences between
    # machines (BLAS, libm) that change the last digits of IPOPT's iterates.
    "t_opt_s": 0.5, "J_s": 0.5, "d_nm": 1e-3, "hamiltonian_spread": 1e-2,
    "track_J_s": 1.0, "track_arrival_diff_s": 1.0,
}
REL_TOL = {
    # IPOPT's iteration count is exact on one machine; another CPU's rounding can add or save a few
    # iterations on the same path (the result stays within the tolerances above).
    "iterations": (2, 0.1),
}
SUFFIX_TOL = {
    # IPOPT stops at tol 1e-6 on the scaled NLP (positions scaled by 10 km): another CPU's rounding can
    # move that stopping point by about 1 cm, and the tracking simulation and the verifier's sampled
    # distances inherit it. A real change of plan moves these by metres.
    "_margin_m": 0.5, "_distance_nm": 3e-4, "_xte_max_m": 0.5, "_xte_rms_m": 0.5,
    "_heading_err_max_deg": 0.1, "_rudder_mean_deg": 0.1, "_reversals": 2,
}
"""Absolute tolerances of the columns that end so (metres, nm = 0.55 m, degrees, counts)."""
DEFAULT_ABS, DEFAULT_REL = 1e-3, 1e-3
"""Other float columns: |a - b| <= 1e-3 + 1e-3 |b|."""


def command(name: str, out: Path) -> list[str]:
    args = list(REPORTS[name])
    return ["workbench", "compare", *args, "--figures", "main", "--out", str(out), "--force", "--quiet", "--jobs",
            "2", "--title", f"{name}: method comparison"]


def _close(col: str, a, b) -> bool:
    fa, fb = _float(a), _float(b)
    if fa is None or fb is None:
        return str(a) == str(b)
    if math.isnan(fa) or math.isnan(fb):
        return math.isnan(fa) and math.isnan(fb)
    if col in REL_TOL:
        absolute, relative = REL_TOL[col]
        return abs(fa - fb) <= absolute + relative * abs(fb)
    suffix = next((v for k, v in SUFFIX_TOL.items() if col.endswith(k)), None)
    tol = ABS_TOL.get(col, suffix if suffix is not None else DEFAULT_ABS + DEFAULT_REL * abs(fb))
    return abs(fa - fb) <= tol


def _float(v):
    if isinstance(v, bool):
        return None
    try:
        return float(v)
    except (TypeError, ValueError):
        return None


def compare_csv(new: Path, old: Path) -> list[str]:
    import pandas as pd

    a, b = pd.read_csv(new), pd.read_csv(old)
    problems = []
    cols = [c for c in b.columns if c not in TIMING]
    if len(a) != len(b):
        return [f"{len(a)} rows, committed {len(b)}"]
    missing = [c for c in cols if c not in a.columns]
    if missing:
        problems.append(f"missing columns {missing}")
    for c in cols:
        if c in missing or c == "message":
            continue
        for i, (x, y) in enumerate(zip(a[c], b[c], strict=True)):
            if not _close(c, x, y):
                problems.append(f"row {i} ({b['method'][i]}/{b['shape'][i]}) {c}: {x!r} != committed {y!r}")
    return problems


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="regenerate in a temp folder and compare results.csv")
    ap.add_argument("--only", action="append", choices=sorted(REPORTS) + sorted(STUDIES),
                    help="only this report (repeatable)")
    args = ap.parse_args()
    names = args.only or list(REPORTS)
    failures = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            if name in STUDIES:
                if args.check:
                    print(f"{name}: a study report, not checked")
                    continue
                cmd = [*STUDIES[name], "--out", f"reports/{name}", "--force", "--quiet"]
                print("$", shlex.join(cmd), flush=True)
                subprocess.run(cmd, check=True, cwd=ROOT)
                _prune(ROOT / "reports" / name, shlex.join(cmd[:-1]))
                continue
            if args.check and name in UNCHECKED and not args.only:
                print(f"{name}: not checked by default (--only {name} checks it)")
                continue
            target = ROOT / "reports" / name
            out = Path(tmp) / name if args.check else target
            cmd = command(name, out)
            print("$", shlex.join(cmd[:-8] + ["--out", f"reports/{name}", "--force"]), flush=True)
            subprocess.run(cmd, check=True, cwd=ROOT)
            if args.check:
                problems = compare_csv(out / "results.csv", target / "results.csv")
                print(f"{name}: " + ("up to date" if not problems else f"{len(problems)} differences"))
                for p in problems[:20]:
                    print("   ", p)
                failures += bool(problems)
            else:
                _prune(target, shlex.join(cmd[:-8] + ["--out", f"reports/{name}", "--force"]))
    return 1 if failures else 0


BULK = ("comparison.json", "samples.csv", "study.json")
"""Besides runs/, what the committed reports leave out: a comparison's run counts (which change with --jobs and
--resume), a Monte Carlo study's per-sample table (1,000 rows the command regenerates; summary.csv stays) and a
study's metadata (its command, settings, run counts and wall time: COMMAND determines them and report.md shows
them). The last keeps `git ls-files reports` under decision 41's 150 with the five-seed suite; ``--force`` still
replaces a pruned study (its results.csv or summary.csv marks it, ``studies.executor.prepare_output``)."""


def _prune(folder: Path, command: str) -> None:
    """Keep what people read: record COMMAND and remove the per-run JSON (runs/) that it regenerates."""
    (folder / "COMMAND").write_text(command + "\n")
    shutil.rmtree(folder / "runs", ignore_errors=True)
    for bulk in BULK:
        (folder / bulk).unlink(missing_ok=True)


if __name__ == "__main__":
    sys.exit(main())
