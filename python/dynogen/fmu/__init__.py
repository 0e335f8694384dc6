"""FMI 2.0 / 3.0 Co-Simulation FMUs of the registered models, from their generated C.

    variables    the FMU's variables of a model (value references, types, starts, units)
    units        SI unit strings as FMI base-unit exponents
    description  modelDescription.xml and buildDescription.xml
    wrapper      the FMI wrapper C, from templates/fmi2.c.j2 and templates/fmi3.c.j2
    build        generate, compile, zip: `build_fmu(model, cfg, precision, fmi, out)`
    cosim        the bench loop co-simulated on FMI 3 FMUs (an fmpy FMU3Slave master in
                 the schedule's order): the trace of `dynogen sil`, bit for bit

One communication step is one sample of the model: the outputs read at t(k+1) are the
step of the inputs set at t(k) (fmpy's Co-Simulation convention; row 0 of its result holds
the start values). `dynogen fmu` is the command.
"""
from .build import Built, FmuError, ToolMissing, build_fmu  # noqa: F401
