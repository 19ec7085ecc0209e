"""``workbench simulate``: closed-loop encounters from the command line (one run, or a suite of many).

    workbench simulate SCENARIO... --method dp[,collocation] --policy colreg --behaviour colreg[,cv,random|file]
                       --seed 1[-5|,7] --out DIR [--force|--resume] [--jobs N] [--scheduler ADDRESS|local]
                       [--set [METHOD.]KEY=VALUE] [--replan-every S] [--scan-s S] [--acquisition-s S] [--budget-s S]
                       [--ample-margin-s S] [--close-quarters vo|refuse] [--imminent-s S] [--shape SHAPE] [--maneuver M]
                       [--no-animation] [--title T] [--quiet]

One scenario, method, behaviour and seed: the run's files (``workbench.sim.outputs``). More than one: a suite on
the studies' executor with its summary report (``workbench.sim.suite``). Every number's range is checked by the
parser; a bad value or file is one line ``workbench: error: ...`` and exit status 2.
"""

from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path

from ..cliargs import number
from ..errors import WorkbenchError

SIM_METHOD_DEFAULTS: dict[str, dict[str, str]] = {"collocation": {"n_intervals": "40", "jit": "nlp"},
                                                  "shooting": {"n_intervals": "40"}}
"""Options the loop gives a method unless ``--set`` says otherwise: the CasADi methods at 40 intervals (a
48-minute passage: 72 s intervals); collocation with its whole NLP compiled (``jit="nlp"``: about 15 s once per
machine and NLP structure, then each IPOPT iteration about 1.7x faster; the loop solves one structure hundreds of
times, docs/decisions.md item 50). Shooting keeps the zone library only: its whole NLP takes minutes to compile."""


class SimulateError(WorkbenchError):
    """A ``workbench simulate`` input that cannot work."""


def parse_seeds(text: str) -> list[int]:
    """``1``, ``1-5`` or ``1,3,7-9`` as a sorted list of distinct seeds (each in [0, 2^63 - 1]; at most 10,000)."""
    from ..cliargs import SEED_MAX

    out: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        lo, dash, hi = part.partition("-")
        try:
            a, b = (int(lo), int(hi)) if dash else (int(part), int(part))
        except ValueError:
            raise SimulateError(f"--seed {text!r}: expected integers, a range A-B or a comma list") from None
        if not (0 <= a <= b <= SEED_MAX) or b - a > 10_000:
            raise SimulateError(f"--seed {text!r}: seeds must be in [0, {SEED_MAX}], ranges ascending and at most "
                                "10,000 long")
        out.update(range(a, b + 1))
    if len(out) > 10_000:
        raise SimulateError(f"--seed {text!r}: at most 10,000 seeds")
    return sorted(out)


def _list(text: str, flag: str, known) -> list[str]:
    items = [x.strip() for x in text.split(",") if x.strip()]
    if not items:
        raise SimulateError(f"{flag}: give at least one name")
    for x in items:
        if x not in known:
            raise SimulateError(f"{flag}: unknown {x!r}; choose from {', '.join(known)}")
    return list(dict.fromkeys(items))


def method_options(methods: list[str], pairs: list[str] | None, budget_s: float | None = None) -> dict[str, dict]:
    """Each method's options: ``SIM_METHOD_DEFAULTS`` updated by ``--set`` (``METHOD.KEY=VALUE``, or ``KEY=VALUE``
    with one method), checked against the method now. With ``budget_s`` (the re-plan budget, s), a method with IPOPT
    settings (an ``ipopt`` option) gets ``ipopt.max_wall_time`` = budget_s unless ``--set`` gives one: a solve that
    runs over the budget is not taken anyway (``replan.ReplanSettings.budget_s``), and without the limit one re-plan
    ran 21 s (imazu12, collocation, random targets). Each IPOPT call is limited: a re-plan of several calls (a warm
    start that failed and the cold one after it, refills, repairs) can still exceed the budget, and is not taken."""
    from ..cli import parse_sets

    out = {m: dict(SIM_METHOD_DEFAULTS.get(m, {})) for m in methods}
    if budget_s is not None:
        for m in methods:
            if _has_ipopt(m):
                out[m]["ipopt.max_wall_time"] = repr(float(budget_s))
    for pair in pairs or []:
        name, dot, rest = pair.partition(".")
        if dot and name in methods:
            out[name].update(parse_sets(name, [rest]))
        elif len(methods) == 1:
            out[methods[0]].update(parse_sets(methods[0], [pair]))
        else:
            raise SimulateError(f"--set {pair!r}: with several methods write METHOD.KEY=VALUE")
    for m in methods:
        parse_sets(m, [f"{k}={v}" for k, v in out[m].items()])  # every value checked, defaults included
    return out


