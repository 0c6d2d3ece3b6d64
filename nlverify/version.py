"""The version of nlverify (one place, imported by the package, the pipeline and the renderers)."""

__version__ = "0.1.0"
