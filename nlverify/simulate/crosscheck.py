"""Cross-check: certificates proven by other claims, tested against every simulated run.

A claim that passed with a Lyapunov function V in its evidence (spec syntax, key ``V``) certifies
that V does not increase along solutions (in its region, if it states one). If a simulated run of
the same design shows V increasing, or leaving the certified sublevel set {V <= c} it started in,
one of the two results is wrong: the simulation claim becomes an ``error`` that says so loudly.
Either way the simulation's pictures gain V(x(t)) and, with a level, the certified level set.

Runs with sampled parameters are not cross-checked: a certificate holds for the spec's nominal
parameter values, and other values may legitimately break it.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import sympy as sp

from nlverify.errors import SpecError
from nlverify.model.system import Model
from nlverify.results import ClaimResult, Status
from nlverify.simulate.evaluate import along, level_grid
from nlverify.simulate.metrics import certificate_violation
from nlverify.simulate.rhs import compile_functions, simulated_system
from nlverify.simulate.traces import SimulationTrace
from nlverify.symbols.parse import parse_expression

__all__ = ["Certificate", "certificates_in", "cross_check"]

_LEVEL_TEXT = re.compile(r"<=\s*([0-9.eE+\-/ ]+)\s*$")


@dataclasses.dataclass(frozen=True)
class Certificate:
    claim_id: str
    V: sp.Expr
    level: float | None  # None: a global certificate (no region stated)
    text: str


def _names(model: Model) -> dict[str, sp.Symbol]:
    names = dict(model.parameter_names)
    names.update({s.name: s for s in simulated_system(model).states})
    return names


def _level(region: Any, names: Mapping[str, sp.Symbol]) -> float | None | bool:
    """A region's level c, None if none is stated, False if it is stated but not understood."""
    if region is None:
        return None
    if isinstance(region, Mapping):
        for key in ("level", "c", "value"):
            if key in region:
                return _level(region[key], names)
        return False
    if isinstance(region, (int, float)) and not isinstance(region, bool):
        return float(region)
    if isinstance(region, str):
        found = _LEVEL_TEXT.search(region)
        text = found.group(1) if found else region
        try:
            value = parse_expression(text.strip(), {})
        except SpecError:
            return False
        return float(value) if value.is_number and value.is_real else False
    return False


def certificates_in(model: Model, results: Sequence[ClaimResult]) -> list[Certificate]:
    """Every V that a passing claim certified, read back with the safe parser."""
    names = _names(model)
    found = []
    for result in results:
        text = result.evidence.get("V")
        if result.status is not Status.PASS or not isinstance(text, str):
            continue
        try:
            V = parse_expression(text, names)
        except SpecError:
            continue
        region = result.evidence.get("region", result.evidence.get("level"))
        level = _level(region, names)
        if level is False:
            continue  # a region we cannot read: no check rather than a false alarm
        found.append(Certificate(result.id, V, level, text))
    return found


def _check_one(model: Model, result: ClaimResult, cert: Certificate) -> ClaimResult:
    ens = result.artifacts["ensemble"]
    loop = simulated_system(model)
    fn = compile_functions(model, [cert.V], loop.states)
    V = along(fn, ens.X, ens.t, np.zeros((0, ens.runs)))[0]  # (N, T)
    start_inside, violation = certificate_violation(V, cert.level)
    key = f"cross_check_{cert.claim_id}"
    evidence = dict(result.evidence)
    status, summary = result.status, result.summary
    where = "every run" if cert.level is None else f"the {int(start_inside.sum())} runs starting in V ≤ {cert.level:g}"
    if violation is not None:
        k, j, what = violation.run, violation.sample, violation.what
        x = [f"{v:.6g}" for v in ens.X[k, :, j]]
        evidence[key] = {"V": cert.text, "verdict": "contradicted", "run": k, "t": f"{ens.t[j]:.4g}",
                         "x": x, "what": what}
        status = Status.ERROR
        summary = (f"inconsistency: claim '{cert.claim_id}' certifies V = {cert.text}, but along simulated run {k} "
                   f"{what} at t = {ens.t[j]:.4g} (x = [{', '.join(x)}]); one of the two results is wrong "
                   "(please report this with the spec)")
    else:
        evidence[key] = {"V": cert.text, "verdict": f"consistent: V is non-increasing along {where}"}
    artifacts = dict(result.artifacts)
    trace = artifacts.get("trace")
    if isinstance(trace, SimulationTrace) and trace.V is None:
        idx = np.array(trace.plotted_runs)
        level_set = None
        if cert.level is not None and trace.phase is not None:
            level_set = level_grid(model, cert.V, cert.level, trace.X, trace.phase)
        artifacts["trace"] = dataclasses.replace(trace, V=V[idx], V_label=f"V = {cert.text} (claim {cert.claim_id})",
                                                 level_set=level_set)
    return dataclasses.replace(result, status=status, summary=summary, evidence=evidence, artifacts=artifacts)


def cross_check(model: Model, results: Sequence[ClaimResult]) -> tuple[ClaimResult, ...]:
    """The results, with simulation claims cross-checked against every certified V."""
    certificates = certificates_in(model, results)
    if not certificates:
        return tuple(results)
    out = []
    for result in results:
        if "ensemble" not in result.artifacts or result.status is Status.ERROR:
            out.append(result)
            continue
        if result.artifacts.get("sampled"):
            evidence = dict(result.evidence)
            evidence["cross_check"] = ("not cross-checked against the certificates of claims "
                                       + ", ".join(c.claim_id for c in certificates)
                                       + ": parameters are sampled, and a certificate holds for the nominal values")
            out.append(dataclasses.replace(result, evidence=evidence))
            continue
        for cert in certificates:
            result = _check_one(model, result, cert)
            if result.status is Status.ERROR:
                break
        out.append(result)
    return tuple(out)
