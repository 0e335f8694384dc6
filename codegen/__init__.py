"""Code generation: trace the controller with casadi.SX, emit MISRA-style C."""
