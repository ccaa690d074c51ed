"""An interactive HTML report of a reconstruction: one self-contained file, opened offline.

:func:`write_report` reads an output folder of ``mvfactor reconstruct`` (see
:mod:`mvfactor.io.result_folder`) and writes ``report.html`` into it: a summary table to
read in ten seconds, a 3-D player of the recovered motion (the skeleton of the keypoint set
when it is known, the cameras where they were recovered; play, pause, frame slider, speed,
orbit and zoom), for every camera the observed 2-D points against the reprojected ones
(image view at the player's frame, x and y over time per keypoint, a heat map of the
reprojection error per keypoint and frame), the error per frame and per keypoint, the
paper's relative recovery error e_p(t) for affine cameras, the singular values of W, the
counts of observations used, down-weighted, rejected and withheld, the intrinsics and,
after ``mvfactor evaluate``, the errors against the reference. A result of several people
(``--people all``) shows everyone, each person's keypoints and skeleton in a colour of
their own, and lists the people in the summary table.

The charts are drawn by **plotly.js**, inlined whole: the page loads nothing from anywhere
(a Content-Security-Policy in the page forbids it), so it can be mailed, archived or opened
on a machine without a network. Why plotly.js:

- one library draws everything the report needs -- a WebGL 3-D scene with orbit and zoom,
  line charts, bar charts and heat maps with hover read-outs, zoom, pan and PNG export --
  so the report's own script is a few hundred lines of glue, not a charting library;
- its single-file UMD build ships inside the ``plotly`` Python package
  (``plotly/package_data/plotly.min.js``, MIT licence), so it is installed and updated by
  pip like any dependency (``pip install 'mvfactor[report]'``) and nothing is committed
  here; mvfactor does not import the Python package, it only reads that file;
- it is well kept (monthly releases) and renders alike in every current browser.

The price is size: plotly.js is about 4.8 MB, so a report is about 5 MB. three.js would be
smaller (about 0.7 MB) but ships as ES modules only (no inline-able single file since r160)
and draws no charts; the 2-D charts would then have to be written here. On the Pose2Sim demo
(4 cameras, 25 keypoints, 100 frames) the data and the page's own code add about 0.35 MB:
its report is 5.2 MB. The data are rounded (0.1 px; 0.1 mm for metric results, 1e-5 of
the body's extent otherwise) and stored once as flat JSON arrays; the reprojection errors
are computed in the page. Recordings longer than ``max_frames`` frames are shown at every
k-th frame (the page says so), which keeps a report of a long recording to a few MB too.

The package: :mod:`mvfactor.report.html` builds and writes the page,
:mod:`mvfactor.report.data` the data it draws, :mod:`mvfactor.report.summary` its static
tables; :mod:`mvfactor.report.figures` writes the static figures and the animation of
``mvfactor plot`` with the matplotlib functions of :mod:`mvfactor.report.plots`. The names
below are importable from ``mvfactor.report`` as before the package existed.
"""

from mvfactor.report.data import MAX_FRAMES, PERSON_COLOURS, recovery_error, report_data
from mvfactor.report.html import (
    REPORT_FILE,
    build_report,
    plotly_js,
    plotly_js_path,
    write_report,
)
from mvfactor.report.summary import mirror_rows, world_text

__all__ = [
    "MAX_FRAMES",
    "PERSON_COLOURS",
    "REPORT_FILE",
    "build_report",
    "mirror_rows",
    "plotly_js",
    "plotly_js_path",
    "recovery_error",
    "report_data",
    "world_text",
    "write_report",
]
