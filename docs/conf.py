"""Sphinx configuration for the sksew documentation.

Build it with ``sphinx-build -W --keep-going -b html docs docs/_build/html``.
Set ``SKSEW_DOCS_OFFLINE=1`` to build without network (CI does): the
cross-references to Python, NumPy, scikit-learn and pandas are then left as
plain text instead of being looked up in their online inventories.
"""

import os
import re

import sksew

project = "sksew"
author = "The sksew developers"
copyright = "2026, The sksew developers"
release = sksew.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

autosummary_generate = True
templates_path = ["_templates"]
numpydoc_show_class_members = False
exclude_patterns = ["_build", "auto_examples/*.ipynb"]
html_theme = "alabaster"

sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    # Every example runs; one that fails fails the build.
    "abort_on_example_error": True,
    "within_subsection_order": "FileNameSortKey",
}

intersphinx_mapping = {
    "python": ("https://docs.python.org/3", None),
    "numpy": ("https://numpy.org/doc/stable", None),
    "sklearn": ("https://scikit-learn.org/stable", None),
    "pandas": ("https://pandas.pydata.org/docs", None),
    "matplotlib": ("https://matplotlib.org/stable", None),
}
if os.environ.get("SKSEW_DOCS_OFFLINE", "") not in ("", "0"):
    intersphinx_mapping = {}

# scikit-learn's metadata-routing methods (set_fit_request, ...) and fitted
# attributes shown as properties are documented elsewhere: the class's own
# Attributes section, and scikit-learn's user guide.
_SKIPPED = re.compile(r"^(set_\w+_request|get_metadata_routing|[a-z]\w*_)$")


def _skip_member(app, what, name, obj, skip, options):
    if what == "class" and _SKIPPED.match(name):
        return True
    return None


# Shapes may name fitted attributes, "(n_classes, max_length_)", which rst reads
# as a hyperlink reference; escape the trailing underscore inside "shape (...)".
_SHAPE = re.compile(r"shape \(([^)]*)\)")
_TRAILING = re.compile(r"\b([A-Za-z]\w*[A-Za-z0-9])_(?=[,)\s]|$)")


def _escape_shapes(app, what, name, obj, options, lines):
    for k, line in enumerate(lines):
        lines[k] = _SHAPE.sub(
            lambda m: "shape (" + _TRAILING.sub(r"\1\\_", m[1]) + ")", line
        )


def setup(app):
    app.connect("autodoc-skip-member", _skip_member)
    app.connect("autodoc-process-docstring", _escape_shapes)
