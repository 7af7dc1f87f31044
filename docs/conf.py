"""Sphinx configuration of granex's documentation site (built offline: no intersphinx, no CDN).

Build: ``pip install -e ".[docs]" && sphinx-build -W --keep-going -b html docs docs/_build/html``.
"""

from __future__ import annotations

import re

import granex

project = "granex"
author = "granex developers"
copyright = "granex developers"  # noqa: A001 (Sphinx's name)
version = release = granex.__version__

extensions = [
    "myst_nb",  # MyST markdown pages and notebooks executed at build time
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",  # the numpy-style docstrings
]

exclude_patterns = ["_build", "**.ipynb_checkpoints", "check_site.py"]
source_suffix = {".md": "myst-nb", ".rst": "restructuredtext"}

# Tutorials are tests: each is executed on every build, and an error (a failed assert
# included) fails the build.
nb_execution_mode = "force"
nb_execution_raise_on_error = True
nb_execution_timeout = 300
nb_execution_show_tb = True
nb_merge_streams = True
myst_enable_extensions = ["colon_fence"]  # no dollarmath: no MathJax, nothing from a CDN
myst_heading_anchors = 3

autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the numpy docstrings state the types; the hints expand aliases
autosummary_generate = False
numpydoc_show_class_members = False  # autodoc lists the members
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = True

html_theme = "pydata_sphinx_theme"
html_title = f"granex {release}"
html_static_path = ["_static"]
html_css_files = ["granex.css"]
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_context = {"default_mode": "light"}  # the figures are drawn on white
html_show_sourcelink = False
html_last_updated_fmt = None

# granex's docstrings write plain-text maths (|theta(f)|^2, |Im chi|), which reStructuredText
# would read as substitution references: escape a bar outside ``literals`` and tables.
_LITERAL = re.compile(r"(``.*?``)")


def _escape_bars(app, what, name, obj, options, lines):
    for i, line in enumerate(lines):
        bare = line.strip()
        if "|" not in line or bare.startswith("+") or bare[:1] == bare[-1:] == "|":
            continue
        parts = _LITERAL.split(line)
        lines[i] = "".join(p if p.startswith("``") else p.replace("|", r"\|") for p in parts)


def setup(app):
    app.connect("autodoc-process-docstring", _escape_bars, priority=100)
