"""``report.html``: one self-contained, interactive page of a run, opened in any browser with no network.

:func:`write_report` makes it from a finished output folder of ``shoal run`` (``result.nc``,
``metrics.json``, ``scenario.toml``); :func:`render_run` from a Result in memory (``shoal run`` uses it
before the folder is published). The page holds:

- a 3-D view of the fleet that plays (plotly frames, play/pause and a time slider): each vehicle as a
  marker (hover: its name and state) with a heading line along its body x axis and a trail, every
  vehicle's reference path (``eta_ref``, dashed), and the formation graph's edges coloured by their
  distance error ``d - d*`` (m);
- the paper's figures as interactive plots whose time axes move together (zoom one, all follow): pose
  and reference, pose errors, body velocities and their errors, forces and moments, one row per degree
  of freedom the vehicles move (:func:`shoal.plots.common.active_dofs`), and the formation distances;
- the metrics table (``metrics.json``, flattened), the scenario as written, Shoal's version and the
  run's date.

Large runs are decimated (:mod:`shoal.report.data`), and the page says how: at most
:data:`~shoal.report.data.MAX_FRAMES` frames and :data:`~shoal.report.data.MAX_VIEW_VEHICLES` vehicles
in the 3-D view, at most :data:`~shoal.report.data.MAX_SERIES_VEHICLES` vehicles in the figures, and each
curve drawn through its envelope (first, last, smallest and largest sample of each time bin,
:func:`shoal.plots.paper.envelope_indices`) where the whole run would not fit
:data:`~shoal.report.data.SERIES_BYTES`.

plotly.js (from the ``plotly`` package) is inlined once; the data travel as base64 typed arrays
that the page's own script (``report.js``) turns into plotly traces and frames.
"""

from __future__ import annotations

from shoal.report.page import REPORT_FILE, render_run, write_report

__all__ = ["REPORT_FILE", "render_run", "write_report"]
