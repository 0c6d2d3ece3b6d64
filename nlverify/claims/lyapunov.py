"""``lyapunov``: GAS / LAS / exponential stability of the closed loop by a proven Lyapunov function.

    [[claims]]
    kind = "lyapunov"
    property = "GAS"            # "GAS" | "LAS" | "exponential"
    method = "sos"              # "quadratic" | "template" | "sos"
    degree = 4                  # sos: degree of V (even)
    relaxation = "sos"          # "sos" | "sdsos" | "dsos": the cone of the Gram matrices
    template = "0.5*(x1**2 + x2**2) + eps*x1*x2"   # template: V, unknowns appear linearly
    unknowns = ["eps"]
    region = { estimate = true }                  # LAS: { ball = r } | { box = [[a, b], ...] }
    certificate = "certificates/design.json"      # stored proof, re-checked without a solver

The search (``nlverify.certify``) is the seed's Lyapunov approach made mechanical; every ``pass``
comes from the exact rational check in ``nlverify.certify.verify``, never from the solver. A loop
that is not polynomial/rational (sin, cos, exp, ...) is proven only for LAS with method "quadratic"
and a region, by ``nlverify.theory.regions.smooth_las`` (exact P from the linearization, arb interval bounds).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from fractions import Fraction
from pathlib import Path, PurePosixPath
from typing import Any

import sympy as sp

from nlverify.claims.autonomy import refuse_time_varying
from nlverify.spec.loader import Claim
from nlverify.claims.registry import ClaimKind, Finding, register
from nlverify.model.system import Model
from nlverify.symbols.names import symbol
from nlverify.spec.reader import Names, TableReader

__all__ = ["certify_spec", "CertifyResult"]

PROPERTIES = ("GAS", "LAS", "exponential")
METHODS = ("quadratic", "template", "sos")


def read_options(reader: TableReader, model: Model) -> dict[str, Any]:
    prop = reader.string("property", choices=PROPERTIES)
    method = reader.string("method", "quadratic", choices=METHODS)
    options: dict[str, Any] = {"property": prop, "method": method}
    if method == "sos":
        degree = reader.integer("degree", 4, minimum=2)
        if degree % 2:
            raise reader.error(f"degree {degree} is odd; a Lyapunov function has even degree", "degree",
                               suggestion=f"Use {degree + 1}.")
        options["degree"] = degree
    elif reader.has("degree"):
        raise reader.error(f"degree applies to method 'sos', not '{method}'", "degree")
    options["relaxation"] = reader.string("relaxation", "sos", choices=("sos", "sdsos", "dsos"))
    options["sparsity"] = reader.string("sparsity", "none", choices=("none", "correlative"))
    states = model.closed_loop.states if model.closed_loop is not None else model.plant.states
    if method == "template":
        unknown_names = reader.names("unknowns", [], taken={**{s.name: "a state" for s in states},
                                                           **{p.name: "a parameter" for p in model.parameters}},
                                     nonempty=False)
        unknowns = [symbol(u) for u in unknown_names]
        names = Names({**{p.name: p for p in model.parameters}, **{s.name: s for s in states},
                       **{u.name: u for u in unknowns}}, "states, parameters and unknowns")
        template = reader.expr("template", names)
        if unknowns:
            try:
                linear = sp.Poly(sp.expand(template), *unknowns).total_degree() <= 1
            except sp.PolynomialError:
                linear = False
            if not linear:
                raise reader.error("the unknowns must appear linearly (and polynomially) in the template",
                                   "template", suggestion="Write V = V0 + u1*V1 + ...; products of "
                                                          "unknowns make the search non-convex.")
        options["template"] = template
        options["unknowns"] = tuple(unknowns)
    else:
        for key in ("template", "unknowns"):
            if reader.has(key):
                raise reader.error(f"{key} applies to method 'template', not '{method}'", key)
    if reader.has("region"):
        if prop != "LAS":
            raise reader.error(f"region applies to property 'LAS', not '{prop}'", "region",
                               suggestion="A GAS claim is global; use property = \"LAS\" for a region.")
        options["region"] = _read_region(reader.table("region"), len(states))
    elif prop == "LAS":
        options["region"] = None
    if prop == "LAS" and method == "template" and options.get("unknowns"):
        raise reader.error("a LAS template must be fully given (no unknowns): the level search would be "
                           "bilinear in the unknowns and the multiplier", "unknowns",
                           suggestion="Fix the values, or certify GAS with unknowns.")
    if reader.has("certificate"):
        text = reader.string("certificate")
        options["certificate"] = _certificate_path(reader, text)
        options["certificate_text"] = text
    return options


def _read_region(reader: TableReader, n: int):
    from nlverify.certify.conditions import Region

    keys = [k for k in ("ball", "box", "estimate") if reader.has(k)]
    if len(keys) != 1:
        raise reader.error("a region is exactly one of ball, box or estimate",
                           suggestion="Write region = { ball = 0.5 }, { box = [[-1, 1], ...] } or "
                                      "{ estimate = true }.")
    region = None
    if keys[0] == "ball":
        r = reader.number("ball", positive=True)
        region = Region(ball=Fraction(int(r.p), int(r.q)))
    elif keys[0] == "box":
        rows = reader.array("box", length=n, what="one [low, high] per state")
        box = []
        for i, row in enumerate(rows):
            if not isinstance(row, list) or len(row) != 2:
                raise reader.error("expected [low, high]", "box", i)
            lo, hi = (reader._number(v, "box", i, j) for j, v in enumerate(row))
            if not lo < 0 < hi:
                # the box is in error coordinates e = x - x0: [0.3, 1.7] about x0 = 1 read as
                # "does not contain the equilibrium" before this said so
                raise reader.error(f"[{lo}, {hi}] must contain the equilibrium strictly inside: a box is in "
                                   "error coordinates e = x - x0, so low < 0 < high", "box", i,
                                   suggestion="Subtract the equilibrium: e.g. [0.3, 1.7] about x0 = 1 is "
                                              "[-0.7, 0.7].")
            box.append((Fraction(int(lo.p), int(lo.q)), Fraction(int(hi.p), int(hi.q))))
        region = Region(box=tuple(box))
    else:
        if not reader.boolean("estimate"):
            raise reader.error("estimate = false asks for nothing", "estimate",
                               suggestion="Use estimate = true, or a ball/box region.")
        region = Region(estimate=True)
    reader.finish()
    return region


def _certificate_path(reader: TableReader, text: str) -> Path:
    """Relative to the spec's folder and inside its tree; anything else is a spec error."""
    pure = PurePosixPath(text.replace("\\", "/"))
    if not text or pure.is_absolute() or Path(text).is_absolute() or ".." in pure.parts or (text[1:2] == ":"):
        raise reader.error(f"certificate path '{text}' must be relative to the spec and stay inside its folder",
                           "certificate", suggestion="Use e.g. certificate = \"certificates/design.json\".")
    base = reader.source.path.resolve().parent
    path = (base / pure).resolve()
    if base not in path.parents:
        raise reader.error(f"certificate path '{text}' leaves the spec's folder", "certificate")
    return path


