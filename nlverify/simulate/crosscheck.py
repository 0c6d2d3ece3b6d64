"""Cross-check: a certificate proven by one claim, tested against the runs another claim simulated.

A proven ``Certificate`` (``nlverify.proof``) says how V behaves along solutions: it does not
increase anywhere (``Decrease.GLOBAL``), or not along runs that start in {V <= level}, which never
leave it (``SUBLEVEL``), or such runs merely never leave {V <= level} (``INVARIANT``, an ultimate
bound). A simulated run that shows otherwise means one of the two results is wrong; the pipeline
then turns the simulation claim into an ``error`` that says so loudly. Either way the simulation's
pictures gain V(x(t)) and, with a level, the certified level set.

The certificate arrives as an object from the claim that proved it: V is an expression over the
loop's own states, its level exact. Nothing is read back from printed evidence.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from nlverify.model.system import Model
from nlverify.proof import Certificate, Decrease
from nlverify.simulate.evaluate import along, level_grid
from nlverify.simulate.metrics import certificate_violation
from nlverify.simulate.rhs import compile_functions, simulated_system
from nlverify.simulate.traces import SimulationTrace
from nlverify.symbols.printer import format_expr

__all__ = ["CrossCheck", "check_certificate"]


@dataclasses.dataclass(frozen=True)
class CrossCheck:
    """One certificate against one ensemble: consistent or not, the evidence, the enriched trace."""

    consistent: bool
    evidence: dict
    summary: str = ""
    trace: SimulationTrace | None = None


def check_certificate(model: Model, ensemble, trace: SimulationTrace | None, cert: Certificate) -> CrossCheck | None:
    """V(x(t)) along every run of ``ensemble`` against what ``cert`` proves; None when the
    certificate is over other states than the simulated loop's (nothing to compare)."""
    loop = simulated_system(model)
    if tuple(loop.states) != tuple(cert.states):
        return None
    text = format_expr(cert.V)
    fn = compile_functions(model, [cert.V], loop.states)
    V = along(fn, ensemble.X, ensemble.t, np.zeros((0, ensemble.runs)))[0]  # (N, T)
    level = None if cert.level is None else float(cert.level)
    start_inside, violation = certificate_violation(V, level, rise_allowed=cert.decrease is Decrease.INVARIANT)
    where = ("every run" if level is None
             else f"the {int(start_inside.sum())} runs starting in V ≤ {level:g}")
    if violation is not None:
        k, j, what = violation.run, violation.sample, violation.what
        x = [f"{v:.6g}" for v in ensemble.X[k, :, j]]
        evidence = {"V": text, "verdict": "contradicted", "run": k, "t": f"{ensemble.t[j]:.4g}", "x": x, "what": what}
        summary = (f"inconsistency: claim '{cert.claim}' certifies V = {text}, but along simulated run {k} "
                   f"{what} at t = {ensemble.t[j]:.4g} (x = [{', '.join(x)}]); one of the two results is wrong "
                   "(please report this with the spec)")
    else:
        rises = "stays in V ≤ level" if cert.decrease is Decrease.INVARIANT else "V is non-increasing"
        evidence, summary = {"V": text, "verdict": f"consistent: {rises} along {where}"}, ""
    enriched = None
    if isinstance(trace, SimulationTrace) and trace.V is None:
        idx = np.array(trace.plotted_runs)
        level_set = None
        if level is not None and trace.phase is not None:
            level_set = level_grid(model, cert.V, level, trace.X, trace.phase)
        enriched = dataclasses.replace(trace, V=V[idx], V_label=f"V = {text} (claim {cert.claim})",
                                       level_set=level_set)
    return CrossCheck(violation is None, evidence, summary, enriched)