def _has_ipopt(method: str) -> bool:
    """Whether the registered method has pass-through IPOPT settings (an ``ipopt`` field)."""
    import dataclasses

    from ..registry import method_class

    cls = method_class(method)
    return dataclasses.is_dataclass(cls) and any(f.name == "ipopt" for f in dataclasses.fields(cls))


def settings_overrides(args) -> dict:
    """The ``SimSettings`` overrides of the command line (a JSON-safe nested dict, ``suite.settings_from_dict``)."""
    out: dict = {"replan": {"replan_every_s": args.replan_every, "budget_s": args.budget_s,
                            "ample_margin_s": args.ample_margin_s, "close_quarters": args.close_quarters,
                            "imminent_s": args.imminent_s},
                 "radar": {"scan_period_s": args.scan_s}, "tracker": {"acquisition_s": args.acquisition_s},
                 "shape": args.shape}
    return out


def cmd_simulate(args) -> int:
    from ..cliargs import note, plain_text_figures
    from ..registry import available_methods
    from ..scenario import BEHAVIOURS, load_scenario

    scenarios = [load_scenario(p) for p in args.scenarios]  # a bad file fails now, with its key path
    stems: dict[str, str] = {}
    for path, sc in zip(args.scenarios, scenarios, strict=True):
        if sc.name in stems and stems[sc.name] != path:
            raise SimulateError(f"{stems[sc.name]} and {path} have the same scenario name {sc.name!r}")
        stems[sc.name] = path
    methods = _list(args.method, "--method", available_methods())
    behaviours = _list(args.behaviour, "--behaviour", (*BEHAVIOURS, "file"))
    seeds = parse_seeds(args.seed)
    options = method_options(methods, args.set, args.budget_s)
    from ..cli import _compile

    for path, sc in zip(args.scenarios, scenarios, strict=True):
        _compile(sc, path, args.shape, maneuver=args.maneuver, policy=args.policy)  # starts clear of every zone
    settings = settings_overrides(args)
    n = len(scenarios) * len(methods) * len(behaviours) * len(seeds)
    command = "workbench simulate " + " ".join(shlex.quote(a) for a in sys.argv[2:]) if sys.argv[1:2] == [
        "simulate"] else "workbench simulate ..."
    with plain_text_figures():
        if n == 1 and not args.suite:
            return _single(args, scenarios[0], methods[0], options[methods[0]], behaviours[0], seeds[0], settings)
        from .suite import build_tasks

        tasks = build_tasks(args.scenarios, methods, options, args.policy, behaviours, seeds, settings, args.maneuver)
        return _suite(args, tasks, command, note)


def _single(args, scenario, method, options, behaviour, seed, overrides) -> int:
    from ..locking import output_lock
    from ..studies.executor import check_output, prepare_output
    from .metrics import encounter_metrics
    from .outputs import write_run
    from .run import no_traffic, simulate_encounter
    from .suite import settings_from_dict

    check_output(args.out, force=args.force, resume=False)
    settings = settings_from_dict(overrides)
    with output_lock(args.out):
        out = prepare_output(args.out, force=args.force)
        beh = None if behaviour == "file" else behaviour
        result = simulate_encounter(scenario, method, policy=args.policy, behaviour=beh, seed=seed, settings=settings,
                                    options=options, maneuver=args.maneuver)
        reference = simulate_encounter(no_traffic(scenario), method, policy=args.policy, seed=seed, settings=settings,
                                       options=options, maneuver=args.maneuver, keep_plans=False)
        metrics = encounter_metrics(result, reference)
        (out / "runs").mkdir(exist_ok=True)  # marks the folder as the workbench's for a later --force
        write_run(result, metrics, out, reference, animate=not args.no_animation)
    s = metrics["summary"]
    print(f"{scenario.name} / {method} / {args.policy} / {behaviour} / seed {seed}: "
          f"{'reached the line' if s['reached'] else 'did NOT reach the line'}, closest {s['min_distance_nm']:.3f} nm, "
          f"{s['ds_entries']} Ds entries, {s['near_misses']} near misses, {s['collisions']} collisions, COLREG score "
          f"{s['colreg_score']:.2f}{' (compliant)' if s['colreg_compliant'] else ': ' + s['rules_broken']}, "
          f"time lost {s['time_lost_s']:.1f} s, {s['replans']} re-plans ({s['replans_taken']} taken), latency "
          f"p50 {s['latency_p50_ms']:.0f} ms / p95 {s['latency_p95_ms']:.0f} ms / max {s['latency_max_ms']:.0f} ms")
    print(f"wrote {out}")
    return 0