@dataclass(frozen=True)
class Prepared:
    loop: Any
    setup: Any


def _prepare(model: Model, options) -> Prepared | Finding:
    from nlverify.certify.conditions import Setup, template_parts
    from nlverify.certify.loop import NotPolynomial, polynomial_loop

    try:
        # sin/cos are recast (certify.trig) for the methods that search V in a ring; "quadratic"
        # keeps the interval-arithmetic path of theory.regions.smooth_las for non-polynomial loops
        loop = polynomial_loop(model, recast_trig=options["method"] in ("sos", "template"))
    except NotPolynomial as exc:
        return Finding(None, "no Lyapunov certificate attempted", {"closed_loop": "not polynomial"}, str(exc))
    template = None
    if options["method"] == "template":
        states = model.closed_loop.states if model.closed_loop is not None else model.plant.states
        expr = model.numeric(options["template"])
        try:
            v0, parts = template_parts(expr, list(options["unknowns"]), loop, states)
        except sp.PolynomialError as exc:
            return Finding(None, "the template is not a polynomial in the states", {}, str(exc))
        const = v0.pop(tuple([0] * loop.n), None)
        if any(tuple([0] * loop.n) in t for _, t in parts):
            return Finding(None, "the template's unknown part does not vanish at the equilibrium", {},
                           "V(X0) must be 0 for every value of the unknowns")
        template = (v0, parts)
        if const:
            options = {**options, "note": f"the template's constant V(X0) = {const} was dropped"}
    setup = Setup(options["property"], options["method"], options.get("degree", 2), options["relaxation"],
                  template, options.get("region"), "strict", options.get("sparsity", "none"))
    return Prepared(loop, setup)


