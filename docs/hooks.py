"""mkdocs hook: the Sphinx roles of the docstrings as cross-references.

The docstrings name other objects the Sphinx way (``:func:`lftid.estimate```,
``:class:`~lftid.ase.ModalModel```), which mkdocstrings renders as the role's
name before the code. This turns each into an optional autorefs reference:
a link where the object has an API page, the code alone where it has none.
"""

from __future__ import annotations

import re

#: Objects whose public name is not their griffe path (a function re-exported under the
#: name of a module beside it).
ALIASES = {
    "lftid.estimate": "lftid.estimation.estimate.estimate",
    "lftid.estimation.estimate": "lftid.estimation.estimate.estimate",
    "lftid.simulate": "lftid.simulate.simulate",
}

_ROLE = re.compile(r":(?:py:)?(?:func|class|meth|mod|attr|data|exc|obj|const|term):"
                   r"<code>(~?)([\w.]+?)(\(\))?</code>")


def _ref(m: re.Match) -> str:
    short, path, call = m[1], m[2], m[3] or ""
    title = path.rsplit(".", 1)[-1] if short else path
    target = ALIASES.get(path, path)
    return f'<autoref identifier="{target}" optional><code>{title}{call}</code></autoref>'


def on_page_content(html: str, **kwargs) -> str:
    return _ROLE.sub(_ref, html)
