"""hmcrad's Python package: read results files (hmcrad.Result, docs/results-format.md) and run the
speed-against-accuracy study (hmcrad.study)."""
from .result import FORMAT_VERSION, FormatError, Leaves, Lights, Mesh, Patches, Probe, Result, Spheres

__version__ = "0.1.0"
__all__ = ["FORMAT_VERSION", "FormatError", "Leaves", "Lights", "Mesh", "Patches", "Probe", "Result", "Spheres"]
