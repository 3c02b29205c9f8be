"""The convertor as an FMI 2.0 co-simulation FMU (pythonfmu), for Amesim, Simulink, Dymola,
OpenModelica or FMPy: :func:`build_fmu` writes it (``alpc fmu``); :mod:`.slave` is the model
inside, :mod:`.variables` its interface. See docs/fmu.md. Nothing heavy is imported here."""


def build_fmu(parameters="paper", out="alpc_convertor.fmu"):
    """Build the FMU of ``parameters`` (a ParameterSet, a set name or a TOML path) at ``out``;
    returns its path. See :func:`alpc.fmu.builder.build_fmu`."""
    from alpc.fmu.builder import build_fmu as build

    return build(parameters, out)


__all__ = ["build_fmu"]
