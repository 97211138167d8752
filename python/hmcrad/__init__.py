"""hmcrad's Python package: read results files and run the speed-against-accuracy study."""
__version__ = "0.1.0"
