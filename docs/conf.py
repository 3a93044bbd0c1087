"""Sphinx configuration of the vfedema documentation.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html`` (strict: a
warning, a broken reference or a failing tutorial fails the build). The tutorials are
the scripts in ``examples/``, executed by sphinx-gallery at every build; ``-D
plot_gallery=0`` skips running them (for a quick look at the text).
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent / "src"))

import vfedema  # noqa: E402

project = "vfedema"
author = "the vfedema developers"
copyright = "2026, the vfedema developers"
release = vfedema.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "sphinx_gallery.gen_gallery",
    "sphinxarg.ext",
    "vfedema_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "tutorials/*.ipynb", "tutorials/*.py", "tutorials/*.md5", "tutorials/*.codeobj.json"]
templates_path = ["_templates"]

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
myst_dmath_double_inline = True

autosummary_generate = True
# each object is documented where it is defined: a package's re-exports (its __all__) link there
autodoc_default_options = {"members": True, "show-inheritance": False, "ignore-module-all": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the signatures carry the names; units and shapes are in the docstrings
autodoc_preserve_defaults = True
autodoc_mock_imports: list[str] = []
add_module_names = False

# a reference that resolves to nothing is a warning (and -W makes it an error); what
# points outside the package (numpy, jax, the standard library) is not checked
nitpicky = True
nitpick_ignore_regex = [
    (
        r"py:.*",
        r"(np|numpy|jnp|jax|scipy|sp|h5py|dask|distributed|matplotlib|argparse|pathlib|typing|collections|concurrent|contextlib)(\..*)?",
    ),
    (r"py:.*", r"(Path|Callable|Iterable|Iterator|Sequence|Mapping|Any|Self|Executor|Future|Figure|Axes)"),
    (r"py:class", r"(int|float|str|bool|dict|list|tuple|None|object)"),
    (r"py:.*", r"(.*\.)?_\w+"),  # private names are not documented, so not checked
]

sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "tutorials",
    "filename_pattern": r".*\.py$",  # every example runs at every build
    "only_warn_on_example_error": False,  # a failing tutorial fails the build
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "matplotlib_animations": False,
    "show_memory": False,
    "reset_modules": ("matplotlib",),
}

html_theme = "furo"
html_title = f"vfedema {release}"
html_static_path = ["_static"]
html_show_sourcelink = False
