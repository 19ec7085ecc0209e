"""A planner's verdict under the ``colreg`` policy: the COLREG audit of its plan, as a planner reports it.

The planners that keep the duties through restrictions of their own (the DP's lattice, the CasADi methods' bounds
from the DP plan) let the audit have the last word: a plan the audit finds compliant keeps the planner's status; one
with findings is INFEASIBLE under the rules, and its message names each rule, target and reason. One helper for all
of them (``verdict_status``), so that they word it alike.
"""

from __future__ import annotations

from dataclasses import dataclass

from .audit import audit_plan
from .errors import AuditError
from .params import ColregParams


@dataclass(frozen=True)
class RulesVerdict:
    """The audit's answer for a plan: ``compliant`` (no finding), the rules broken and one line naming each finding
    (``broken``: "rule R, target T: reason; ..."); ``error`` is the reason the plan could not be audited (then
    ``compliant`` is False and ``broken`` empty)."""

    compliant: bool
    rules_broken: tuple[str, ...]
    broken: str
    error: str = ""


def findings_text(audit) -> str:
    """Every finding of an ``Audit`` as "rule R, target T: reason", joined by "; "."""
    return "; ".join(f"rule {f.rule}, target {f.target_id}: {f.reason}" for f in audit.findings)


def judge_plan(plan, problem, params: ColregParams | None = None) -> RulesVerdict:
    """Audit ``plan`` against ``problem`` (``audit_plan``) and say whether it is compliant and, if not, why."""
    try:
        audit = audit_plan(plan, problem, params)
    except AuditError as exc:
        return RulesVerdict(False, (), "", str(exc))
    return RulesVerdict(audit.compliant, tuple(audit.rules_broken), findings_text(audit))


def verdict_status(verdict: RulesVerdict, status):
    """(status, note) of a plan of ``status`` (feasible to its planner) that the audit judged ``verdict``: ``status``
    and "the COLREG audit finds the plan compliant", or INFEASIBLE and "infeasible under the rules: ..." (or "the
    COLREG audit could not judge the plan: ..."). The DP, the CasADi planners and the rollouts all word it so."""
    from ..plan import PlanStatus

    if verdict.compliant:
        return status, "the COLREG audit finds the plan compliant"
    if verdict.error:
        return PlanStatus.INFEASIBLE, f"the COLREG audit could not judge the plan: {verdict.error}"
    return PlanStatus.INFEASIBLE, f"infeasible under the rules: {verdict.broken}"


def rules_status(plan, problem, params: ColregParams | None = None):
    """``verdict_status`` of ``plan`` judged against ``problem`` (``judge_plan``)."""
    return verdict_status(judge_plan(plan, problem, params), plan.status)
