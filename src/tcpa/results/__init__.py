"""Results: the curve in memory and its recorder, the `Result` object, the result folder's files
and the observers that write them."""

from .curve import CurveRecorder, curve_frame
from .files import (CONTACT_COLUMNS, CURVE_COLUMNS, FIBER_COLUMNS, INTEGER_COLUMNS, plot_stroke,
                    read_curve, write_atomic, write_curve, write_figure, write_json)
from .observers import Checkpoint, Checkpointer, ResultWriter, ResumeError, RunContext
from .progress import RunProgress, StudyProgress
from .result import Result, load
from .xdmf import FieldWriter, read_fields

__all__ = ["CONTACT_COLUMNS", "CURVE_COLUMNS", "FIBER_COLUMNS", "INTEGER_COLUMNS", "Checkpoint",
           "Checkpointer", "CurveRecorder", "FieldWriter", "Result", "RunProgress", "StudyProgress", "ResultWriter",
           "ResumeError", "RunContext", "curve_frame", "load", "plot_stroke", "read_curve",
           "read_fields", "write_atomic", "write_curve", "write_figure", "write_json"]
