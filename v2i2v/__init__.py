"""v2i2v: an open testbed for RSU-centric cooperative driving at intersections."""

__version__ = "0.1.0"
