"""Sphinx configuration of the grasp_state_monitor documentation (MyST Markdown pages).

Build it as the test command does (warnings are errors, nothing is fetched from the network):

    .venv/bin/sphinx-build -W --keep-going -b html docs /tmp/grasp_state_monitor_docs

The tables of parameters, topics, report fields, outcomes, floors and errors are generated
from the code at build time by the extensions in ``docs/_ext`` (``gsm_tables``), and the API
reference from the docstrings (``gsm_api``, autodoc). A new page is one line in the toctree
of ``index.md``.
"""

from pathlib import Path
import re
import sys

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path[:0] = [str(DOCS / '_ext'), str(ROOT)]

project = 'grasp_state_monitor'
author = 'grasp_state_monitor maintainers'
#: The version is package.xml's (setup.py carries the same).
release = re.search(r'<version>([^<]+)</version>', (ROOT / 'package.xml').read_text())[1]
version = release

extensions = [
    'myst_parser',
    'sphinx.ext.autodoc',
    'sphinx.ext.napoleon',
    'gsm_tables',
    'gsm_api',
]

source_suffix = {'.md': 'markdown', '.rst': 'restructuredtext'}
root_doc = 'index'
# Output shown as it is; a block names its language (bash, yaml) to be highlighted.
highlight_language = 'none'
# Quotes and dots as written: the tables quote the code ("'' = none", "'<monitor>/...'").
smartquotes = False
exclude_patterns = ['_build']
# Pages link to each other's sections by their headings ([text](replay.md#the-batch-replay)).
myst_heading_anchors = 3
myst_enable_extensions = ['dollarmath']
# A page may start at '##' (a page's first heading is its title whatever its level): that is
# style, not a broken reference, and is not worth failing a build for.
# ref.python: an attribute's name (theta1) that several classes' attributes share is
# ambiguous to the Python domain's resolver; without nitpicky mode it is its only warning.
suppress_warnings = ['myst.header', 'ref.python']

# The API reference: Google-style docstrings; attributes documented in a class docstring
# become fields of the class (no second description of the same dataclass field).
autodoc_member_order = 'bysource'
autodoc_typehints = 'signature'
# Each object where it is defined: a module's __all__ may re-export (supervision.supervisor).
autodoc_default_options = {'ignore-module-all': True}
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True

html_theme = 'furo'
html_title = f'grasp_state_monitor {release}'
html_static_path: list[str] = []
# No copies of the page sources in the output, no links to them: a lean site.
html_copy_source = False
html_show_sourcelink = False