def _evidence_of(found, loop, decrease) -> dict:
    from nlverify.certify.certificate import _v_text

    ev = {"V": _v_text(loop, found.candidate.v_terms), "decrease": decrease,
          "relaxation": found.setup.relaxation, "sparsity": found.setup.sparsity,
          "proof": list(found.verdict.facts),
          "closed_loop": loop.field_text(), "closed_loop_note": loop.multiplier_reason}
    if any(loop.shift):
        ev["coordinates"] = "error coordinates e = X - X0, X0 = (" + ", ".join(map(str, loop.shift)) + ")"
    if found.candidate.level is not None:
        ev["level"] = str(found.candidate.level)
    if found.extra.get("symmetry"):
        ev["symmetry"] = found.extra["symmetry"]
    if found.setup.shell is not None:
        r2, R2 = found.setup.shell
        ev["shell"] = {"inner_radius_squared": str(r2), "outer_radius_squared": str(R2),
                       "inner_radius": f"{float(r2) ** 0.5:.6g}"}
    if found.setup.template is not None:
        unknowns = {n: str(found.candidate.values[n]) for n, _ in found.setup.template[1]}
        if unknowns:
            ev["unknowns"] = unknowns
    if loop.recast:
        from nlverify.certify.trig import describe_recast, recast_text

        ev["recast"] = recast_text(loop)
        ev["recast_variables"] = [r["meaning"] for r in describe_recast(loop)]
    return ev


def _summary(prop: str, found, decrease: str, loop=None) -> str:
    how = {"strict": "V' <= -phi(x) < 0", "lasalle": "V' <= 0 and LaSalle's invariance principle",
           "level": "V' < 0 on the level set",
           "shell": f"degree-{found.setup.degree} V, V' < 0 on a ball containing {{V <= 1}}"}[decrease]
    rel = "" if found.setup.relaxation == "sos" else f", {found.setup.relaxation.upper()} relaxation"
    if found.setup.sparsity != "none":
        rel += f", {found.setup.sparsity} sparsity"
    if found.extra.get("symmetry"):  # "sign symmetry: group of order 2^k = m (generators ...); ..."
        rel += ", " + found.extra["symmetry"].split(" = ", 1)[0]
    what = {"GAS": "globally asymptotically stable", "exponential": "globally exponentially stable",
            "LAS": "locally asymptotically stable"}[prop]
    extra = ""
    if prop == "LAS" and decrease not in ("level", "shell"):
        extra = "; the certificate is global, so the whole state space is in the region of attraction"
    if found.candidate.level is not None:
        extra = f"; {{V <= {found.candidate.level}}} is in the region of attraction"
    if decrease == "shell":
        extra = (f"; {{V <= 1}} is in the region of attraction and contains the ball of radius about "
                 f"{float(found.setup.shell[0]) ** 0.5:.4g}")
    if loop is not None and loop.recast:
        from nlverify.certify.trig import recast_text

        rel += "; " + recast_text(loop)
    return f"{what}: exact rational SOS certificate ({how}{rel}){extra}"


def _search(prepared: Prepared):
    from nlverify.certify.search import search

    return search(prepared.loop, prepared.setup)


def _failure(model: Model, prepared: Prepared, outcome) -> Finding:
    from nlverify.certify.evidence import counterexample, disprove

    evidence: dict[str, Any] = {"attempts": list(outcome.attempts),
                                "closed_loop": prepared.loop.field_text()}
    ce = counterexample(prepared.loop, outcome.best_v)
    if ce is not None:
        evidence["counterexample"] = ce
    why = disprove(prepared.loop, prepared.setup.property)
    if why is not None:
        return Finding(False, f"the claimed {prepared.setup.property} is false: {why}", evidence)
    return Finding(None, f"no {prepared.setup.property} certificate could be proven",
                   evidence, "the SDP found no candidate that survives the exact check "
                             f"({len(outcome.attempts)} attempts; see attempts). Try another method, "
                             "a higher degree, or a template")


