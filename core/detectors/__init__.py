"""Key-pose detectors by name. Importing a method's module registers it."""

from . import assa, energy, gong, semantic, uniform, xiao  # noqa: F401  (register)
from .base import (
    DETECTORS,
    Detector,
    KeyPoses,
    Param,
    detect,
    get_detector,
    given_params,
    local_maxima,
    param_help,
    params_by_name,
)

DEFAULT_METHOD = "semantic"  # the method of the panel, the API, the CLI and the batch job

__all__ = ["DEFAULT_METHOD", "DETECTORS", "Detector", "KeyPoses", "Param", "detect", "get_detector", "given_params",
           "local_maxima", "param_help", "params_by_name"]
