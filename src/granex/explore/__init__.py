"""``granex explore``: the model and a record, interactively, in a browser (the ``explore`` extra).

Two views in one local page: the model (material and shaking controls; tau_x(Upsilon), S_n by
method, the regime map and the effective VFT exponent) and a record (spectrum, band, lines,
resonance, S(tau), the warnings and tau_x with its calibration C; ``analysis.json`` exported
by ``granex analyze``'s own writer).

Why Bokeh server (and not Panel): the page needs widgets, linked plots and Python callbacks,
which Bokeh's server provides by itself; Panel is built on top of Bokeh and would add a
second layer (param, its own widget set, pyviz_comms, and more JavaScript) for no feature the
two views need. Bokeh's server serves BokehJS from the package itself (no CDN: the page
loads nothing from outside 127.0.0.1), and bokeh is already a dependency of the sweep extra.

The computations live in :mod:`granex.explore.model_view` and
:mod:`granex.explore.record_view` (no bokeh: tested on their own); the pages in
:mod:`granex.explore.model_page` and :mod:`granex.explore.record_page`; the server in
:mod:`granex.explore.app`; the command in :mod:`granex.explore.command`. Nothing in granex
imports this package (it sits at the edge, beside :mod:`granex.sweep`).
"""

__all__ = ["DEFAULT_PORT"]

#: The port of ``granex explore`` when none is given (bokeh's own default).
DEFAULT_PORT = 5006