def check_lyapunov(model: Model, claim: Claim) -> Finding:
    if (refused := refuse_time_varying(model, "a Lyapunov certificate of the equilibrium")) is not None:
        return refused
    prepared = _prepare(model, claim.options)
    if isinstance(prepared, Finding):
        if prepared.evidence.get("closed_loop") == "not polynomial" and _smooth_applies(claim.options):
            return _check_smooth(model, claim.options)
        return prepared
    path = claim.options.get("certificate")
    if path is not None and path.exists():
        stored = _check_stored(model, claim, prepared, path)
        if stored.holds is False and claim.expect is False:
            # a stale or edited certificate is reported as "fail" for a claim that the property
            # holds, but it is no evidence that the property fails: with expect = false it made
            # a GAS loop (x2' = -x1^3 - x2, V edited) pass "not GAS"
            return Finding(None, stored.summary, stored.evidence,
                           "a stored certificate that does not verify says nothing about whether the property "
                           "fails; remove the certificate key to search for a disproof")
        return stored
    outcome = _search(prepared)
    if outcome.found is None:
        return _failure(model, prepared, outcome)
    found = outcome.found
    ev = _evidence_of(found, prepared.loop, found.setup.decrease)
    if path is not None:
        ev["certificate"] = f"not stored yet: run nlverify certify {model.file}"
    return Finding(True, _summary(found.setup.property, found, found.setup.decrease, prepared.loop), ev)


def _smooth_applies(options) -> bool:
    """Non-polynomial loops: only LAS with a quadratic V on a region (theory.regions.smooth_las)."""
    return options["property"] == "LAS" and options["method"] == "quadratic" and options.get("region") is not None


def _check_smooth(model: Model, options) -> Finding:
    from nlverify.theory.regions import prove_smooth_las

    proof = prove_smooth_las(model, options["region"])
    ev = dict(proof.evidence)
    if options.get("certificate") is not None:
        ev["certificate"] = "not used: interval-arithmetic proofs of non-polynomial loops are not stored"
    return Finding(proof.holds, proof.summary, ev, proof.reason)


