"""Plots: display only (matplotlib). Every function takes ``ax=None``/``axes=None`` and returns them.

- :mod:`ivrkit.plots.series` — rqt_plot-style time series, camera views, animations as GIFs;
- :mod:`ivrkit.plots.vision` — detections, colour labels, templates, error plots and tables;
- :mod:`ivrkit.plots.control` — tracking, clearance, the FK table, the arm animation;
- :mod:`ivrkit.plots.target` — template responses for the target notebook;
- :mod:`ivrkit.plots.stages` — the student's own stages: their colour masks, their sphere
  centres, their joint angles against the report's 0.15 rad bar.

matplotlib is imported when this package is, never by ``import ivrkit``.

>>> import numpy as np
>>> rqt_plot(np.arange(3.0), {"/robot/joint2_position_controller/command": np.zeros(3)}).get_xlabel()
'time (s)'
"""

from ivrkit.plots.control import (
                                  angle_label,
                                  animate_run,
                                  fk_table_html,
                                  plot_clearance,
                                  plot_tracking,
                                  plot_tracking_error,
                                  shade_unreachable,
)
from ivrkit.plots.series import (
                                  CAMERA_TITLES,
                                  as_gif,
                                  mark_world,
                                  plot_joints,
                                  plot_xyz,
                                  rqt_plot,
                                  show_cameras,
                                  topic,
)
from ivrkit.plots.stages import plot_joints_against_bar, show_centres, show_masks
from ivrkit.plots.target import show_responses
from ivrkit.plots.vision import (
                                  PART_COLOURS,
                                  error_table_html,
                                  plot_error_against,
                                  plot_errors,
                                  plot_joint_estimates,
                                  show_detections,
                                  show_labels,
                                  show_templates,
)

__all__ = [
    "CAMERA_TITLES", "PART_COLOURS", "angle_label", "animate_run", "as_gif", "error_table_html",
    "fk_table_html", "mark_world",
    "plot_clearance", "plot_error_against", "plot_errors", "plot_joint_estimates", "plot_joints",
    "plot_joints_against_bar", "plot_tracking", "plot_tracking_error", "plot_xyz", "rqt_plot",
    "shade_unreachable", "show_cameras", "show_centres", "show_detections", "show_labels",
    "show_masks", "show_responses", "show_templates", "topic",
]
