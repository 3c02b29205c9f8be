"""alpc: simulate compressed-air power systems with an air-liquid pressurization convertor."""
__version__ = "0.1.0"
