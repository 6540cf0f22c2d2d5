"""One camera's analysis of its image (the paper's HPM for the side cameras, TPM for
the top one): background subtraction (``silhouette``), with the other views' word on
its darker pixels where they are at hand (``floor``: a shadow on the floor, or the
person?) and on what it lost before a wall of the person's colour (``agreement``: the
other views' hull), the contour from its start above the centroid and its Lv and
curvature (``contour``), the top view's arm-free region and principal axis (``top``),
skin-coloured hand cues (``colour``), and the analyzer that runs them and labels the
features by tracking, with its small :class:`ViewRecord` (``analyzer``).
"""

from mocap.views.analyzer import (
    ViewAnalyzer,
    ViewRecord,
    record_from_wire,
    record_to_wire,
    view_hints,
)
from mocap.views.silhouette import Background, SilhouetteParams

__all__ = ["Background", "SilhouetteParams", "ViewAnalyzer", "ViewRecord",
           "record_from_wire", "record_to_wire", "view_hints"]
