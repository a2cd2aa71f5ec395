"""Sphinx configuration: the API reference built from gaitstop's numpy-style docstrings."""

import gaitstop

project = "gaitstop"
release = version = gaitstop.__version__
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.viewcode"]
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_ivar = True
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
html_theme = "alabaster"
exclude_patterns = ["_build"]
