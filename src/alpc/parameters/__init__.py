"""Parameters: the catalogue of every parameter, the built-in sets, loading and validation."""
from alpc.parameters.parameter_set import (ParameterSet, builtin_set_names, check_value, load_parameter_set,
                                           parse_assignment, suggest_parameter)
from alpc.parameters.specs import SPECS, SPECS_BY_NAME, ParameterSpec

__all__ = ["ParameterSet", "ParameterSpec", "SPECS", "SPECS_BY_NAME", "builtin_set_names", "check_value",
           "load_parameter_set", "parse_assignment", "suggest_parameter"]
