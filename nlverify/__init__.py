"""nlverify: verify nonlinear control designs from a TOML spec, and report on them.

Public API: ``load_spec`` (spec → model and claims), ``verify_spec`` / ``verify_files``
(→ results), ``Status`` and ``Report`` (the result model), ``SpecError``.
"""

__version__ = "0.1.0"

from nlverify.errors import SpecError  # noqa: E402
from nlverify.results import Report, Status  # noqa: E402

__all__ = ["__version__", "SpecError", "Report", "Status", "load_spec", "verify_spec", "verify_files"]


def __getattr__(name):  # the pipeline imports sympy: load it on first use only
    if name == "load_spec":
        from nlverify.spec.loader import load_spec

        return load_spec
    if name in ("verify_spec", "verify_files"):
        from nlverify import pipeline

        return getattr(pipeline, name)
    raise AttributeError(name)
