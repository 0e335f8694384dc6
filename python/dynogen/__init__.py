"""dynogen: reference model, C code generator and verification for the dynamometer
speed controller of a distributed-electric-powertrain (DEP) HIL test bench."""

__version__ = "0.1.0"
