"""Controller export (``casgla export``; docs/export.md): state space as JSON with named
signals, MATLAB ``.mat``, Tustin discretisation with prewarping after a rate check, and C
code for the discrete update."""

from casgla.export.ccode import c_identifier, c_source
from casgla.export.discrete import (
    DEFAULT_POLE_TOLERANCE,
    DiscreteController,
    PoleCheck,
    RateTooLowError,
    discretise,
    pole_check,
    pole_mapping_error,
    warped_step,
)
from casgla.export.files import ExportResult, default_prewarp, export_design, load_design

__all__ = ["DEFAULT_POLE_TOLERANCE", "DiscreteController", "ExportResult", "PoleCheck",
           "RateTooLowError", "c_identifier", "c_source", "default_prewarp", "discretise",
           "export_design", "load_design", "pole_check", "pole_mapping_error", "warped_step"]