def _check_stored(model: Model, claim: Claim, prepared: Prepared, path: Path) -> Finding:
    from nlverify.certify.certificate import CertificateFileError, read_certificate, setup_data
    from nlverify.certify.verify import verify_candidate

    again = f"nlverify certify {model.file}"
    rel = claim.options.get("certificate_text", str(path))
    try:
        data, cand = read_certificate(path)
    except CertificateFileError as exc:
        return Finding(False, f"the stored certificate cannot be read: {exc}",
                       {"certificate": rel, "recertify": again})
    loop, setup = prepared.loop, prepared.setup
    from nlverify.certify.certificate import recast_mismatch

    mismatch = recast_mismatch(data, loop)
    if mismatch is not None:
        return Finding(False, f"the stored certificate's sin/cos recast does not match the design: {mismatch}; "
                              f"re-certify with: {again}", {"certificate": rel, "recertify": again})
    if data.get("closed_loop", {}).get("sha256") != loop.sha256:
        return Finding(False, "the stored certificate was made for a different closed loop (the design "
                              f"changed since it was certified); re-certify with: {again}",
                       {"certificate": rel, "stored_sha256": str(data.get("closed_loop", {}).get("sha256")),
                        "current_sha256": loop.sha256, "current_closed_loop": loop.field_text(),
                        "recertify": again})
    if data.get("settings") != setup_data(setup):
        return Finding(False, "the stored certificate was made for other claim settings; re-certify with: "
                              + again, {"certificate": rel, "stored": data.get("settings"),
                                        "claimed": setup_data(setup), "recertify": again})
    decrease = data.get("decrease")
    # which decrease modes prove which property: a level-set (local) proof never proves GAS
    allowed = {"GAS": ("strict", "lasalle"), "exponential": ("strict",),
               "LAS": ("strict", "lasalle", "level", "shell")}[setup.property]
    if decrease not in allowed or (decrease == "level") != (cand.level is not None):
        return Finding(False, f"the stored certificate's decrease mode {decrease!r} (level {cand.level}) "
                              f"cannot prove {setup.property}; re-certify with: {again}",
                       {"certificate": rel, "recertify": again})
    # The file's decrease mode must be one that proves the claimed property (as in the search):
    # a level set proves only LAS, and LaSalle's principle proves asymptotic, not exponential,
    # stability. Without this an edited file made a local certificate pass a GAS claim.
    allowed = {"GAS": ("strict", "lasalle"), "LAS": ("strict", "lasalle", "level", "shell"),
               "exponential": ("strict",)}[setup.property]
    if decrease not in allowed:
        return Finding(False, f"the stored certificate's decrease mode {decrease!r} does not prove "
                              f"{setup.property} (it needs {' or '.join(allowed)}); re-certify with: {again}",
                       {"certificate": rel, "decrease": decrease, "recertify": again})
    setup = replace(setup, decrease=decrease)
    if decrease == "shell":
        try:
            r2, R2 = (Fraction(str(x)) for x in data["shell"])
        except (KeyError, TypeError, ValueError, ZeroDivisionError):
            return Finding(False, f"the stored shell certificate has no valid radii; re-certify with: {again}",
                           {"certificate": rel, "recertify": again})
        setup = replace(setup, shell=(r2, R2))
    if setup.template is not None:
        v0, parts = setup.template
        expect: dict = dict(v0)
        for name, terms in parts:
            if name not in cand.values:
                return Finding(False, f"the stored certificate has no value for the unknown {name}",
                               {"certificate": rel, "recertify": again})
            u = Fraction(str(cand.values[name]))
            for e, c in terms.items():
                expect[e] = expect.get(e, Fraction(0)) + u * c
        if {e: c for e, c in expect.items() if c} != cand.v_terms:
            return Finding(False, "the stored V is not the template with the stored unknowns (edited?); "
                                  "re-certify with: " + again, {"certificate": rel, "recertify": again})
    verdict = verify_candidate(loop, setup, cand, project=False)
    if not verdict.ok:
        return Finding(False, f"the stored certificate does not verify: {verdict.problems[0]}; re-certify "
                              f"with: {again}", {"certificate": rel, "problems": list(verdict.problems),
                                                 "recertify": again})
    from nlverify.certify.search import Found

    found = Found(setup, cand, verdict)
    ev = _evidence_of(found, loop, decrease)
    ev["certificate"] = rel
    ev["checked"] = "re-verified exactly from the stored file, no solver"
    return Finding(True, _summary(setup.property, found, decrease, loop) + " (stored certificate)", ev)


@dataclass(frozen=True)
class CertifyResult:
    claim: str
    path: Path | None
    ok: bool
    message: str


def certify_spec(spec) -> list[CertifyResult]:
    """Search every lyapunov claim of ``spec`` that names a certificate file, and write the file."""
    from nlverify.certify.certificate import certificate_data, write_certificate

    results = []
    for claim in spec.claims:
        if claim.kind != "lyapunov":
            continue
        path = claim.options.get("certificate")
        if path is None:
            results.append(CertifyResult(claim.id, None, True, "no certificate path; nothing written"))
            continue
        prepared = _prepare(spec.model, claim.options)
        if isinstance(prepared, Finding):
            results.append(CertifyResult(claim.id, path, False, f"{prepared.summary}: {prepared.reason}"))
            continue
        outcome = _search(prepared)
        if outcome.found is None:
            finding = _failure(spec.model, prepared, outcome)
            results.append(CertifyResult(claim.id, path, False, finding.summary))
            continue
        found = outcome.found
        # the settings recorded are the claim's (the search may have switched the decrease mode)
        data = certificate_data(claim.id, spec.model.file, prepared.loop, prepared.setup, found.candidate,
                                found.setup.decrease, list(found.verdict.facts), found.extra,
                                shell=found.setup.shell)
        write_certificate(path, data)
        results.append(CertifyResult(claim.id, path, True, _summary(found.setup.property, found,
                                                                   found.setup.decrease, prepared.loop)))
    return results


register(ClaimKind(
    name="lyapunov",
    description="GAS / LAS / exponential stability by an exactly verified (SOS) Lyapunov function "
                "(LAS of non-polynomial loops: quadratic V, interval arithmetic)",
    check=check_lyapunov,
    read_options=read_options,
))
