"""The package's long description: README.md with its relative images made index-safe.

Everything else of the metadata is in pyproject.toml. README.md shows its figures by relative
paths (``docs/fig4_return_forage.png``), which a checkout and a repository browser resolve but a
package index page (PyPI renders the long description on its own) does not: there they are broken
images. The project has no public URL yet, so there is nothing absolute to point them at: the
long description says, in place of each image, which file of the source tree it is. Once the
project has a public home, set ``IMAGE_BASE_URL`` (the raw-file URL of the repository's root,
ending in ``/``) and the images become absolute links to it (tests/test_package.py checks both).
"""

from __future__ import annotations

import re
from pathlib import Path

#: Raw-file URL of the source tree's root, e.g. "https://example.org/afford/raw/main/"; empty:
#: no public URL is known, so an image becomes the text naming its file.
IMAGE_BASE_URL = ""

#: A Markdown image with a relative target: ``![alt](target)`` (no scheme, not an anchor).
_RELATIVE_IMAGE = re.compile(r"!\[([^\]]*)\]\((?![a-zA-Z][a-zA-Z0-9+.-]*:|#|/)([^)\s]+)\)")


def long_description(readme: str, base_url: str = IMAGE_BASE_URL) -> str:
    """``readme`` with every relative image absolute under ``base_url``, or, without one, the
    text ``(figure: ALT, file PATH of the source tree)``."""
    if base_url:
        return _RELATIVE_IMAGE.sub(lambda m: f"![{m[1]}]({base_url}{m[2]})", readme)
    return _RELATIVE_IMAGE.sub(lambda m: f"(figure: {m[1]}, file {m[2]} of the source tree)",
                               readme)


if __name__ == "__main__":  # setuptools runs this file as __main__ (the build backend too)
    from setuptools import setup

    # run from the project's root (pip, build and the backend all do)
    setup(long_description=long_description(Path("README.md").read_text(encoding="utf-8")),
          long_description_content_type="text/markdown")
