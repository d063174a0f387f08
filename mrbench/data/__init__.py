"""Data layer: the embedded MREO simulator, the real-file loader, windowing, sources."""
from .materials import MATERIALS, OBJECTS
from .mreo import MREODataError, export_mreo, load_mreo
from .simulator import RawRecordings, simulate
from .sources import load_windows
from .windows import Windows, cut_windows

__all__ = ["MATERIALS", "OBJECTS", "MREODataError", "RawRecordings", "Windows",
           "cut_windows", "export_mreo", "load_mreo", "load_windows", "simulate"]
