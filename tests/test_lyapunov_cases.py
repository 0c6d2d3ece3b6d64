"""Section 5 cases of issue 3, through the real entry point: what must pass, what must never pass."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.solver


def statuses(spec: str, code: int | None = None) -> dict[str, str]:
    """In-process (the CLI itself is exercised by the certificate tests below)."""
    from nlverify.pipeline import verify_files

    report = verify_files([ROOT / spec])
    if code is not None:
        assert int(report.exit_code) == code
    return {c.id: c.status.label for c in report.designs[0].claims}


def test_demo2_rossler_quartic_vanderpol_roa_pass():
    assert statuses("specs/sostools-demo2.toml") == {"gas": "pass"}
    assert statuses("specs/rossler-lyapunov.toml") == {"gas-quadratic": "pass", "exponential": "pass"}
    assert statuses("specs/quartic-lyapunov.toml") == {"gas-quartic": "pass"}
    assert set(statuses("specs/vanderpol-reverse-lyapunov.toml").values()) == {"pass"}
    assert set(statuses("specs/small-roa-lyapunov.toml").values()) == {"pass"}


@pytest.mark.parametrize("spec", sorted(p.name for p in (ROOT / "tests" / "specs" / "negative").glob("*.toml")))
def test_negative_cases_never_pass(spec):
    found = statuses(f"tests/specs/negative/{spec}", code=1)
    assert "pass" not in found.values(), found
    if spec in ("small-roa-gas-lyapunov.toml", "center-lyapunov.toml"):  # false, and proven false
        assert set(found.values()) == {"fail"}


def _claim(spec: Path):
    from nlverify.pipeline import verify_files

    return verify_files([spec]).designs[0].claims[0]


def test_stored_certificate_is_rechecked_and_tampering_is_caught(tmp_path, cli):
    from nlverify.claims.lyapunov import certify_spec
    from nlverify.pipeline import load_spec

    folder = tmp_path / "d"
    shutil.copytree(ROOT / "specs", folder, ignore=shutil.ignore_patterns("negative"))
    spec = folder / "sostools-demo2.toml"
    cert = folder / "certificates" / "sostools-demo2-gas.json"
    assert [r.ok for r in certify_spec(load_spec(spec))] == [True]
    out = cli("check", str(spec), "--format", "json")  # the CI gate, through the real entry point
    assert out.returncode == 0
    claim = json.loads(out.stdout)["designs"][0]["claims"][0]
    assert claim["status"] == "pass" and "no solver" in claim["evidence"]["checked"]
    original = cert.read_text()
    # an edited Gram entry breaks the exact identity (in the first non-empty block of the decrease:
    # a boundary certificate may leave decrease.gram itself 0 x 0)
    data = json.loads(original)
    Q = next(g["Q"] for k, g in sorted(data["grams"].items()) if k.startswith("decrease.gram") and g["Q"])
    Q[0][0] = "7" if Q[0][0] != "7" else "8"
    cert.write_text(json.dumps(data))
    claim = _claim(spec)
    assert claim.status.label == "fail" and "nlverify certify" in claim.summary
    # an edited V (still positive) no longer matches its Gram matrices
    data = json.loads(original)
    data["V"]["terms"][0][1] = "1000"
    cert.write_text(json.dumps(data))
    assert _claim(spec).status.label == "fail"
    # garbage is a fail with the re-certify command, not a crash
    cert.write_text("{not json")
    claim = _claim(spec)
    assert claim.status.label == "fail" and "cannot be read" in claim.summary
    # a changed design is caught by the closed loop's hash
    cert.write_text(original)
    spec.write_text(spec.read_text().replace("-x2 - x1**2*x2", "-2*x2 - x1**2*x2"))
    claim = _claim(spec)
    assert claim.status.label == "fail" and "different closed loop" in claim.summary
    assert "nlverify certify" in claim.evidence["recertify"]


@pytest.mark.parametrize("path", ["/tmp/x.json", "../x.json", "certs/../../x.json"])
def test_certificate_paths_must_stay_inside_the_spec_folder(tmp_path, path, cli):
    text = (ROOT / "specs" / "sostools-demo2.toml").read_text()
    text = text.replace('certificate = "certificates/sostools-demo2-gas.json"', f'certificate = "{path}"')
    spec = tmp_path / "s.toml"
    spec.write_text(text)
    from nlverify.pipeline import verify_files

    error = verify_files([spec]).designs[0].spec_error
    assert error is not None and "certificate" in error and ("inside" in error or "leaves" in error)
    if path.startswith("/"):  # once through the CLI: a spec error exits 2
        assert cli("check", str(spec)).returncode == 2


def test_a_local_certificate_cannot_be_passed_off_as_global(tmp_path):
    from nlverify.claims.lyapunov import certify_spec
    from nlverify.pipeline import load_spec

    spec = tmp_path / "v.toml"
    spec.write_text((ROOT / "specs" / "vanderpol-reverse-lyapunov.toml").read_text())
    assert certify_spec(load_spec(spec))[0].ok
    data = json.loads((tmp_path / "certificates" / "vanderpol-reverse-roa.json").read_text())
    # claim GAS with the same (local, level-set) certificate file
    text = spec.read_text().replace('property = "LAS"\nmethod = "quadratic"\nregion = { estimate = true }',
                                    'property = "GAS"\nmethod = "quadratic"', 1)
    spec.write_text(text)
    data["settings"] = {"method": "quadratic", "property": "GAS", "relaxation": "sos"}
    (tmp_path / "certificates" / "vanderpol-reverse-roa.json").write_text(json.dumps(data))
    claim = _claim(spec)
    assert claim.status.label == "fail" and "cannot prove GAS" in claim.summary
