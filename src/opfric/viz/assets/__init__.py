"""The JavaScript opfric adds to meshcat's viewer page, as files shipped with the package.

``materials.js`` gives a mesh part with nested materials its first one (the live page and
the exported file); ``seek.js`` makes the exported page seekable (``page.html#t=2.5``).
"""

from __future__ import annotations

from importlib import resources

__all__ = ["script"]


def script(name: str, **replacements: str) -> str:
    """The asset ``name`` (a ``.js`` file here) in a ``<script>`` element.

    Args:
        name: the file name, for instance ``"seek.js"``.
        **replacements: placeholders to fill: ``KEY="value"`` replaces ``__KEY__``.
    """
    source = resources.files(__name__).joinpath(name).read_text(encoding="utf-8")
    for key, value in replacements.items():
        source = source.replace(f"__{key}__", value)
    return f"\n<script>\n{source}</script>\n"
