"""nlverify: verify nonlinear control designs from a TOML spec, and report on them.

Public API: ``load_spec`` (spec → model and claims), ``verify_spec`` / ``verify_files``
(→ results), ``Status`` and ``Report`` (the result model), ``SpecError``.
"""

from nlverify.errors import SpecError
from nlverify.results import Report, Status
from nlverify.version import __version__

__all__ = ["__version__", "SpecError", "Report", "Status", "load_spec", "verify_spec", "verify_files"]


def __getattr__(name):  # the pipeline imports sympy: load it on first use only
    if name in ("load_spec", "verify_spec", "verify_files"):
        from nlverify import pipeline

        return getattr(pipeline, name)
    raise AttributeError(name)
