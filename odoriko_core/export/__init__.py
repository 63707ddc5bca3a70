"""Clip export that real tools open: AMASS-style npz, BVH, animated skinned GLB and MP4 (docs/export.md)."""

from odoriko_core.export.front import FORMATS, MEDIA_TYPES, ExportedFile, export_clips, export_to_bytes, shape_name
from odoriko_core.export.npz import load_npz

__all__ = ["FORMATS", "MEDIA_TYPES", "ExportedFile", "export_clips", "export_to_bytes", "load_npz", "shape_name"]
