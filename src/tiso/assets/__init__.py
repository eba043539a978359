"""Files shipped with tiso for its HTML report (package data).

``plotly-basic.min.js.gz`` and ``plotly-gl3d.min.js.gz`` are plotly.js's own
partial bundles, the minified files of the npm packages
``plotly.js-basic-dist-min`` and ``plotly.js-gl3d-dist-min`` (version in
:data:`tiso.report.BUNDLED_PLOTLYJS_VERSION`), gzipped: the report of a 2D
robot draws only scatter traces (the basic bundle, 1.2 MB), a 3D robot's
scatter3d too (the gl3d bundle, 1.8 MB), instead of the full 4.8 MB
plotly.js. MIT licensed, see ``PLOTLY-LICENSE``. To update them to the
plotly.js of a new plotly (``plotly.offline.get_plotlyjs_version()``)::

    npm pack plotly.js-basic-dist-min@X.Y.Z plotly.js-gl3d-dist-min@X.Y.Z
    # unpack, then: gzip -9 -n -c plotly-basic.min.js > plotly-basic.min.js.gz
"""