def _suite(args, tasks, command, note) -> int:
    from ..locking import output_lock
    from ..studies.executor import check_output, check_scheduler, prepare_output, run_tasks
    from ..workers import cap_note
    from .suite import run_sim_task, write_suite

    check_scheduler(args.scheduler)
    check_output(args.out, force=args.force, resume=args.resume)
    clock = time.perf_counter()
    stats: dict = {}
    with output_lock(args.out):
        out = prepare_output(args.out, force=args.force, resume=args.resume)
        records = run_tasks(run_sim_task, tasks, out, jobs=args.jobs, scheduler=args.scheduler,
                            progress=not args.quiet, resume=args.resume, desc="simulate", stats=stats)
        if (capped := cap_note(args.jobs, stats["jobs"], stats["computed"])) and stats["computed"] > 1:
            note(capped)
        elapsed = time.perf_counter() - clock
        html_path, md_path = write_suite(records, Path(out), args.title or "Closed-loop encounters", command, elapsed,
                                         stats)
    print(f"{len(records)} runs ({stats['reused']} reused, {stats['computed']} computed) in {elapsed:.0f} s; wrote "
          f"{Path(out) / 'results.csv'}, {html_path.name}, {md_path.name}")
    return 0


def add_parser(subparsers) -> None:
    """Add ``simulate`` to the main parser."""
    from ..cli import add_maneuver_argument, add_policy_argument
    from ..cliargs import jobs_type

    p = subparsers.add_parser("simulate", help="closed-loop encounters: re-planning with radar tracks against targets "
                                               "that manoeuvre, the autopilot in the loop (one run or a suite)")
    p.add_argument("scenarios", nargs="+", help="scenario TOML files")
    p.add_argument("--method", default="dp", help="planner, or a comma list for a suite (default dp)")
    add_policy_argument(p)
    add_maneuver_argument(p)
    p.add_argument("--behaviour", default="file",
                   help="target behaviour for every target: cv, colreg, random, late, or 'file' (each target's "
                        "[[targets]] behaviour key, cv where none); a comma list for a suite (default file)")
    p.add_argument("--seed", default="1", help="seed of the radar errors and the random behaviour; a range 1-5 or a "
                                               "comma list for a suite (default 1)")
    p.add_argument("--set", action="append", metavar="[METHOD.]KEY=VALUE", help="a method option, repeatable")
    p.add_argument("--shape", default="ellipse", choices=("circle", "hexagon", "ellipse", "parabola"),
                   help="ship shape of the COLREG zone policy (default ellipse)")
    p.add_argument("--replan-every", type=number(1, 3600, unit="s"), default=30.0, metavar="S",
                   help="periodic re-plan interval in [1, 3600] s while a target is closing (default 30)")
    p.add_argument("--scan-s", type=number(0.5, 10, unit="s"), default=3.0, metavar="S",
                   help="radar scan period in [0.5, 10] s (default 3)")
    p.add_argument("--acquisition-s", type=number(0, 600, unit="s"), default=60.0, metavar="S",
                   help="tracking time before a target is given to the planner, in [0, 600] s (default 60)")
    p.add_argument("--budget-s", type=number(0, 600, lo_open=True, unit="s"), default=10.0, metavar="S",
                   help="a re-plan slower than this keeps the previous plan, in (0, 600] s (default 10)")
    p.add_argument("--ample-margin-s", type=number(0, 600, unit="s"), default=60.0, metavar="S",
                   help="colreg policy: the re-plans begin give-way action this long before the audit's stage "
                        "(rules 8(a), 16), in [0, 600] s (default 60; 0: at the audit's stage)")
    p.add_argument("--close-quarters", choices=("vo", "refuse"), default="vo",
                   help="a re-plan that starts inside a track's zone: the vo method decides until the own ship is "
                        "out (default), or the re-plan is refused and the current plan kept (docs/simulation.md)")
    p.add_argument("--imminent-s", type=number(0, 600, unit="s"), default=240.0, metavar="S",
                   help="with --close-quarters vo: a re-plan that finds no clear plan while the plan followed enters "
                        "a track's zone within S seconds is a vo decision too, in [0, 600] s (default 240; 0: only "
                        "inside a zone)")
    p.add_argument("--no-animation", action="store_true", help="one run: skip the HTML animation and the GIF")
    p.add_argument("--suite", action="store_true", help="write a suite report even for a single run")
    p.add_argument("--jobs", type=jobs_type(), default=None,
                   help="suite: worker processes (default: all cores; capped at the runs and the cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="suite: a Dask scheduler address, or 'local' for a LocalCluster of --jobs workers")
    p.add_argument("--title", help="suite report title")
    p.add_argument("--out", required=True, help="output directory")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--force", action="store_true", help="replace an existing output directory")
    group.add_argument("--resume", action="store_true", help="suite: continue an interrupted suite in --out")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_simulate)
